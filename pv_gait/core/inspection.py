"""What a partial-view or partial-rule learner has learned, in words.

The paper's goal is to learn "to what stimuli it is worth reacting with a
given action". For each generated view this lists the actions it *wins*:
those for which its relevance * confidence beats that of every view it
refines (its proper subsets, which are observed whenever it is), so the
view really decides the evaluation of that action when it is observed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexapod_sim.model import LEGS, describe_action
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.features import feature_names as default_feature_names  # noqa: I001
from pv_gait.core.learners.partial_rules import PartialRuleLearner
from pv_gait.core.learners.partial_views import PartialViewLearner


@dataclass(frozen=True)
class ViewWin:
    """One (generated view, action) pair the view wins."""

    features: tuple[str, ...]
    action: int
    q: float
    e: float
    c: float

    @property
    def score(self) -> float:
        """rho * c of the pair."""
        return self.c / (1.0 + self.e)

    def __str__(self) -> str:
        return (f"{' & '.join(self.features)}: {describe_action(self.action)} "
                f"predicts {self.q:.1f} +- {self.e:.1f} (c = {self.c:.2f})")


def view_wins(learner: PartialViewLearner, names: "tuple[str, ...] | None" = None, min_confidence: float = 0.5) -> list[ViewWin]:
    """Generated views with the actions they win, most relevant first."""
    names = names or default_feature_names(learner.n_features - N_LEG_FEATURES)
    if len(names) != learner.n_features:
        raise ValueError(f"{len(names)} feature names for a learner with {learner.n_features} features")
    masks, score = learner.masks, learner.score
    wins: list[ViewWin] = []
    for slot in np.flatnonzero(learner.in_use[learner.n_features:]) + learner.n_features:
        subsets = np.flatnonzero(learner.in_use & ~np.any(masks & ~masks[slot], axis=1))
        subsets = subsets[subsets != slot]
        beats = score[slot] > score[subsets].max(axis=0)
        confident = learner.c[slot] >= min_confidence
        features = tuple(names[k] for k in learner.view_features(int(slot)))
        for a in np.flatnonzero(beats & confident):
            wins.append(ViewWin(features, int(a), float(learner.q[slot, a]), float(learner.e[slot, a]), float(learner.c[slot, a])))
    wins.sort(key=lambda w: -w.score)
    return wins


def describe_views(learner: PartialViewLearner, names: "tuple[str, ...] | None" = None, top: int = 20) -> list[str]:
    """The ``top`` most relevant lines of :func:`view_wins`, as text."""
    return [str(w) for w in view_wins(learner, names)[:top]]


def _gait_situations() -> list[tuple[str, np.ndarray]]:
    """The four situations of the tripod gait's cycle (docs/model.md), as feature vectors over the 24 leg features."""
    out = []
    tripods = {"A": (0, 2, 4), "B": (1, 3, 5)}  # LEGS order: L1 L2 L3 R1 R2 R3; A = L1, L3, R2
    for name, legs in tripods.items():
        other = tripods["B" if name == "A" else "A"]
        for air in (False, True):
            in_air = np.zeros(6, dtype=bool)
            advanced = np.zeros(6, dtype=bool)
            advanced[list(other)] = True  # the other tripod has just landed ahead (or stands ahead)
            if air:  # this tripod has just stepped: in the air at +X, the other one pushed back
                in_air[list(legs)] = True
                advanced[:] = False
                advanced[list(legs)] = True
            what = f"tripod {name} {'in the air' if air else 'behind, on the ground'}"
            out.append((what, np.concatenate([in_air, ~in_air, advanced, ~advanced])))
    return out


def describe_rules(learner: PartialRuleLearner, names: "tuple[str, ...] | None" = None, top: int = 10) -> list[str]:
    """For a partial-rule learner: in each situation of the tripod cycle, the greedy command and the
    rule that decides it; then the ``top`` most relevant confident rules with more than one feature."""
    names = names or default_feature_names(learner.n_features - N_LEG_FEATURES)
    if len(names) != learner.n_features:
        raise ValueError(f"{len(names)} feature names for a learner with {learner.n_features} features")

    def text(slot: int) -> str:
        view, legs = learner.rule(slot)
        if len(legs) == len(LEGS):
            command = describe_action(int(learner.val[slot]))
        else:
            command = ", ".join(f"{LEGS[j]} {'steps' if up else 'descends'}" for j, up in legs.items()) or "any command"
        c = float(learner.confidence(np.array([slot]))[0])
        return (f"{' & '.join(names[k] for k in view) or '(empty rule)'} => {command}: "
                f"q {learner.q[slot]:.1f} +- {learner.e[slot]:.1f} (c = {c:.2f})")

    lines = []
    for what, legs_features in _gait_situations():
        features = np.zeros(learner.n_features, dtype=bool)
        features[:N_LEG_FEATURES] = legs_features
        action = learner.greedy(features)
        lines.append(f"{what}: {describe_action(action)}, decided by {text(learner.winner(features, action))}")
    slots = np.flatnonzero(learner.in_use)
    slots = slots[learner.view[slots].sum(axis=1) > 1]
    c = learner.confidence(slots)
    slots = slots[c >= 0.5]
    score = learner.confidence(slots) / (1.0 + learner.e[slots])
    lines += [text(int(s)) for s in slots[np.argsort(-score, kind="stable")][:top]]
    return lines
