"""The loop guard of the deployable policies, and the greedy choice of every learner with actions
excluded: hand-made situations, one behaviour each."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.learners.base import GreedyPolicy, argmax_excluding
from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig
from pv_gait.core.learners.partial_views import PartialViewLearner
from pv_gait.core.learners.qlearning import QLearner
from pv_gait.core.loop_guard import LoopGuard

A, B = np.array([True, False]), np.array([False, True])


C = np.array([True, True])


def test_coming_back_without_reward_bars_the_command_that_came_back_where_it_was_taken():
    """One exclude per step, for the situation the robot is in, then what the command brought."""
    guard = LoopGuard(4)
    assert guard.exclude(A) == ()  # never seen
    guard.record(A, 3, 0.0)
    assert guard.exclude(A) == (3,)  # 3 changed nothing: back in A at once
    guard.record(A, 1, -50.0)  # a veto gains nothing either
    assert guard.exclude(A) == (1, 3)  # bars add up
    guard.record(A, 2, 0.0)
    assert guard.exclude(B) == ()  # 2 left A for a situation not seen before
    guard.record(B, 0, 0.0)
    assert guard.exclude(A) == (1, 3)  # back in A through B: 0 is barred in B, where it was taken
    guard.record(A, 2, 0.0)
    assert guard.exclude(B) == (0,)  # and 2, which came back to B, in A
    guard.record(B, 1, 0.0)
    assert guard.exclude(A) == (1, 2, 3) and guard.loops == 5


def test_a_loop_with_a_rewarded_step_bars_nothing_and_a_reward_lifts_every_bar():
    guard = LoopGuard(4)
    assert guard.exclude(A) == ()
    guard.record(A, 3, 1.29)
    assert guard.exclude(B) == ()
    guard.record(B, 1, 0.0)
    assert guard.exclude(A) == ()  # the way back to A gained 1.29: not a loop
    guard.record(A, 3, 0.0)
    assert guard.exclude(B) == ()  # a loop B -> A -> B: 3 is barred, in A
    guard.record(B, 1, 0.0)
    assert guard.exclude(A) == (3,)
    guard.record(A, 2, 5.0)  # progress: every bar goes
    assert guard.exclude(B) == () and guard.loops == 2


def test_the_three_situation_loop_of_the_hexapod_is_left_at_its_entry():
    """Seed 102's greedy episode (docs/algorithm.md): in A (all legs down) tripod 21 lifts legs that
    are already advanced (B), 21 again changes nothing, all-descend (0) is back in A, and nothing was
    gained; 42, A's next best, is the way out."""
    best = {A.tobytes(): [21, 42, 0], B.tobytes(): [21, 0, 5]}
    guard, where, taken = LoopGuard(64), A, []
    for _ in range(7):
        barred = guard.exclude(where)
        action = next(a for a in best[where.tobytes()] if a not in barred)
        taken.append(action)
        after, reward = ((B, 1.29 if not taken[:-1] else 0.0) if where is A and action == 21 else
                         (B, 0.0) if action == 21 else (A, 0.0) if action == 0 else (C, 26.6))
        guard.record(where, action, reward)
        where = after
        if where is C:
            break
    assert taken == [21, 21, 0, 21, 0, 42]


def test_the_guard_remembers_only_its_most_recent_situations_and_forgets_them_on_reset():
    situations = [np.array([k == j for j in range(3)]) for k in range(3)]
    guard = LoopGuard(8, memory=2)
    for f in situations:
        guard.record(f, 5, 0.0)
    assert guard.exclude(situations[0]) == ()  # forgotten: no loop seen
    assert guard.exclude(situations[2]) == (5,)  # remembered: 5 (taken in situation 2) came back
    guard.reset()
    assert [guard.exclude(f) for f in situations] == [(), (), ()] and guard.loops == 1


def test_a_situation_where_every_command_is_barred_starts_over():
    guard = LoopGuard(2)
    guard.record(A, 0, 0.0)
    assert guard.exclude(A) == (0,)
    guard.record(A, 1, 0.0)
    assert guard.exclude(A) == ()


