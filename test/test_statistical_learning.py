"""Statistical learning test, small enough for CI, with bounds that a broken learner fails.

Measured with these seeds (4 seeds, 8,000 steps, average over the last 2,000):
PV 14.30 (6.65, 9.47, 20.78, 20.29), Q-learning 1.76; random commands about
-41 (greedy-evaluation protocol) and -25 online. PV variants with a broken
part end far below the bound: no view generation -3.70, beta 0.5 -8.42,
eta 1 -12.22, gamma 0 (no bootstrapping) 3.09. The greedy policy after
training (learning off, 2,000 fresh steps, compare.evaluate) with the loop
guard (docs/algorithm.md, "The deployable policy"): PV 20.32 (12.50, 19.32,
24.80, 24.67); without it 9.62 (6.70, 1.97, 17.38, 12.44); all-descend scores
0.02, random -41.2, the worst command -50.

The partial-rule learner `pr` turns its rules over fast until its turnover phase ends
(credit_after, 25,000 steps; with the default forget it keeps searching until then, issue 13,
docs/algorithm.md), so it runs 40,000 steps (PR_STEPS), same seeds, average over the last 2,000:
24.69 (24.66, 24.76, 24.66, 24.67); broken: beta 0.5 18.06, eta 1 -20.47, no generation (tau 0)
9.81, no bootstrapping (gamma 0) 5.68 (each the mean of the four seeds; the best seed of any broken
variant 19.31, of beta 0.5). Its greedy policy scores 24.75 with the loop guard (24.77, 24.75,
24.81, 24.67), 14.31 without (14.95, 17.40, 14.93, 9.97). (Session 27, the credit from 25,000; at
35,000 steps beta 0.5's best seed reached 19.51, so the run stays at 40,000.)
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Callable

import numpy as np
import pytest

from pv_gait.core.runner import RunResult, run
from pv_gait.core.task import TaskConfig

SEEDS = range(4)
STEPS = 8000
PR_STEPS = 40000


def _run(algorithm: str, seed: int) -> RunResult:
    return run(algorithm, seed, PR_STEPS if algorithm == "pr" else STEPS)


@pytest.fixture(scope="module")
def trained() -> Callable[[str, int], RunResult]:
    """The runs, shared by the tests of this module. A fixture, not a module-level cache: mutation
    testing forks each mutant from a process that ran the suite, and would inherit the cache.

    pr's four 40,000-step runs (some 40 s in one process) are made at its first request on both
    cores, in spawned workers: a run is a function of its seed alone, so where it runs changes no
    bit, and spawning (not forking) keeps the suite's DDS threads out of the workers."""
    runs: dict[tuple[str, int], RunResult] = {}

    def get(algorithm: str, seed: int) -> RunResult:
        if algorithm == "pr" and (algorithm, seed) not in runs:
            with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
                runs.update(zip([("pr", s) for s in SEEDS], pool.map(_run, ["pr"] * len(SEEDS), SEEDS)))
        if (algorithm, seed) not in runs:
            runs[algorithm, seed] = _run(algorithm, seed)
        return runs[algorithm, seed]
    return get


@pytest.fixture(scope="module")
def final_average(trained) -> Callable[[str], float]:
    return lambda algorithm: float(np.mean([trained(algorithm, seed).rewards[-2000:].mean() for seed in SEEDS]))


def test_pv_learns_well_above_its_broken_variants_and_q_learning(final_average):
    pv, q = final_average("pv"), final_average("qlearning")
    assert pv > 10.0  # measured 14.30; the broken variants of the docstring end at 3.09 or below
    assert pv > q + 8.0  # Q-learning 1.76


def test_the_greedy_policy_after_training_walks(trained):
    """Learning off, the learned greedy policy keeps walking: above doing nothing, far above random,
    and the loop guard lifts it well above the plain argmax that sticks in repeat loops."""
    scores, plain = _greedy_scores(trained, "pv")
    assert np.mean(scores) > 14.0  # measured 20.32; plain argmax 9.62, all-descend 0.02, random -41.2
    assert min(scores) > 6.0  # every seed's policy walks (the weakest measured 12.50)
    assert np.mean(scores) > np.mean(plain) + 4.0  # the guard's gain: measured +10.70


def _greedy_scores(trained, algorithm: str) -> tuple[list[float], list[float]]:
    """The greedy policy's scores on SEEDS with the loop guard and without it."""
    from pv_gait.tools.compare import evaluate_learner

    return tuple([evaluate_learner(trained(algorithm, seed).learner, TaskConfig(), seed, guard) for seed in SEEDS]
                 for guard in (True, False))


def test_pr_learns_above_its_broken_variants_and_its_guarded_greedy_policy_walks(trained, final_average):
    if os.environ.get("MUTANT_UNDER_TEST"):
        # Under `make mutate` (mutmut sets this): 2-3 minutes for each pr mutant it would run for; pr's
        # unit tests (test_partial_rules) carry pr's mutation score. Everywhere else it runs.
        pytest.skip("pr's statistical test is left out of mutation runs")
    assert final_average("pr") > 21.0  # measured 24.69; beta 0.5 ends at 18.06, tau 0 at 9.81, gamma 0 at 5.68
    scores, plain = _greedy_scores(trained, "pr")
    assert np.mean(scores) > 21.0  # measured 24.75; all-descend 0.02, random -41.2, the worst command -50
    assert np.mean(scores) > np.mean(plain) + 4.0  # the guard's gain: measured +10.44 (plain 14.31)


def test_random_commands_are_far_below_the_trained_learner(final_average):
    from pv_gait.core.seeding import spawn_rngs
    from pv_gait.core.task import GaitTask

    rng = np.random.default_rng(0)
    rngs = spawn_rngs(0)
    task = GaitTask(rngs["robot"], rngs["features"])
    rewards = [task.step(int(rng.integers(64)))[0] for _ in range(4000)]
    assert np.mean(rewards) < -15.0
    assert np.mean(rewards) < final_average("pv") - 30.0
