"""Hand-coded free-gait rule: the reference controller of Figure 4.

In the spirit of Celaya and Porta (1998): a general free-gait generator
written as rules over the same 24 features the learners see, not a replay of
a fixed tripod sequence. Rules, applied to the legs in priority order:

1. A leg in the air descends (it has finished its step).
2. A leg on the ground steps if it is Behind and none of its neighbours
   (the legs before and after it on its side, and the opposite leg of its
   row) is in the air or has already been chosen to step.
3. Otherwise it stays on the ground and supports.

Rule 2 never lifts two neighbours at once, which keeps at least one foot
under each corner of the body. docs/algorithm.md lists the postures from
which this rule is not optimal.
"""

from __future__ import annotations

import numpy as np

from hexapod_sim.model import LEGS
from pv_gait.core.features import N_LEG_FEATURES, feature_names
from pv_gait.core.learners.base import check_features

#: Adjacent legs: the neighbours along the same side and across the same row.
NEIGHBOURS: dict[str, tuple[str, ...]] = {
    "L1": ("L2", "R1"),
    "L2": ("L1", "L3", "R2"),
    "L3": ("L2", "R3"),
    "R1": ("R2", "L1"),
    "R2": ("R1", "R3", "L2"),
    "R3": ("R2", "L3"),
}
#: Order in which legs claim a step when neighbours compete: front to rear, left first.
PRIORITY: tuple[str, ...] = ("L1", "R1", "L2", "R2", "L3", "R3")


class HandCodedGait:
    """Rule-based free gait over the paper's features; learns nothing.

    Args:
        n_features: length of the feature vectors it will see (24 + K); the
            irrelevant features are ignored.
        n_actions: must be 64.
        exploration: probability of a uniformly random command instead of the
            rule's (0: the pure rule). Recording the rule with some exploration
            gives a bag that also shows what other commands do (docs/recording.md).
        rng: source of the exploration draws (needed if exploration > 0).
    """

    def __init__(self, n_features: int = N_LEG_FEATURES, n_actions: int = 2 ** len(LEGS), exploration: float = 0.0,
                 rng: "np.random.Generator | None" = None) -> None:
        if n_actions != 2 ** len(LEGS) or n_features < N_LEG_FEATURES:
            raise ValueError("the hand-coded gait needs the 24 leg features and the 64 joint actions")
        if not 0.0 <= exploration <= 1.0:
            raise ValueError(f"exploration must be in [0, 1], got {exploration}")
        if exploration > 0 and not isinstance(rng, np.random.Generator):
            raise TypeError("exploration > 0 needs a numpy.random.Generator rng")
        self.n_features, self.n_actions = n_features, n_actions
        self.exploration, self.rng = exploration, rng
        names = feature_names(0)
        self._air = [names.index(f"On_the_air({leg})") for leg in LEGS]
        self._behind = [names.index(f"Behind({leg})") for leg in LEGS]

    @property
    def values_stored(self) -> int:
        """The rule stores no learned values."""
        return 0

    def act(self, features: np.ndarray) -> int:
        """Apply the rules above (or, with probability ``exploration``, a random command)."""
        f = check_features(features, self.n_features)
        if self.exploration and self.rng.random() < self.exploration:
            return int(self.rng.integers(self.n_actions))
        air = {leg: bool(f[k]) for leg, k in zip(LEGS, self._air)}
        behind = {leg: bool(f[k]) for leg, k in zip(LEGS, self._behind)}
        stepping: set[str] = set()
        for leg in PRIORITY:
            if air[leg] or not behind[leg]:
                continue
            if any(air[n] or n in stepping for n in NEIGHBOURS[leg]):
                continue
            stepping.add(leg)
        return sum(1 << LEGS.index(leg) for leg in stepping)

    def learn(self, features: np.ndarray, action: int, reward: float, next_features: np.ndarray) -> None:
        """Nothing to learn."""