def test_a_guard_watching_the_posture_sees_a_loop_that_a_random_sensor_hides():
    """An irrelevant sensor that flips at every step makes every observation new: keyed on all the
    features the guard never sees the robot come back; keyed on the watched ones (the posture) it
    bars the command that came back, whatever the sensor says."""
    flip = [np.array([True, False, k % 2 == 0]) for k in range(4)]  # posture A, then a random bit
    everything, posture = LoopGuard(4), LoopGuard(4, watched=2)
    for guard in (everything, posture):
        guard.exclude(flip[0])
        guard.record(flip[0], 3, 0.0)
    assert everything.exclude(flip[1]) == () and everything.loops == 0
    assert posture.exclude(flip[1]) == (3,) and posture.loops == 1
    with pytest.raises(ValueError, match="fewer than the 2 watched"):
        posture.exclude(np.array([True]))


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_a_bad_size_or_reward_is_refused(bad):
    with pytest.raises(ValueError, match="n_actions must be an integer >= 1"):
        LoopGuard(bad)
    with pytest.raises(ValueError, match="memory must be an integer >= 1"):
        LoopGuard(4, bad)
    with pytest.raises(ValueError, match="watched must be an integer >= 1"):
        LoopGuard(4, watched=bad)
    with pytest.raises(ValueError, match="reward must be finite"):
        LoopGuard(4).record(A, 0, float("nan"))


def test_argmax_excluding_skips_the_excluded_and_draws_as_argmax_when_nothing_is():
    values = np.array([1.0, 5.0, 5.0, 3.0])
    assert argmax_excluding(values, (1, 2), np.random.default_rng(0)) == 3
    assert {argmax_excluding(values, (1,), np.random.default_rng(s)) for s in range(20)} == {2}
    draws = [argmax_excluding(values, (), np.random.default_rng(s)) for s in range(20)]
    from pv_gait.core.learners.base import argmax_random_tie
    assert draws == [argmax_random_tie(values, np.random.default_rng(s)) for s in range(20)]
    assert values.tolist() == [1.0, 5.0, 5.0, 3.0]  # untouched
    with pytest.raises(ValueError, match="every action is excluded"):
        argmax_excluding(values, (0, 1, 2, 3), np.random.default_rng(0))
    with pytest.raises(ValueError, match="action must be an integer in"):
        argmax_excluding(values, (4,), np.random.default_rng(0))


def trained_q(values: dict[bytes, list[float]]) -> QLearner:
    q = QLearner(2, 3, np.random.default_rng(0))
    for f, row in values.items():
        q._row(np.frombuffer(f, dtype=bool))[:] = row
    return q


def loop_world(policy, steps: int, reset=None) -> float:
    """A: command 0 stays in A (0); command 1 moves to B (+5). B: any command moves back to A (+5)."""
    where, total = A, 0.0
    for _ in range(steps):
        action = policy.act(where)
        after, r = (A, 0.0) if where is A and action == 0 else ((B, 5.0) if where is A else (A, 5.0))
        policy.learn(where, action, r, after)
        where, total = after, total + r
    return total


@pytest.mark.parametrize("keep_no_ops, total, loops", [(False, 65.0, 7), (True, 95.0, 1)])
def test_the_guarded_greedy_policy_leaves_a_loop_the_plain_one_stays_in(keep_no_ops, total, loops):
    """Values that overrate a command that changes nothing: plain greedy repeats it for ever. The
    guard takes the next best after one wasted step. Without keep_no_ops, back in A after the rewarded
    B, the values (learning is off) waste one step again: 0, then (5, 5, 0) per cycle, a loop closed
    at steps 1, 4, ..., 19; with it (the default) the no-op stays barred: one wasted step in all."""
    values = {A.tobytes(): [10.0, 9.0, 1.0], B.tobytes(): [2.0, 8.0, 1.0]}
    assert loop_world(GreedyPolicy(trained_q(values), loop_guard=False), 20) == 0.0
    guarded = GreedyPolicy(trained_q(values), keep_no_ops=keep_no_ops)
    assert loop_world(guarded, 20) == total
    assert guarded.guard.loops == loops


@pytest.mark.parametrize("make", [
    lambda: PartialViewLearner(2, 4, np.random.default_rng(0)),
    lambda: QLearner(2, 4, np.random.default_rng(0)),
    lambda: PartialRuleLearner(2, 2, np.random.default_rng(0), PRConfig(tau=0)),  # two legs: four actions
])
def test_every_learners_greedy_choice_avoids_the_excluded_actions(make):
    learner = make()
    for _ in range(200):  # some experience, so that values differ
        f = A if learner.rng.random() < 0.5 else B
        a = learner.act(f)
        learner.learn(f, a, float(a == 2) * 10.0 - float(a == 0) * 5.0, B if f is A else A)
    best = learner.greedy(A)
    second = learner.greedy(A, (best,))
    assert second != best
    assert learner.greedy(A, (best, second)) not in (best, second)
    assert learner.greedy(A, [a for a in range(4) if a != 1]) == 1


