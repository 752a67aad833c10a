"""The gait-learning task: robot model + feature detectors + the paper's reward.

This is the single implementation of the task. The experiments, the benchmark,
the Gymnasium environment and the ROS learner node all take their reward from
:func:`reward` and (in process) their transitions from :class:`GaitTask`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hexapod_sim.model import UNITS_PER_METRE, Geometry, HexapodModel, StepResult
from pv_gait.core.features import FeatureDetector

#: Reward of a command that the robot side vetoed as unstable (the paper's -50).
FALL_REWARD = -50.0
#: Best long-run average reward: the tripod gait's 50, 0, 50, 0, ...
OPTIMAL_AVERAGE = 25.0



def reward(advance: float, vetoed: bool) -> float:
    """The paper's reward: -50 for a vetoed (unstable) command, else the distance advanced."""
    return FALL_REWARD if vetoed else float(advance)


def reward_from_odometry(previous_m: float, current_m: float, vetoed: bool) -> float:
    """The reward as the learner measures it: the odometry difference in reward units.

    Used in process and by the ROS learner node alike, so both compute the
    very same floating-point reward from the same odometry values.
    """
    return reward((current_m - previous_m) * UNITS_PER_METRE, vetoed)


@dataclass(frozen=True)
class TaskConfig:
    """Configuration of the gait task."""

    n_irrelevant: int = 0
    """K, the number of irrelevant random features appended to the 24."""
    irrelevant_rate: float = 0.5
    """Probability that an irrelevant feature is active at a step."""
    reset_every: int = 200
    """Put the robot in a new random posture every this many steps (0: never).
    The paper starts from random postures; resetting during a run makes every
    learner face many of them (docs/algorithm.md, episode protocol)."""

    def __post_init__(self) -> None:
        if self.n_irrelevant < 0:
            raise ValueError(f"n_irrelevant must be >= 0, got {self.n_irrelevant}")
        if not 0.0 <= self.irrelevant_rate <= 1.0:
            raise ValueError(f"irrelevant_rate must be in [0, 1], got {self.irrelevant_rate}")
        if self.reset_every < 0:
            raise ValueError(f"reset_every must be >= 0, got {self.reset_every}")


class GaitTask:
    """The robot seen through the feature detectors, with the paper's reward.

    Args:
        robot_rng: draws the initial postures.
        feature_rng: draws the irrelevant features.
        config: task configuration.
        geometry: robot dimensions.
        robot: the robot to drive instead of a kinematic model built here (anything with
            the HexapodModel interface, e.g. hexapod_sim.mujoco_model.MujocoHexapod).
    """

    def __init__(
        self,
        robot_rng: np.random.Generator,
        feature_rng: np.random.Generator,
        config: TaskConfig = TaskConfig(),
        geometry: Geometry = Geometry(),
        robot: "Any | None" = None,
    ) -> None:
        self.config = config
        self.robot = HexapodModel(robot_rng, geometry) if robot is None else robot
        self.detector = FeatureDetector(feature_rng, config.n_irrelevant, config.irrelevant_rate)
        self.odometry_m = 0.0  # distance walked, as a robot's odometry reports it

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Names of the features in the vectors this task returns."""
        return self.detector.names

    def observe(self) -> np.ndarray:
        """The feature vector of the robot's current state."""
        return self.detector.detect(self.robot.in_air, self.robot.positions)  # Advanced(x) iff position > 0

    def reset(self) -> np.ndarray:
        """New random initial posture; returns its feature vector."""
        self.robot.reset()
        return self.observe()

    def step(self, action: int) -> tuple[float, StepResult]:
        """Execute ``action``: (reward, what the robot reported). Call :meth:`observe`
        (or :meth:`reset`) for the next feature vector: each detection draws the
        irrelevant features once, so the ROS graph and this class draw alike."""
        result = self.robot.step(action)
        previous, self.odometry_m = self.odometry_m, self.odometry_m + result.advance / UNITS_PER_METRE
        return reward_from_odometry(previous, self.odometry_m, result.vetoed), result
