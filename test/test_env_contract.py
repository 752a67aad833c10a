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


def test_an_unseeded_first_reset_takes_its_seed_from_gymnasiums_np_random():
    """Without a seed, reset() draws the run's seed from np_random (all 63 bits), so an environment
    whose np_random was seeded (gymnasium's reset(seed) does this) starts where that seed's run does."""
    import gymnasium as gym

    env, reference = HexapodGaitEnv(), HexapodGaitEnv()
    env._np_random, _ = gym.utils.seeding.np_random(5)
    drawn, _ = gym.utils.seeding.np_random(5)
    env.reset()
    reference.reset(seed=int(drawn.integers(2**63)))
    assert np.array_equal(env.task.robot.positions, reference.task.robot.positions)
