"""What a partial-view learner has learned, in words.

The paper's goal is to learn "to what stimuli it is worth reacting with a
given action". For each generated view this lists the actions it *wins*:
those for which its relevance * confidence beats that of every view it
refines (its proper subsets, which are observed whenever it is), so the
view really decides the evaluation of that action when it is observed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexapod_sim.model import describe_action
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.features import feature_names as default_feature_names  # noqa: I001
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
