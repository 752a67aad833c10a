"""The in-process control loop: one task, one learner, one seed.

This is the code path every experiment and the benchmark share: act on the
Gymnasium environment (:mod:`pv_gait.core.envs`), execute, learn, with the robot
put in a new random posture after every ``reset_every`` steps (the
environment's ``max_episode_steps``). The step that ends an
episode is rewarded but not learned from: its outcome is replaced by the new
posture (the ROS graph does the same, see docs/interfaces.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import TimeLimit

from pv_gait.core.envs import HexapodGaitEnv
from pv_gait.core.learners import Learner, PRConfig, PVConfig, QConfig, make_learner
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import TaskConfig


@dataclass
class RunResult:
    """Outcome of one run."""

    rewards: np.ndarray
    """Reward of every step."""
    actions: np.ndarray
    """Action executed (or vetoed) at every step."""
    vetoes: int
    """Commands vetoed as unstable."""
    values_stored: int
    """Learner memory with the paper's accounting."""
    seconds: float
    """Wall-clock time of the loop."""
    learner: Learner = field(repr=False)
    """The learner in its final state."""


def make_env(task_config: TaskConfig = TaskConfig()) -> gym.Env:
    """The Gymnasium environment of ``task_config``: episodes of ``reset_every`` steps (endless if 0)."""
    env: gym.Env = HexapodGaitEnv(task_config.n_irrelevant, task_config.irrelevant_rate)
    return TimeLimit(env, task_config.reset_every) if task_config.reset_every else env


def control_step(env: gym.Env, learner: Learner, features: np.ndarray,
                 learn: bool = True) -> tuple[int, float, dict, np.ndarray]:
    """One step of the loop from the situation ``features``: act, execute, learn; returns (action,
    reward, the environment's info, the next situation's features). The step that ends an episode
    puts the robot in a new posture and is not learned from: the learner never sees its outcome,
    so it does not learn across a reset the action did not cause."""
    action = learner.act(features)
    obs, r, _, truncated, info = env.step(action)
    if truncated:
        obs, _ = env.reset()
    next_features = obs.view(bool)  # the env's int8 0/1 vector, seen as the learners' bools (no copy)
    if learn and not truncated:
        learner.learn(features, action, r, next_features)
    return action, r, info, next_features


def run(
    algorithm: str,
    seed: int,
    steps: int,
    task_config: TaskConfig = TaskConfig(),
    pv_config: PVConfig = PVConfig(),
    q_config: QConfig = QConfig(),
    learner: "Learner | None" = None,
    pr_config: PRConfig = PRConfig(),
    learn: bool = True,
    on_progress: "Callable[[int, float], None] | None" = None,
    progress_every: int = 1000,
) -> RunResult:
    """Run ``steps`` control steps of ``algorithm`` (or of ``learner``) from ``seed``.

    ``on_progress(steps_done, mean_reward_of_chunk)`` is called every
    ``progress_every`` steps and at the end.
    """
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    env = make_env(task_config)
    obs, _ = env.reset(seed=seed)
    if learner is None:
        learner = make_learner(algorithm, task_config.n_irrelevant, spawn_rngs(seed)["learner"], pv_config, q_config,
                               pr_config=pr_config)
    rewards = np.empty(steps)
    actions = np.empty(steps, dtype=np.int64)
    vetoes = 0
    features = obs.view(bool)  # as control_step views the next ones
    start = time.perf_counter()
    for t in range(steps):
        action, r, info, features = control_step(env, learner, features, learn)
        rewards[t] = r
        actions[t] = action
        vetoes += info["vetoed"]
        if on_progress is not None and ((t + 1) % progress_every == 0 or t + 1 == steps):
            done = t + 1
            on_progress(done, float(rewards[done - 1 - (done - 1) % progress_every : done].mean()))
    seconds = time.perf_counter() - start
    return RunResult(rewards, actions, vetoes, learner.values_stored, seconds, learner)
