"""The kinematic model's plan under its own geometry, and its refusals in words."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod_sim.model import Geometry, HexapodModel
from pv_gait.core.features import feature_names


def test_plan_measures_with_the_robots_own_geometry():
    """A tripod step from all legs at their rear end swings each stepping leg by the full swing 2X."""
    for half_swing in (10.0, 25.0):
        robot = HexapodModel(np.random.default_rng(0), Geometry(half_swing=half_swing, leg_pitch=60.0))
        robot.set_state([-half_swing] * 6, [False] * 6)
        positions, in_air, _ = robot.plan(0b010101)
        assert [positions[j] for j in (0, 2, 4)] == [half_swing] * 3 and in_air == [True, False] * 3


def test_refusals_are_in_words():
    with pytest.raises(TypeError) as error:
        HexapodModel(np.random.RandomState(0))
    assert str(error.value) == "rng must be a numpy.random.Generator"
    with pytest.raises(ValueError) as error:
        feature_names(-2)
    assert str(error.value) == "n_irrelevant must be >= 0, got -2"
