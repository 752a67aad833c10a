"""Statistical learning test, small enough for CI, with bounds that a broken learner fails.

Measured with these seeds (4 seeds, 8,000 steps, average over the last 2,000):
PV 14.30 (6.65, 9.47, 20.78, 20.29), Q-learning 1.76; random commands about
-41 (greedy-evaluation protocol) and -25 online. PV variants with a broken
part end far below the bound: no view generation -3.70, beta 0.5 -8.42,
eta 1 -12.22, gamma 0 (no bootstrapping) 3.09. The greedy policy after
training (learning off, 2,000 fresh steps, compare.evaluate): PV 9.62
(6.70, 1.97, 17.38, 12.44); all-descend scores 0.02, random -41.2, the
worst command -50.

The partial-rule learner `pr` (issue 13, below its targets), same seeds and length: 7.00
(6.15, 6.99, 4.81, 10.04); broken: beta 0.5 -6.82, eta 1 -5.21. At this length its generation
(tau 0: 13.00) and its bootstrapping (gamma 0: 3.51) do not help, so the test cannot catch their
loss; its greedy policy scores 5.42 (11.97, 1.67, 4.02, 4.01), above all-descend.
"""

from __future__ import annotations

import os
from typing import Callable

import numpy as np
import pytest

from pv_gait.core.runner import RunResult, run

SEEDS = range(4)
STEPS = 8000


@pytest.fixture(scope="module")
def trained() -> Callable[[str, int], RunResult]:
    """The runs, shared by the tests of this module. A fixture, not a module-level cache: mutation
    testing forks each mutant from a process that ran the suite, and would inherit the cache."""
    runs: dict[tuple[str, int], RunResult] = {}

    def get(algorithm: str, seed: int) -> RunResult:
        if (algorithm, seed) not in runs:
            runs[algorithm, seed] = run(algorithm, seed, STEPS)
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
    """Learning off, the learned greedy policy keeps walking: above doing nothing, far above random."""
    from pv_gait.tools.compare import evaluate_learner

    scores = [evaluate_learner(trained("pv", seed).learner, 0, seed) for seed in SEEDS]
    assert np.mean(scores) > 4.0  # measured 9.62; all-descend 0.02, random -41.2
    assert min(scores) > 0.5  # every seed's policy advances (the weakest measured 1.97)


def test_pr_learns_above_its_broken_variants_and_its_greedy_policy_beats_standing_still(trained, final_average):
    if os.environ.get("MUTANT_UNDER_TEST"):
        # Under `make mutate` (mutmut sets this): 28 s for each pr mutant it would run for; pr's
        # unit tests (test_partial_rules) carry pr's mutation score. Everywhere else it runs.
        pytest.skip("pr's statistical test is left out of mutation runs")
    from pv_gait.tools.compare import evaluate_learner

    assert final_average("pr") > 2.0  # measured 7.00; beta 0.5 ends at -6.82, eta 1 at -5.21
    scores = [evaluate_learner(trained("pr", seed).learner, 0, seed) for seed in SEEDS]
    assert np.mean(scores) > 1.0  # measured 5.42; all-descend 0.02, random -41.2, the worst command -50


def test_random_commands_are_far_below_the_trained_learner(final_average):
    from pv_gait.core.seeding import spawn_rngs
    from pv_gait.core.task import GaitTask

    rng = np.random.default_rng(0)
    rngs = spawn_rngs(0)
    task = GaitTask(rngs["robot"], rngs["features"])
    rewards = [task.step(int(rng.integers(64)))[0] for _ in range(4000)]
    assert np.mean(rewards) < -15.0
    assert np.mean(rewards) < final_average("pv") - 30.0
