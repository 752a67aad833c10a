"""Learners that drive the hexapod: partial views, Q-learning, and the hand-coded rule,
with the one factory that builds each by name."""

from __future__ import annotations

import numpy as np

from hexapod_sim.model import N_ACTIONS
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.learners.base import Learner
from pv_gait.core.learners.handcoded import HandCodedGait
from pv_gait.core.learners.partial_views import PartialViewLearner, PVConfig
from pv_gait.core.learners.qlearning import QConfig, QLearner

__all__ = ["ALGORITHMS", "Learner", "HandCodedGait", "PartialViewLearner", "PVConfig", "QConfig", "QLearner", "make_learner"]


#: Algorithm names accepted everywhere (CLI, experiments, ROS parameter).
ALGORITHMS: tuple[str, ...] = ("pv", "qlearning", "handcoded")


def make_learner(
    algorithm: str,
    n_irrelevant: int,
    rng: np.random.Generator,
    pv_config: PVConfig = PVConfig(),
    q_config: QConfig = QConfig(),
    handcoded_exploration: float = 0.0,
) -> Learner:
    """A fresh learner of the named algorithm for the hexapod with K irrelevant features."""
    n_features = N_LEG_FEATURES + n_irrelevant
    if algorithm == "pv":
        return PartialViewLearner(n_features, N_ACTIONS, rng, pv_config)
    if algorithm == "qlearning":
        # 24 leg features in complementary pairs: 2^12 situations, times 2^K.
        return QLearner(n_features, N_ACTIONS, rng, q_config, n_situations=2 ** (12 + n_irrelevant))
    if algorithm == "handcoded":
        return HandCodedGait(n_features, N_ACTIONS, handcoded_exploration, rng)
    raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
