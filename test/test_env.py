"""The Gymnasium environment: API conformance, semantics, and sameness with the task."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pv_gait.core.envs  # noqa: F401  (importing it registers the environment)
from hexapod_sim.model import LEGS, TRIPOD_A, TRIPOD_B
from pv_gait.core.envs import ENV_ID, HexapodGaitEnv
from pv_gait.core.runner import make_env, run
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import GaitTask, TaskConfig


@pytest.mark.parametrize("k", [0, 6])
def test_env_passes_gymnasium_env_checker(k):
    env = gym.make(ENV_ID, n_irrelevant=k, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    assert env.observation_space == gym.spaces.MultiBinary(24 + k)
    assert env.action_space == gym.spaces.Discrete(64)


def test_make_gives_200_step_episodes_and_max_episode_steps_changes_it():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, _ = env.step(0)
        steps += 1
        assert not terminated
        if truncated:
            break
    assert steps == 200
    short = gym.make(ENV_ID, max_episode_steps=7)
    short.reset(seed=0)
    assert [short.step(0)[3] for _ in range(7)] == [False] * 6 + [True]


def test_observation_is_int8_and_names_match_the_feature_layout():
    env = HexapodGaitEnv(n_irrelevant=3)
    obs, _ = env.reset(seed=1)
    assert obs.dtype == np.int8 and obs.shape == (27,)
    names = env.feature_names
    assert names[0] == f"On_the_air({LEGS[0]})" and names[-1] == "Random(3)"
    # complementary pairs: exactly one of On_the_air/On_the_ground per leg
    assert np.all(obs[0:6] + obs[6:12] == 1) and np.all(obs[12:18] + obs[18:24] == 1)


def test_tripod_gait_earns_the_documented_rewards_and_vetoes_cost_minus_50():
    env = HexapodGaitEnv()
    env.reset(seed=2)
    # Tripod posture: tripod A (L1, L3, R2) behind, tripod B advanced.
    env.unwrapped.task.robot.reset([-25.0 if leg in ("L1", "L3", "R2") else 25.0 for leg in LEGS])
    rewards = [env.step(a)[1] for a in (TRIPOD_A, 0, TRIPOD_B, 0) * 3]
    assert rewards == pytest.approx([50.0, 0.0] * 6)  # via odometry in metres: fp rounding
    one_side = 0b000111  # L1, L2, L3 lifted: never stable
    _, r, _, _, info = env.step(one_side)
    assert r == -50.0 and info["vetoed"]


def test_same_seed_same_episode_and_the_same_draws_as_gait_task():
    k = 4
    env = HexapodGaitEnv(n_irrelevant=k)
    obs, _ = env.reset(seed=5)
    rngs = spawn_rngs(5)
    task = GaitTask(rngs["robot"], rngs["features"], TaskConfig(n_irrelevant=k))
    np.testing.assert_array_equal(obs, task.observe().astype(np.int8))
    actions = np.random.default_rng(0).integers(64, size=300)
    for a in actions:
        obs, r, *_ = env.step(int(a))
        r_task, _ = task.step(int(a))
        assert r == r_task
        np.testing.assert_array_equal(obs, task.observe().astype(np.int8))


def test_a_new_episode_takes_the_draw_of_the_state_it_replaces():
    # The runner resets through the env; every control step draws the
    # irrelevant features once, as the ROS graph does (one state message a step).
    env = make_env(TaskConfig(n_irrelevant=5, reset_every=3))
    env.reset(seed=9)
    rngs = spawn_rngs(9)
    task = GaitTask(rngs["robot"], rngs["features"], TaskConfig(n_irrelevant=5))
    task.observe()
    for t in range(9):
        obs, _, _, truncated, _ = env.step(TRIPOD_A)
        task.step(TRIPOD_A)
        expected = task.reset() if (t + 1) % 3 == 0 else task.observe()
        if truncated:
            obs, _ = env.reset()
        np.testing.assert_array_equal(obs, expected.astype(np.int8))


def test_bad_actions_and_step_before_reset_raise_clear_errors():
    env = HexapodGaitEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    for bad in (-1, 64, 2.5, "3"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    with pytest.raises(ValueError, match="render_mode"):
        HexapodGaitEnv(render_mode="human")


def test_ansi_render_names_every_leg_and_rgb_render_shows_feet_in_the_air():
    env = HexapodGaitEnv(render_mode="ansi")
    env.reset(seed=3)
    env.step(TRIPOD_A)
    text = env.render()
    assert all(leg in text for leg in LEGS) and "reward" in text
    assert text.count("air") == 3
    rgb = HexapodGaitEnv(render_mode="rgb_array")
    rgb.reset(seed=3)
    ground = rgb.render()
    rgb.step(TRIPOD_A)
    lifted = rgb.render()
    assert ground.dtype == np.uint8 and ground.ndim == 3 and ground.shape[2] == 3
    red = lambda img: int(np.sum((img[..., 0] > 200) & (img[..., 1] < 80)))  # noqa: E731
    assert red(ground) == 0 and red(lifted) > 0


def test_runner_drives_the_env_and_learns_like_before():
    # Same code path as the experiments: PV through the env is deterministic per seed.
    a = run("pv", 4, 1500, TaskConfig(n_irrelevant=2))
    b = run("pv", 4, 1500, TaskConfig(n_irrelevant=2))
    np.testing.assert_array_equal(a.rewards, b.rewards)
    assert run("handcoded", 4, 1000).rewards[-200:].mean() > 24.0


def test_the_text_render_shows_each_leg_s_state_and_position_in_rows():
    env = HexapodGaitEnv(render_mode="ansi")
    env.reset(seed=3)
    env.unwrapped.task.robot.reset([-25.0, -12.5, 0.0, 12.5, 25.0, 3.25])
    assert env.render() == ("start\n"
                            "L1 ground  -25.0   R1 ground  +12.5\n"
                            "L2 ground  -12.5   R2 ground  +25.0\n"
                            "L3 ground   +0.0   R3 ground   +3.2\n")
    env.step(TRIPOD_A)
    lines = env.render().splitlines()
    assert lines[0] == f"step (L1,L3,R2): reward {env.unwrapped._last_reward:+.1f}"
    assert lines[1].startswith("L1 air     +25.0   R1 ground") and lines[2].split()[4] == "air"
    assert HexapodGaitEnv(render_mode="ansi").render() is None  # nothing to show before reset
    quiet = HexapodGaitEnv()
    quiet.reset(seed=0)
    assert quiet.render() is None  # no render mode


def test_the_rgb_render_draws_the_body_and_every_foot_where_it_is():
    """Top view, front to the right, 2 pixels per unit and a margin of 20: a grey body between the
    front and rear mounting points, a dark 13 x 13 square per foot on the ground, and a red ring
    (2 pixels wide, white inside) per foot in the air, centred on the foot's position."""
    env = HexapodGaitEnv(render_mode="rgb_array")
    env.reset(seed=3)
    robot = env.unwrapped.task.robot
    robot.set_state([25.0, -10.0, 25.0, -20.0, 25.0, 5.0], [True, False, True, False, True, False])
    img = env.render()
    g = robot.geometry
    h, w = int(2 * g.foot_lateral * 2) + 40, int(2 * (g.leg_pitch + g.half_swing) * 2) + 40
    assert img.shape == (h, w, 3) and img.dtype == np.uint8
    colour = lambda rgb: np.all(img == rgb, axis=-1)  # noqa: E731
    assert colour((170, 170, 170)).sum() == (2 * g.leg_pitch * 2) * (g.foot_lateral * 2)
    assert colour((170, 170, 170))[h // 2, w // 2]
    assert colour((30, 30, 30)).sum() == 3 * 13 * 13
    assert colour((220, 40, 40)).sum() == 3 * (13 * 13 - 9 * 9)
    for j in range(6):
        side = 1 if j < 3 else -1
        row = round(h / 2 - side * g.foot_lateral * 2)
        col = round(w / 2 + ((1, 0, -1)[j % 3] * g.leg_pitch + robot.positions[j]) * 2)
        square = img[row - 6: row + 7, col - 6: col + 7]
        if robot.in_air[j]:
            assert np.all(square[0] == (220, 40, 40)) and np.all(square[6, 2:11] == 255)
            assert np.all(square[1, 1] == (220, 40, 40)) and np.all(square[2, 2] == 255)
        else:
            assert np.all(square == 30)
        assert np.all(img[row - 7, col] == 255) and np.all(img[row, col + 7] == 255)  # nothing beyond
    assert colour((255, 255, 255)).sum() == h * w - (colour((170, 170, 170)).sum() + 6 * 13 * 13 - 3 * 9 * 9)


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
    env, reference = HexapodGaitEnv(), HexapodGaitEnv()
    env._np_random, _ = gym.utils.seeding.np_random(5)
    drawn, _ = gym.utils.seeding.np_random(5)
    env.reset()
    reference.reset(seed=int(drawn.integers(2**63)))
    assert np.array_equal(env.task.robot.positions, reference.task.robot.positions)
