"""The learners people would pick instead, run on the same Gymnasium environment.

Stable-Baselines3 DQN and PPO, and XCS (the ``xcsf`` learning classifier
system: ternary conditions over the binary features, integer actions,
constant predictions, i.e. Wilson's XCS). They are an optional extra
(``pip install .[peers]``); :func:`peers_available` says whether it is there.

Every adapter takes the same step budget on ``pv_gait/HexapodGait-v0`` with
200-step episodes (the experiments' protocol), records the online reward of
every environment step (exploration included) and returns a policy for the
greedy evaluation. Settings are documented in docs/compare.md.
"""

from __future__ import annotations

import importlib.util
import os
import time
import warnings
from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.runner import make_env
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import TaskConfig

PEERS: tuple[str, ...] = ("dqn", "ppo", "xcs")
#: The vector code path of torch's kernels and of MKL, pinned for every SB3 run. Their float sums
#: differ between the AVX-512 and the AVX2 kernels, and a learning run amplifies the difference:
#: unpinned, a run's curve depends on the CPU it ran on (docs/algorithm.md, "Baselines").
#: AVX2 is the widest path every x86-64 server of the last decade has.
CPU_PATH: dict[str, str] = {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"}
#: DQN's replay buffer (SB3's default of 10^6 exceeds any run here; 50,000 holds a whole run).
DQN_BUFFER = 50_000

#: Library defaults ({}) and the candidates tried by tuning, per peer. Tuning
#: picks the best candidate on seeds disjoint from the reported ones.
CANDIDATES: dict[str, list[dict[str, Any]]] = {
    # SB3 DQN defaults: lr 1e-4, gamma 0.99, target update every 10,000 steps,
    # epsilon 1 -> 0.05 over 10% of the run, train every 4 steps, batch 32.
    "dqn": [
        {"gamma": 0.9, "learning_rate": 5e-4, "target_update_interval": 1000, "exploration_final_eps": 0.02},
        {"gamma": 0.9, "learning_rate": 1e-3, "target_update_interval": 500, "exploration_fraction": 0.05,
         "exploration_final_eps": 0.01, "batch_size": 64},
    ],
    # SB3 PPO defaults: lr 3e-4, n_steps 2048, batch 64, 10 epochs, gamma 0.99, no entropy bonus.
    "ppo": [
        {"gamma": 0.9, "n_steps": 512},
        {"gamma": 0.9, "n_steps": 256, "learning_rate": 1e-3, "ent_coef": 0.01},
    ],
    # xcsf defaults: population 2000, e0 0.01, beta 0.1, gamma 0.95, p_explore 0.9.
    # e0 is an absolute error: rewards here are tens to hundreds, so scale it.
    "xcs": [
        {"p_explore": 0.1, "gamma": 0.9, "e0": 5.0},
        {"p_explore": 0.1, "gamma": 0.9, "e0": 5.0, "beta": 0.2, "pop_size": 1000},
    ],
}


def peers_available() -> "str | None":
    """None if the peers extra is installed, else what is missing (one line)."""
    missing = [m for m in ("torch", "stable_baselines3", "xcsf") if importlib.util.find_spec(m) is None]
    if missing:
        return f"the peers extra is not installed (missing {', '.join(missing)}): pip install '.[peers]'"
    return None


@dataclass
class PeerRun:
    """One learner on one seed."""

    rewards: np.ndarray
    """Online reward of every environment step (exploration included)."""
    seconds: float
    """Wall-clock time of the learning run."""
    memory: dict[str, int]
    """What the learner stores: ``values`` (parameters or table entries) and extras."""
    policy: Callable[[np.ndarray, Collection[int]], int]
    """Greedy action for an observation (int8 vector) among the actions not excluded (the loop
    guard's, pv_gait.core.loop_guard), for the evaluation."""


class RewardLog(gym.Wrapper):
    """Records the reward of each of the first ``steps`` environment steps."""

    def __init__(self, env: gym.Env, steps: int) -> None:
        super().__init__(env)
        self.rewards = np.full(steps, np.nan)
        self.count = 0

    def step(self, action: Any) -> tuple:
        out = self.env.step(action)
        if self.count < self.rewards.size:
            self.rewards[self.count] = out[1]
        self.count += 1
        return out


def masked_argmax(scores: np.ndarray, exclude: Collection[int]) -> int:
    """The first index of the largest score among those not in ``exclude`` (argmax's tie rule)."""
    scores = scores.astype(float)
    scores[list(exclude)] = -np.inf
    return int(np.argmax(scores))


def pin_cpu_path() -> str:
    """Pin torch's and MKL's code path to :data:`CPU_PATH` and return the one torch uses.

    Both read it once, at their first use, so it holds only in a process that has not computed
    with torch yet: every comparison run is a fresh process. Warns when torch took another path
    (a CPU without AVX2, or torch already in use): such a run is still valid, but its numbers
    can differ from those of a pinned run in the last digits and, over a run, more.
    """
    os.environ.update(CPU_PATH)
    import torch

    used = torch.backends.cpu.get_cpu_capability()
    if used != CPU_PATH["ATEN_CPU_CAPABILITY"].upper():
        warnings.warn(f"torch computes with {used}, not the pinned {CPU_PATH['ATEN_CPU_CAPABILITY'].upper()}: "
                      "this run may not reproduce a pinned one", RuntimeWarning, stacklevel=2)
    return used


def _sb3(name: str, params: dict[str, Any], seed: int, k: int, steps: int) -> PeerRun:
    pin_cpu_path()
    import torch
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.logger import Logger

    torch.set_num_threads(1)  # one core per run; runs go in parallel
    log = RewardLog(make_env(TaskConfig(n_irrelevant=k)), steps)
    cls = {"dqn": DQN, "ppo": PPO}[name]
    params = dict(params)
    if "net_width" in params:  # two hidden layers of this width (SB3 defaults: 64 x 64)
        width = int(params.pop("net_width"))
        params["policy_kwargs"] = {"net_arch": [width, width]}
    if name == "dqn":
        params.setdefault("buffer_size", DQN_BUFFER)
    model = cls("MlpPolicy", log, seed=seed, device="cpu", verbose=0, **params)
    # A logger with no outputs: SB3's default one makes a directory under /tmp for every run.
    model.set_logger(Logger(folder=None, output_formats=[]))
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - start
    memory = {"values": int(sum(p.numel() for p in model.policy.parameters()))}
    if name == "dqn":
        # The replay buffer holds (obs, next obs, action, reward) per transition.
        memory["replay_values"] = min(steps, model.buffer_size) * (2 * (N_LEG_FEATURES + k) + 2)

    def policy(obs: np.ndarray, exclude: Collection[int] = ()) -> int:
        if not exclude:
            return int(model.predict(obs, deterministic=True)[0])
        # predict's own choice, made over the allowed actions: DQN's largest Q, PPO's most likely action
        with torch.no_grad():
            tensor = model.policy.obs_to_tensor(obs)[0]
            scores = model.q_net(tensor) if name == "dqn" else model.policy.get_distribution(tensor).distribution.probs
        return masked_argmax(scores.numpy().ravel(), exclude)

    return PeerRun(log.rewards, seconds, memory, policy)


def _xcs(params: dict[str, Any], seed: int, k: int, steps: int) -> PeerRun:
    import xcsf

    params = dict(params)
    p_explore = float(params.pop("p_explore", 0.9))  # xcsf's default
    n_features = N_LEG_FEATURES + k
    xcs = xcsf.XCS(x_dim=n_features, y_dim=1, n_actions=64, random_state=seed, omp_num_threads=1,
                   condition={"type": "ternary", "args": {"bits": 1}},
                   action={"type": "integer"}, prediction={"type": "constant"}, **params)
    rng = spawn_rngs(seed)["learner"]  # explore-or-exploit draws
    env = make_env(TaskConfig(n_irrelevant=k))
    obs, _ = env.reset(seed=seed)
    rewards = np.empty(steps)
    start = time.perf_counter()
    xcs.init_trial()
    for t in range(steps):
        xcs.init_step()
        action = xcs.decision(obs.astype(np.float64), bool(rng.random() < p_explore))
        obs, r, _, truncated, _ = env.step(action)
        # done at the episode's end: no bootstrapping across the new posture.
        xcs.update(float(r), bool(truncated))
        xcs.end_step()
        rewards[t] = r
        if truncated:
            xcs.end_trial()
            obs, _ = env.reset()
            xcs.init_trial()
    xcs.end_trial()
    seconds = time.perf_counter() - start
    # A macro-classifier: one ternary symbol per feature, its action, prediction, error, fitness.
    memory = {"values": int(xcs.pset_size()) * (n_features + 4), "classifiers": int(xcs.pset_size())}

    def policy(obs: np.ndarray, exclude: Collection[int] = ()) -> int:
        if exclude:  # the prediction array, whose best action decision() takes
            return masked_argmax(xcs.predict(obs.astype(np.float64).reshape(1, -1))[0], exclude)
        # A step of its own (match set built and cleared), learning nothing:
        # decision() calls without init_step/end_step overflow xcsf's stack.
        xcs.init_step()
        action = int(xcs.decision(obs.astype(np.float64), False))
        xcs.end_step()
        return action

    xcs.init_trial()

    return PeerRun(rewards, seconds, memory, policy)


def run_peer(name: str, params: dict[str, Any], seed: int, k: int, steps: int) -> PeerRun:
    """Run peer ``name`` with ``params`` (overriding the library defaults) for ``steps`` steps."""
    if name not in PEERS:
        raise ValueError(f"unknown peer {name!r}; choose from {', '.join(PEERS)}")
    problem = peers_available()
    if problem:
        raise RuntimeError(problem)
    if name == "xcs":
        return _xcs(params, seed, k, steps)
    return _sb3(name, params, seed, k, steps)
