"""What every learner accepts as a feature vector: booleans, or 0/1 in any numeric type (as messages
and bags carry them), anything else refused in words; 0/1 vectors act exactly like booleans."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.learners import make_learner
from pv_gait.core.learners.base import check_features


@pytest.mark.parametrize("dtype", [np.int8, np.int64, np.uint8, np.float32, np.float64])
def test_zero_one_vectors_of_any_numeric_type_are_the_same_booleans(dtype):
    bits = np.array([1, 0, 0, 1, 1])
    checked = check_features(bits.astype(dtype), 5)
    assert checked.dtype == bool and checked.tolist() == [True, False, False, True, True]


@pytest.mark.parametrize("values", [[0, 1, 2, 0, 1], [0, -1, 0, 0, 1], [0.5, 1, 0, 0, 1], [np.nan, 1, 0, 0, 1]])
def test_values_other_than_zero_and_one_are_refused_in_words(values):
    with pytest.raises(ValueError) as error:
        check_features(np.array(values), 5)
    assert str(error.value) == "feature values must be 0/1 or booleans"


@pytest.mark.parametrize("algorithm", ["pv", "qlearning", "pr"])
def test_a_learner_given_zero_one_integers_acts_as_given_booleans(algorithm):
    rng = np.random.default_rng(3)
    situations = rng.random((40, 24)) < 0.5
    as_bools, as_ints = (make_learner(algorithm, 0, np.random.default_rng(1)) for _ in range(2))
    for now, after in zip(situations[:-1], situations[1:]):
        action, reward = as_bools.act(now), float(rng.normal(0.0, 10.0))
        assert as_ints.act(now.astype(np.int8)) == action
        as_bools.learn(now, action, reward, after)
        as_ints.learn(now.astype(np.int64), action, reward, after.astype(np.uint8))