def test_pr_excludes_a_point_of_a_partial_claim_and_the_full_claims_in_value_order():
    learner = PartialRuleLearner(2, 2, np.random.default_rng(3), PRConfig(tau=0, claim_tried=False))
    f = np.array([True, False])
    step_leg0 = learner._add(f.copy(), 0b01, 0b01)  # claims actions 0b01 and 0b11
    full = learner._add(f.copy(), 0b11, 0b00)  # claims 0b00
    slots = np.array([step_leg0, full])
    learner.q[slots], learner.e[slots], learner.i[slots] = [20.0, 10.0], 1.0, learner.config.eta
    learner._tested_in(slots, f)
    assert learner.greedy(f) in (0b01, 0b11)
    assert learner.greedy(f, (0b01,)) == 0b11 and learner.greedy(f, (0b11,)) == 0b01
    assert learner.greedy(f, (0b01, 0b11)) == 0b00  # the next rule's action
    assert learner.greedy(f, (0b01, 0b11, 0b00)) == 0b10  # the empty rule's: the last one left
    with pytest.raises(ValueError, match="every action is excluded"):
        learner.greedy(f, (0, 1, 2, 3))


def test_the_greedy_evaluation_guards_the_posture_so_irrelevant_features_do_not_hide_a_loop():
    """`compare.evaluate` with 20 irrelevant features (a new observation at every step): a policy
    that always lets every leg down changes nothing after the first step, and the guard bars it in
    that posture; keyed on every feature the guard would never see the robot come back."""
    from pv_gait.core.task import TaskConfig
    from pv_gait.tools.compare import evaluate

    asked: list[tuple[int, ...]] = []

    def descend(obs: np.ndarray, exclude) -> int:
        asked.append(tuple(exclude))
        return next(a for a in range(64) if a not in exclude)  # 0: every leg descends

    evaluate(descend, TaskConfig(n_irrelevant=20), seed=0, steps=10)
    assert asked[0] == () and (0,) in asked[:4]


def test_argmax_excluding_breaks_a_tie_among_the_allowed_at_random():
    values = np.array([5.0, 5.0, 5.0, 1.0])
    assert {argmax_excluding(values, (0,), np.random.default_rng(s)) for s in range(20)} == {1, 2}


def test_the_greedy_policy_passes_watched_to_its_guard_and_a_reset_forgets_the_bars():
    values = {A.tobytes(): [10.0, 9.0, 1.0], B.tobytes(): [2.0, 8.0, 1.0]}
    assert GreedyPolicy(trained_q(values), watched=1).guard.watched == 1
    policy = GreedyPolicy(trained_q(values))
    policy.learn(A, 0, 0.0, A)
    assert policy.guard.exclude(A) == (0,)  # back in A without progress: command 0 is barred there
    policy.reset()
    assert policy.guard.exclude(A) == ()
    GreedyPolicy(trained_q(values), loop_guard=False).reset()  # no guard: nothing to forget, no error


@pytest.mark.parametrize("keep_no_ops", [False, True])
def test_keep_no_ops_keeps_a_command_that_changed_nothing_barred_after_progress(keep_no_ops: bool) -> None:
    """The cycle of the greedy policy of docs/algorithm.md ("Fading the rules that lock a command
    out"): in A, 3 changes nothing and gains nothing; the bar on it is lifted by the next rewarded step
    unless keep_no_ops keeps it, while a loop through B is forgiven by the reward as before. A new
    episode forgets both."""
    guard = LoopGuard(4, keep_no_ops=keep_no_ops)
    guard.exclude(A)
    guard.record(A, 3, 0.0)
    assert guard.exclude(A) == (3,)  # back in A at once
    guard.record(A, 2, 0.0)
    guard.exclude(B)
    guard.record(B, 1, 0.0)
    assert guard.exclude(A) == (3,)  # back in A through B: 1 is barred in B
    guard.record(A, 0, 50.0)  # progress
    assert guard.exclude(B) == ()  # the loop's bar is lifted either way
    guard.record(B, 2, 50.0)
    assert guard.exclude(A) == ((3,) if keep_no_ops else ())
    guard.reset()
    assert guard.exclude(A) == ()


def test_keep_no_ops_starts_over_when_every_command_is_barred() -> None:
    guard = LoopGuard(2, keep_no_ops=True)
    guard.exclude(A)
    guard.record(A, 0, 0.0)
    assert guard.exclude(A) == (0,)
    guard.record(A, 1, -50.0)
    assert guard.exclude(A) == ()  # both changed nothing: nothing is left to take, so nothing is barred
