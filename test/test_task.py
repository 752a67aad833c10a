"""The gait task: its configuration's checks at their edges, and a task built from its own robot,
geometry and feature rate (the survivors of a mutation run showed these were never checked)."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod_sim.model import Geometry, HexapodModel
from pv_gait.core.task import GaitTask, TaskConfig


@pytest.mark.parametrize(
    "field, allowed, refused, message",
    [
        ("n_irrelevant", [0, 100], [-1], "n_irrelevant must be >= 0, got -1"),
        ("irrelevant_rate", [0.0, 1.0], [-0.01, 1.01], "irrelevant_rate must be in [0, 1], got {}"),
        ("reset_every", [0, 1], [-1], "reset_every must be >= 0, got -1"),
    ],
)
def test_each_task_setting_is_checked_at_its_edge(field, allowed, refused, message):
    for value in allowed:
        assert getattr(TaskConfig(**{field: value}), field) == value
    for value in refused:
        with pytest.raises(ValueError) as error:
            TaskConfig(**{field: value})
        assert str(error.value) == message.format(value)


def task(config: TaskConfig = TaskConfig(), **kwargs) -> GaitTask:
    return GaitTask(np.random.default_rng(1), np.random.default_rng(2), config, **kwargs)


def test_the_task_keeps_its_configuration():
    config = TaskConfig(n_irrelevant=3, irrelevant_rate=0.25, reset_every=7)
    assert task(config).config is config


@pytest.mark.parametrize("rate", [0.0, 1.0])
def test_the_irrelevant_features_follow_the_configured_rate(rate):
    made = task(TaskConfig(n_irrelevant=40, irrelevant_rate=rate))
    drawn = np.array([made.observe()[24:] for _ in range(5)])
    assert drawn.shape == (5, 40) and np.all(drawn == bool(rate))


def test_the_kinematic_robot_takes_the_tasks_geometry():
    narrow = Geometry(half_swing=10.0, leg_pitch=30.0)
    made = task(geometry=narrow)
    assert made.robot.geometry is narrow
    positions = np.array([made.robot.positions for _ in range(50) if made.reset() is not None])
    # Postures drawn within the narrow swing, and over much of it (the default's reach is 25).
    assert np.abs(positions).max() <= 10.0 and np.abs(positions).max() > 5.0


def test_a_task_given_a_robot_drives_that_robot():
    robot, twin = HexapodModel(np.random.default_rng(5)), HexapodModel(np.random.default_rng(5))
    made = task(robot=robot)
    assert made.robot is robot
    for action in (0b010101, 0b101010, 0b000001, 0b010101):
        _, result = made.step(action)
        assert result == twin.step(action)
        assert np.array_equal(robot.positions, twin.positions) and np.array_equal(robot.in_air, twin.in_air)
    assert np.array_equal(made.observe()[:6], robot.in_air)
