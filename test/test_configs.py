"""Every configuration check at its boundary: the value on the edge that is allowed, the one just past
it that is refused, and the message that names the field (found weak by mutation testing)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from hexapod_sim.model import Geometry
from pv_gait.core.features import FeatureDetector
from pv_gait.core.learners import HandCodedGait, PartialRuleLearner, PartialViewLearner, PRConfig, PVConfig, QConfig
from pv_gait.core.learners.qlearning import QLearner

#: (config class, field, allowed edge values, refused values, the refusal's words).
EDGES = [
    (PVConfig, "gamma", [0.0, 0.999], [1.0, -0.01], r"gamma must be in \[0, 1\)"),
    (PVConfig, "beta", [0.01, 0.999], [0.0, 1.0], r"beta must be in \(0, 1\)"),
    (PVConfig, "eta", [1], [0, 1.5], "eta must be an integer >= 1"),
    (PVConfig, "delta", [0.0], [-0.01], "delta must be >= 0"),
    (PVConfig, "tau", [1], [0, 2.0], "tau must be an integer >= 1"),
    (PVConfig, "mu", [1], [0, 100.0], "mu must be an integer >= 1"),
    (PVConfig, "lam", [0.0, 1.0], [-0.01, 1.01], r"lam must be in \[0, 1\]"),
    (PRConfig, "gamma", [0.0, 0.999], [1.0, -0.01], r"gamma must be in \[0, 1\)"),
    (PRConfig, "beta", [0.01, 0.999], [0.0, 1.0], r"beta must be in \(0, 1\)"),
    (PRConfig, "eta", [1], [0, 2.0], "eta must be an integer >= 1"),
    (PRConfig, "delta", [0.0], [-0.01], "delta must be >= 0"),
    (PRConfig, "tau", [0], [-1, 1.0], "tau must be an integer >= 0"),
    (PRConfig, "mu", [1], [0, 10.0], "mu must be an integer >= 1"),
    (PRConfig, "protect", [0], [-1, 5.0], "protect must be an integer >= 0"),
    (PRConfig, "horizon", [0.01], [0.0], "horizon must be > 0"),
    (PRConfig, "horizon_growth", [0.0, 2.5], [-0.01], "horizon_growth must be >= 0"),
    (PRConfig, "credit_after", [0, 30000], [-1, 5.0], "credit_after must be an integer >= 0"),
    (PRConfig, "credit_per_slot", [0.0, 10.0], [-0.5, float("inf"), float("nan")], "credit_per_slot must be finite and >= 0"),
    (PRConfig, "late_explore", [0.0, 1.0], [-0.01, 1.01], r"late_explore must be in \[0, 1\]"),
    (PRConfig, "explore_from", [0.0, 1.0], [-0.01, 1.01], r"explore_from must be in \[0, 1\]"),
    (PRConfig, "new_rule_credit", [0.0, 2.5], [-0.01], "new_rule_credit must be >= 0"),
    (PRConfig, "forget", [0, 100], [-1, 1.5], "forget must be an integer >= 0"),
    (QConfig, "alpha", [0.001, 1.0], [0.0, 1.01], "need 0 < alpha <= 1, 0 <= epsilon <= 1, 0 <= gamma < 1"),
    (QConfig, "epsilon", [0.0, 1.0], [-0.01, 1.01], "need 0 < alpha <= 1, 0 <= epsilon <= 1, 0 <= gamma < 1"),
    (QConfig, "gamma", [0.0, 0.999], [1.0, -0.01], "need 0 < alpha <= 1, 0 <= epsilon <= 1, 0 <= gamma < 1"),
    (Geometry, "half_swing", [0.01], [0.0], "half_swing and foot_lateral must be positive"),
    (Geometry, "foot_lateral", [0.01], [0.0], "half_swing and foot_lateral must be positive"),
    (Geometry, "stability_margin", [0.0], [-0.01], "stability_margin must be >= 0"),
    (Geometry, "leg_pitch", [50.01], [50.0],
     r"leg_pitch \(50.0\) must exceed the full swing 2\*half_swing \(50.0\) or some tripods are unstable"),
]


@pytest.mark.parametrize("cls, field, allowed, refused, words", EDGES, ids=[f"{c.__name__}-{f}" for c, f, *_ in EDGES])
def test_each_parameter_is_checked_at_its_edge(cls, field, allowed, refused, words):
    for value in allowed:
        assert getattr(cls(**{field: value}), field) == value
    for value in refused:
        with pytest.raises(ValueError) as refused:
            cls(**{field: value})
        # The whole message of this check, between the config's separators (no more, no less).
        assert re.search(rf"(^|: |; ){words}(; |$)", str(refused.value)), refused.value


def test_a_config_with_several_faults_names_each_and_itself():
    with pytest.raises(ValueError) as refused:
        PVConfig(gamma=1.0, mu=0)
    text = str(refused.value)
    assert text.startswith("invalid PVConfig {'gamma': 1.0, ")
    assert text.endswith(": gamma must be in [0, 1); mu must be an integer >= 1")
    assert "invalid PRConfig" in _refusal(PRConfig, horizon=0.0)
    assert _refusal(QConfig, alpha=0.0).startswith("invalid QConfig {'alpha': 0.0, 'epsilon': 0.1, 'gamma': 0.9}")


def _refusal(cls, **kwargs) -> str:
    with pytest.raises(ValueError) as refused:
        cls(**kwargs)
    return str(refused.value)


def test_the_learners_check_their_sizes_and_their_rng():
    rng = np.random.default_rng(0)
    for build in (lambda r: PartialViewLearner(24, 64, r), lambda r: PartialRuleLearner(24, 6, r),
                  lambda r: QLearner(24, 64, r), lambda r: FeatureDetector(r)):
        with pytest.raises(TypeError, match="^rng must be a numpy.random.Generator$"):
            build(np.random.RandomState(0))
        build(rng)
    for n_features, n_actions in [(0, 64), (24, 0)]:
        with pytest.raises(ValueError, match="^n_features and n_actions must be positive$"):
            PartialViewLearner(n_features, n_actions, rng)
    assert PartialViewLearner(1, 1, rng, PVConfig(mu=1)).n_actions == 1
    with pytest.raises(ValueError, match="mu = 23 cannot hold the 24 order-1 views"):
        PartialViewLearner(24, 64, rng, PVConfig(mu=23))
    assert PartialViewLearner(24, 64, rng, PVConfig(mu=23, generate_views=False)).capacity == 24
    for n_features, n_legs in [(0, 6), (24, 0), (24, 63)]:
        with pytest.raises(ValueError, match=r"n_features must be positive and n_legs in \[1, 62\]"):
            PartialRuleLearner(n_features, n_legs, rng)
    assert PartialRuleLearner(1, 1, rng, PRConfig(mu=2)).n_actions == 2
    assert PartialRuleLearner(1, 62, rng, PRConfig(mu=2)).n_actions == 2 ** 62
    # The empty rule and one rule per feature of a situation; with leg_rules, 2 more per leg.
    assert PartialRuleLearner(24, 6, rng, PRConfig(mu=25)).n_rules == 1
    with pytest.raises(ValueError, match="mu = 24 cannot hold the initial rules and one situation's; use mu >= 25"):
        PartialRuleLearner(24, 6, rng, PRConfig(mu=24))
    assert PartialRuleLearner(24, 6, rng, PRConfig(mu=37, leg_rules=True)).n_rules == 13
    with pytest.raises(ValueError, match="use mu >= 37"):
        PartialRuleLearner(24, 6, rng, PRConfig(mu=36, leg_rules=True))


def test_the_handcoded_gait_checks_its_task_and_its_exploration():
    rng = np.random.default_rng(0)
    assert HandCodedGait(24, 64).exploration == 0.0 and HandCodedGait(30, 64).n_features == 30
    for n_features, n_actions in [(23, 64), (24, 32)]:
        with pytest.raises(ValueError, match="^the hand-coded gait needs the 24 leg features and the 64 joint actions$"):
            HandCodedGait(n_features, n_actions)
    for exploration in (-0.01, 1.01):
        with pytest.raises(ValueError, match=rf"exploration must be in \[0, 1\], got {exploration}"):
            HandCodedGait(24, 64, exploration, rng)
    assert HandCodedGait(24, 64, 1.0, rng).exploration == 1.0
    with pytest.raises(TypeError, match="^exploration > 0 needs a numpy.random.Generator rng$"):
        HandCodedGait(24, 64, 0.1, None)
    assert HandCodedGait(24, 64, 0.0, None).rng is None


def test_the_feature_detector_checks_its_rate_at_both_ends():
    rng = np.random.default_rng(0)
    for rate in (0.0, 1.0):
        assert FeatureDetector(rng, 3, rate).irrelevant_rate == rate
    for rate in (-0.01, 1.01):
        with pytest.raises(ValueError, match=rf"irrelevant_rate must be in \[0, 1\], got {rate}"):
            FeatureDetector(rng, 3, rate)
