"""Statistical learning test, small enough for CI: PV clearly learns, Q-learning does not yet."""

from __future__ import annotations

import numpy as np

from pv_gait.core.runner import run

SEEDS = range(4)
STEPS = 8000


def final_average(algorithm: str) -> float:
    return float(np.mean([run(algorithm, seed, STEPS).rewards[-2000:].mean() for seed in SEEDS]))


def test_pv_beats_q_learning_and_a_fixed_threshold_on_a_short_horizon():
    pv, q = final_average("pv"), final_average("qlearning")
    # Measured with these seeds: PV about 12.0, Q-learning about 1.2, random
    # commands about -25. A learner that stopped learning or a broken update
    # stays near the random level.
    assert pv > 5.0
    assert pv > q + 5.0


def test_random_commands_are_far_below_the_learners():
    rng = np.random.default_rng(0)
    from pv_gait.core.seeding import spawn_rngs
    from pv_gait.core.task import GaitTask

    rngs = spawn_rngs(0)
    task = GaitTask(rngs["robot"], rngs["features"])
    rewards = [task.step(int(rng.integers(64)))[0] for _ in range(4000)]
    assert np.mean(rewards) < -15.0
