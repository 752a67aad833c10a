"""Q-learning and the hand-coded gait."""

from __future__ import annotations

import numpy as np
import pytest

from hexapod_sim.model import TRIPOD_A, TRIPOD_B, HexapodModel
from pv_gait.core.features import FeatureDetector
from pv_gait.core.learners import HandCodedGait, QConfig, QLearner, make_learner
from pv_gait.core.runner import run
from pv_gait.core.task import TaskConfig


def test_q_update_is_the_textbook_rule():
    q = QLearner(2, 3, np.random.default_rng(0), QConfig(alpha=0.5, gamma=0.9, epsilon=0.0))
    s, s2 = np.array([True, False]), np.array([False, True])
    q._row(s2)[:] = [1.0, 4.0, 2.0]
    q.learn(s, 1, 10.0, s2)
    assert q._row(s)[1] == pytest.approx(0.5 * (10.0 + 0.9 * 4.0))
    assert q.act(s) == 1  # greedy with epsilon 0
    q.learn(s, 1, 0.0, s2)  # a second update moves from the first value, by alpha of the error
    first = 0.5 * (10.0 + 0.9 * 4.0)
    assert q._row(s)[1] == pytest.approx(first + 0.5 * (0.9 * 4.0 - first))
    assert q._row(s)[[0, 2]].tolist() == [0.0, 0.0] and q._row(s2).tolist() == [1.0, 4.0, 2.0]  # nothing else moves
    for bad_action in (3, -1, 1.0, True):
        with pytest.raises(ValueError, match=r"action must be an integer in \[0, 3\)"):
            q.learn(s, bad_action, 1.0, s2)
    with pytest.raises(ValueError, match="reward must be finite, got nan"):
        q.learn(s, 1, float("nan"), s2)
    assert q._row(s)[1] == pytest.approx(first + 0.5 * (0.9 * 4.0 - first))  # refused updates change nothing
    assert QLearner(3, 4, np.random.default_rng(0)).values_stored == 2 ** 3 * 4
    assert QLearner(3, 4, np.random.default_rng(0), n_situations=5).values_stored == 20


def test_q_explores_with_probability_epsilon():
    q = QLearner(1, 64, np.random.default_rng(1), QConfig(epsilon=0.1))
    s = np.array([True])
    q._row(s)[5] = 100.0
    picks = np.array([q.act(s) for _ in range(5000)])
    assert np.mean(picks != 5) == pytest.approx(0.1 * 63 / 64, abs=0.015)


def test_q_memory_accounting_reports_the_full_table():
    assert make_learner("qlearning", 0, np.random.default_rng(0)).values_stored == 4096 * 64 == 262144
    assert make_learner("qlearning", 6, np.random.default_rng(0)).values_stored == 2**18 * 64


def test_handcoded_gait_walks_a_tripod_from_the_tripod_posture():
    robot = HexapodModel(np.random.default_rng(0))
    robot.reset([-25.0, 25.0, -25.0, 25.0, -25.0, 25.0])
    detector = FeatureDetector(np.random.default_rng(0))
    rule = HandCodedGait()
    actions, rewards = [], []
    for _ in range(12):
        a = rule.act(detector.detect(robot.in_air, robot.positions))
        actions.append(a)
        rewards.append(robot.step(a).advance)
    assert actions[:4] == [TRIPOD_A, 0, TRIPOD_B, 0]
    assert rewards == [50.0, 0.0] * 6


def test_handcoded_gait_walks_from_any_posture_without_falling():
    result = run("handcoded", 0, 20000, TaskConfig(reset_every=100))
    assert result.vetoes == 0
    assert result.rewards.mean() > 24.0  # near the optimum 25 despite 200 new postures


def test_handcoded_gait_ignores_irrelevant_features():
    rule = HandCodedGait(n_features=30)
    f = np.zeros(30, dtype=bool)
    f[6:12] = True  # all on the ground
    f[18:24] = True  # all behind
    a = rule.act(f)
    f[24:] = True
    assert rule.act(f) == a


@pytest.mark.parametrize("algorithm", ["pv", "qlearning", "handcoded"])
def test_same_seed_same_reward_sequence(algorithm):
    a = run(algorithm, 3, 1500, TaskConfig(n_irrelevant=2, reset_every=300))
    b = run(algorithm, 3, 1500, TaskConfig(n_irrelevant=2, reset_every=300))
    c = run(algorithm, 4, 1500, TaskConfig(n_irrelevant=2, reset_every=300))
    assert np.array_equal(a.rewards, b.rewards) and np.array_equal(a.actions, b.actions)
    assert not np.array_equal(a.rewards, c.rewards)


def test_unknown_algorithm_is_rejected():
    with pytest.raises(ValueError, match="unknown algorithm"):
        make_learner("sarsa", 0, np.random.default_rng(0))


def test_greedy_takes_the_best_known_action_and_breaks_ties_at_random():
    """Q's greedy never explores; where values tie (an unseen situation) every tied action can come."""
    q = QLearner(2, 4, np.random.default_rng(0), QConfig(epsilon=1.0))
    s = np.array([True, False])
    q._row(s)[:] = [1.0, 3.0, 3.0, -1.0]
    picks = {q.greedy(s) for _ in range(200)}
    assert picks == {1, 2}
    assert {q.greedy(np.array([False, True])) for _ in range(200)} == {0, 1, 2, 3}
    pv = make_learner("pv", 0, np.random.default_rng(1))
    fresh = np.zeros(24, dtype=bool)
    fresh[[6, 7, 8, 9, 10, 11, 18, 19, 20, 21, 22, 23]] = True  # all on the ground, all behind
    assert len({pv.greedy(fresh) for _ in range(300)}) > 50  # nothing learned: all 64 values tie at 0


def test_the_greedy_policy_wraps_a_learner_and_refuses_one_without_greedy():
    from pv_gait.core.learners.base import GreedyPolicy

    q = QLearner(2, 4, np.random.default_rng(0), QConfig(epsilon=1.0))
    s = np.array([True, False])
    q._row(s)[:] = [1.0, 3.0, 0.0, -1.0]
    policy = GreedyPolicy(q)
    assert (policy.n_features, policy.n_actions, policy.values_stored) == (2, 4, 16)
    assert all(policy.act(s) == 1 for _ in range(50))  # epsilon 1 would explore; the policy does not
    policy.learn(s, 3, 100.0, s)
    assert q._row(s).tolist() == [1.0, 3.0, 0.0, -1.0]  # evaluation learns nothing
    with pytest.raises(TypeError, match="^FeatureDetector has no greedy action$"):
        GreedyPolicy(FeatureDetector(np.random.default_rng(0)))  # type: ignore[arg-type]
