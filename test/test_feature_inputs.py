"""What the feature detector accepts besides bool and float arrays (leg flags as 0/1 integers, as
messages and bags carry them), and the exact words of its refusals."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.features import FeatureDetector


def detector() -> FeatureDetector:
    return FeatureDetector(np.random.default_rng(0))


def test_integer_leg_flags_give_the_same_features_as_bools():
    in_air = [1, 0, 0, 1, 1, 0]
    positions = [3, -2, 0, 25, -25, 1]  # integers too
    as_ints = detector().detect(np.array(in_air), np.array(positions))
    as_bools = detector().detect(np.array(in_air, dtype=bool), np.array(positions, dtype=float))
    assert as_ints.dtype == bool and np.array_equal(as_ints, as_bools)
    # On_the_ground is the complement of On_the_air (a bitwise not of integers is not).
    assert np.array_equal(as_ints[6:12], [False, True, True, False, False, True])


@pytest.mark.parametrize(
    "in_air, positions, message",
    [
        (np.zeros(5), np.zeros(6), "expected 6 leg states, got (5,) and (6,)"),
        (np.zeros(6), np.zeros((2, 6)), "expected 6 leg states, got (6,) and (2, 6)"),
        (np.zeros(6), [0, 0, np.nan, 0, 0, 0], "leg positions must be finite"),
        (np.zeros(6), [0, 0, 0, 0, 0, -np.inf], "leg positions must be finite"),
    ],
)
def test_bad_leg_states_are_refused_in_words(in_air, positions, message):
    with pytest.raises(ValueError) as error:
        detector().detect(in_air, positions)
    assert str(error.value) == message
