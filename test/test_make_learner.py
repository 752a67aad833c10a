"""make_learner: the configuration given reaches the learner built, and an unknown name is refused
with the list of the known ones."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.learners import ALGORITHMS, PRConfig, PVConfig, QConfig, make_learner


@pytest.mark.parametrize(
    "algorithm, keyword, config",
    [
        ("pv", "pv_config", PVConfig(mu=123, beta=0.8)),
        ("qlearning", "q_config", QConfig(alpha=0.3, epsilon=0.2)),
        ("pr", "pr_config", PRConfig(mu=345, tau=1)),
    ],
)
def test_the_configuration_given_is_the_learners(algorithm, keyword, config):
    learner = make_learner(algorithm, 2, np.random.default_rng(0), **{keyword: config})
    assert learner.config == config


def test_an_unknown_algorithm_is_refused_with_the_known_names():
    with pytest.raises(ValueError) as error:
        make_learner("dqn", 0, np.random.default_rng(0))
    assert str(error.value) == "unknown algorithm 'dqn'; choose one of pv, qlearning, handcoded, pr"
    assert ALGORITHMS == ("pv", "qlearning", "handcoded", "pr")
