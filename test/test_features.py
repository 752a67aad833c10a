"""Feature detectors: names, consistency with the robot state, irrelevant features."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod_sim.model import N_ACTIONS, HexapodModel
from pv_gait.core.features import FeatureDetector, feature_names


def test_the_paper_s_24_feature_names():
    names = feature_names()
    assert len(names) == 24 and len(set(names)) == 24
    assert names[:3] == ("On_the_air(L1)", "On_the_air(L2)", "On_the_air(L3)")
    assert "On_the_ground(R3)" in names and "Advanced(R2)" in names and "Behind(L1)" in names
    assert feature_names(3)[24:] == ("Random(1)", "Random(2)", "Random(3)")
    with pytest.raises(ValueError):
        feature_names(-1)


def test_features_are_consistent_with_the_state():
    robot = HexapodModel(np.random.default_rng(0))
    detector = FeatureDetector(np.random.default_rng(1))
    names = detector.names
    rng = np.random.default_rng(2)
    situations = set()
    for t in range(5000):
        if t % 300 == 0:
            robot.reset()
        robot.step(int(rng.integers(N_ACTIONS)))
        f = detector.detect(robot.in_air, robot.positions)
        assert f.dtype == bool and f.shape == (24,)
        for j, leg in enumerate(("L1", "L2", "L3", "R1", "R2", "R3")):
            air, ground = f[names.index(f"On_the_air({leg})")], f[names.index(f"On_the_ground({leg})")]
            adv, behind = f[names.index(f"Advanced({leg})")], f[names.index(f"Behind({leg})")]
            assert air != ground and adv != behind  # each complementary pair: exactly one active
            assert air == robot.in_air[j]
            assert adv == (robot.positions[j] > 0)
        situations.add(f.tobytes())
    assert 50 < len(situations) <= 4096


@pytest.mark.parametrize("rate", [0.1, 0.5, 0.9])
def test_irrelevant_features_have_the_configured_rate(rate):
    detector = FeatureDetector(np.random.default_rng(3), n_irrelevant=100, irrelevant_rate=rate)
    draws = np.array([detector.detect(np.zeros(6, bool), np.zeros(6))[24:] for _ in range(400)])
    assert draws.shape == (400, 100)
    assert abs(draws.mean() - rate) < 0.01  # 40,000 Bernoulli draws: sd <= 0.0025
    # Independent of each other: the correlation of two features is near zero.
    assert abs(np.corrcoef(draws[:, 0], draws[:, 1])[0, 1]) < 0.2


def test_large_k_works_without_code_changes_and_is_seeded():
    a = FeatureDetector(np.random.default_rng(5), n_irrelevant=500)
    b = FeatureDetector(np.random.default_rng(5), n_irrelevant=500)
    state = (np.zeros(6, bool), np.linspace(-20, 20, 6))
    fa, fb = a.detect(*state), b.detect(*state)
    assert fa.shape == (524,) and np.array_equal(fa, fb)


def test_bad_input_is_rejected():
    detector = FeatureDetector(np.random.default_rng(0))
    with pytest.raises(ValueError):
        detector.detect(np.zeros(5, bool), np.zeros(6))
    with pytest.raises(ValueError):
        detector.detect(np.zeros(6, bool), np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError):
        FeatureDetector(np.random.default_rng(0), irrelevant_rate=1.5)
    with pytest.raises(TypeError):
        FeatureDetector(0)  # type: ignore[arg-type]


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
