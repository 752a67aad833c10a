"""What a Gymnasium user relies on besides the dynamics: the default spaces, the configured feature
rate, the keys of info, and the refusal of a step before reset in its exact words."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.envs.hexapod_gait import HexapodGaitEnv


def test_a_step_before_reset_is_refused_in_words():
    with pytest.raises(RuntimeError) as error:
        HexapodGaitEnv().step(0)
    assert str(error.value) == "call reset() before step()"


def test_by_default_the_observation_is_the_papers_24_features():
    env = HexapodGaitEnv()
    assert env.observation_space.n == 24 and env.reset(seed=0)[0].shape == (24,)


@pytest.mark.parametrize("rate", [0.0, 1.0])
def test_the_irrelevant_features_follow_the_configured_rate(rate):
    env = HexapodGaitEnv(n_irrelevant=30, irrelevant_rate=rate)
    observations = [env.reset(seed=1)[0]] + [env.step(0b010101)[0] for _ in range(4)]
    assert np.all(np.array(observations)[:, 24:] == int(rate))


def test_info_reports_the_veto_and_the_advance():
    env = HexapodGaitEnv()
    env.reset(seed=0)
    _, reward, _, _, info = env.step(0b010101)  # a tripod: never vetoed
    assert set(info) == {"vetoed", "advance"} and info["vetoed"] is False and reward == info["advance"]
    _, reward, _, _, info = env.step(0b111111)  # every leg in the air: vetoed
    assert info == {"vetoed": True, "advance": 0.0} and reward == -50.0
