"""Experiment arms and learning curves: a learner configuration run in process per seed,
its rewards binned, and the two figures every report quotes (final mean, steps to 90%)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pv_gait.core.gait import is_tripod_gait
from pv_gait.core.learners import PRConfig, PVConfig, QConfig
from pv_gait.core.runner import RunResult, run
from pv_gait.core.stats import first_crossing
from pv_gait.core.task import FALL_REWARD, OPTIMAL_AVERAGE, TaskConfig

#: Rewards are kept as means over bins of this many steps.
BIN = 100
#: Moving-average window of steps_to_90pct, in steps.
CROSSING_WINDOW = 1000
#: Fraction of the run, at its end, that final_mean averages over.
FINAL_FRACTION = 0.1


def bin_rewards(rewards: np.ndarray) -> np.ndarray:
    """Mean reward of each complete bin of BIN steps (a trailing partial bin is dropped)."""
    usable = rewards.size - rewards.size % BIN
    return rewards[:usable].reshape(-1, BIN).mean(axis=1)


def final_means(curves: np.ndarray) -> np.ndarray:
    """Mean of the last FINAL_FRACTION of each binned curve (the last axis): the "final" reward."""
    n_final = max(1, int(round(curves.shape[-1] * FINAL_FRACTION)))
    return curves[..., -n_final:].mean(axis=-1)


def steps_to_90pct(curves: np.ndarray) -> "int | None":
    """First step at which the CROSSING_WINDOW moving average of the seeds' mean curve reaches 90% of the optimum."""
    crossing = first_crossing(curves.mean(axis=0), 0.9 * OPTIMAL_AVERAGE, CROSSING_WINDOW // BIN)
    return None if crossing is None else crossing * BIN


@dataclass(frozen=True)
class Arm:
    """One curve of a figure: an algorithm with its configuration."""

    label: str
    algorithm: str
    task: TaskConfig = field(default_factory=TaskConfig)
    pv: PVConfig = field(default_factory=PVConfig)
    q: QConfig = field(default_factory=QConfig)
    pr: PRConfig = field(default_factory=PRConfig)
    steps_factor: int = 1
    """Run length as a multiple of the experiment's horizon."""


@dataclass
class ArmRun:
    """Result of one arm on one seed."""

    experiment: str
    label: str
    seed: int
    binned: np.ndarray
    vetoes: int
    values_stored: int
    seconds: float
    steps: int
    tripod: bool = False
    """Whether the final tenth walks a tripod (>= 80% of its executed stepping commands)."""


def final_tripod(result: RunResult) -> bool:
    """Whether the final FINAL_FRACTION of a run walks a tripod (>= 80% of its executed stepping commands)."""
    steps = result.rewards.size
    tail = slice(steps - int(steps * FINAL_FRACTION), steps)
    return bool(is_tripod_gait(result.actions[tail], result.rewards[tail] == FALL_REWARD))


def run_arm(job: tuple[Arm, int, int]) -> ArmRun:
    """Run ``arm`` on ``seed`` for ``steps`` (times its steps_factor): one job of a process pool."""
    arm, seed, steps = job
    steps *= arm.steps_factor
    result = run(arm.algorithm, seed, steps, arm.task, arm.pv, arm.q, pr_config=arm.pr)
    return ArmRun("", arm.label, seed, bin_rewards(result.rewards), result.vetoes, result.values_stored, result.seconds,
                  steps, final_tripod(result))
