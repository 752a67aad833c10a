"""Learners that drive the hexapod: partial views, Q-learning, and the hand-coded rule."""

from pv_gait.learners.base import Learner
from pv_gait.learners.handcoded import HandCodedGait
from pv_gait.learners.partial_views import PartialViewLearner, PVConfig
from pv_gait.learners.qlearning import QConfig, QLearner

__all__ = ["Learner", "HandCodedGait", "PartialViewLearner", "PVConfig", "QConfig", "QLearner"]
