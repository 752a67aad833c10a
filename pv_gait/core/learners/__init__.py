"""Learners that drive the hexapod: partial views, partial rules, Q-learning, and the
hand-coded rule, with the one factory that builds each by name."""

from __future__ import annotations

import numpy as np

from hexapod_sim.model import N_ACTIONS, N_LEGS
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.learners.base import Learner
from pv_gait.core.learners.handcoded import HandCodedGait
from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig
from pv_gait.core.learners.partial_views import PartialViewLearner, PVConfig
from pv_gait.core.learners.qlearning import QConfig, QLearner

__all__ = ["ALGORITHMS", "KINDS", "Learner", "HandCodedGait", "PartialRuleLearner", "PartialViewLearner", "PRConfig",
           "PVConfig", "QConfig", "QLearner", "make_learner"]


#: Algorithm names accepted everywhere (CLI, experiments, ROS parameter).
ALGORITHMS: tuple[str, ...] = ("pv", "qlearning", "handcoded", "pr")
#: The algorithm name of each learner class (checkpoints, resuming nodes).
KINDS: dict[type, str] = {PartialViewLearner: "pv", QLearner: "qlearning", HandCodedGait: "handcoded",
                          PartialRuleLearner: "pr"}


def make_learner(
    algorithm: str,
    n_irrelevant: int,
    rng: np.random.Generator,
    pv_config: PVConfig = PVConfig(),
    q_config: QConfig = QConfig(),
    handcoded_exploration: float = 0.0,
    pr_config: PRConfig = PRConfig(),
) -> Learner:
    """A fresh learner of the named algorithm for the hexapod with K irrelevant features."""
    n_features = N_LEG_FEATURES + n_irrelevant
    if algorithm == "pv":
        return PartialViewLearner(n_features, N_ACTIONS, rng, pv_config)
    if algorithm == "qlearning":
        # 24 leg features in complementary pairs: 2^12 situations, times 2^K.
        return QLearner(n_features, N_ACTIONS, rng, q_config, n_situations=2 ** (12 + n_irrelevant))
    if algorithm == "pr":
        return PartialRuleLearner(n_features, N_LEGS, rng, pr_config)
    if algorithm == "handcoded":
        return HandCodedGait(n_features, N_ACTIONS, handcoded_exploration, rng)
    raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
