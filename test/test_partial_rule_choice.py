"""How `pr` chooses among its rules, checked on hand-made rules: the guess of act (the seed paper's
formula, draw by draw), the relevance order's tie-break, the claims of tried orders, the situation
cache after learning, and the order in which rules are joined when targets are negative."""

from __future__ import annotations

import contextlib
import copy
import signal
from collections.abc import Iterator

import numpy as np
import pytest

from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig


@pytest.mark.parametrize(
    "commands, sizes",
    [
        # A names both legs: one action, one draw; the empty rule claims the other three (u^(1/3)).
        ([(0b11, 0b10)], [1.0, 3.0]),
        # A "leg 0 steps" and B "leg 1 steps" claim two actions each: the empty rule at least one.
        ([(0b01, 0b01), (0b10, 0b10)], [2.0, 2.0, 1.0]),
    ],
)
def test_act_guesses_with_the_seed_papers_formula_draw_by_draw(commands, sizes) -> None:
    """Each ranked rule's guess c (q + 2e (2u - 1)) + (1 - c)(q_min + u' spread), with u and u' the
    largest of as many uniform draws as actions it claims (u^(1 / n)); act picks an action of the
    rule with the highest guess (here every ranked rule wins some action)."""
    learner = PartialRuleLearner(3, 2, np.random.default_rng(7), PRConfig(replay=0, tau=0))
    features = np.array([True, False, False])
    slots = [learner._add(features.copy(), care, val) for care, val in commands]
    learner.q[slots], learner.e[slots], learner.i[slots] = 10.0, [5.0, 8.0][: len(slots)], 5
    learner._tested_in(np.array(slots), features)
    learner.q_min, learner.q_max = -10.0, 30.0
    ranked = slots + [0]
    assert learner.ranking(features).tolist() == ranked
    c, q, e = learner.confidence(np.array(ranked)), learner.q[ranked], learner.e[ranked]
    assert 0.1 < c[0] < 0.9 and c[-1] == 0.0  # partly confident: both terms of the guess count
    won = np.zeros(len(ranked), dtype=int)
    for _ in range(300):
        u = copy.deepcopy(learner.rng).random((2, len(ranked))) ** (1.0 / np.array(sizes))
        guess = c * (q + 2.0 * e * (2.0 * u[0] - 1.0)) + (1.0 - c) * (-10.0 + u[1] * 40.0)
        winner = learner.winner(features, learner.act(features))
        assert winner == ranked[int(np.argmax(guess))]
        won[ranked.index(winner)] += 1
    assert np.all(won > 20)  # every outcome was met


def test_relevance_ties_go_to_the_rule_with_more_evidence() -> None:
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0))
    features = np.array([True, True])
    older = learner._add(np.array([True, False]), 1, 1)  # the older slot, with less evidence
    newer = learner._add(np.array([False, True]), 1, 0)
    eta, table = learner.config.eta, learner._c_table
    # Find a partial confidence and errors whose relevance c / (1 + e) ties exactly with full confidence.
    found = [(k, e) for k in range(1, eta) for e in (1.0, 3.0, 7.0, 15.0)
             if table[k] / (1.0 + (table[k] * (1.0 + e) / table[eta] - 1.0)) == table[eta] / (1.0 + e)
             and table[k] * (1.0 + e) / table[eta] - 1.0 >= 0.0]
    assert found
    k, e = found[0]
    learner.i[older], learner.e[older] = k, table[k] * (1.0 + e) / table[eta] - 1.0
    learner.i[newer], learner.e[newer] = eta, e
    score = learner.confidence(np.array([older, newer])) / (1.0 + learner.e[[older, newer]])
    assert score[0] == score[1]
    assert learner.ranking(features).tolist() == [newer, older, 0]


def test_a_rule_claims_on_its_free_legs_only_the_orders_it_was_updated_with() -> None:
    learner = PartialRuleLearner(1, 2, np.random.default_rng(0), PRConfig(replay=0, tau=0, leg_rules=True))
    blind = PartialRuleLearner(1, 2, np.random.default_rng(0), PRConfig(replay=0, tau=0, leg_rules=True, claim_tried=False))
    assert learner.rule(2) == ((), {0: True})  # "leg 0 steps", leg 1 free
    on = np.array([True])
    for lrn in (learner, blind):
        lrn.learn(on, 0b11, 1.0, on)  # leg 0 steps with leg 1 stepping
    care, val = learner.claims(np.array([0, 2]))
    assert care.tolist() == [0, 0b11] and val.tolist() == [0, 0b11]  # the empty rule still claims all
    assert [x.tolist() for x in blind.claims(np.array([0, 2]))] == [[0, 0b01], [0, 0b01]]
    learner.learn(on, 0b01, 1.0, on)  # now also with leg 1 descending: leg 1 is free again
    assert [x.tolist() for x in learner.claims(np.array([2]))] == [[0b01], [0b01]]
    learner.learn(on, 0b11, 1.0, on)  # and stays free: both orders have been tried
    assert [x.tolist() for x in learner.claims(np.array([2]))] == [[0b01], [0b01]]
    learner.learn(on, 0b10, 1.0, on)  # the rule "leg 0 descends" with leg 1 stepping only
    assert [x.tolist() for x in learner.claims(np.array([1]))] == [[0b11], [0b10]]


def test_a_situation_looked_up_again_after_learning_sees_the_new_rules() -> None:
    learner = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0))
    features = np.array([True, False, False])
    assert learner.ranking(features).tolist() == [0]
    learner.learn(features, 1, 10.0, features)  # the same situation next: nothing else looked up between
    made = learner._keys[learner._key(features, 1, 1)]
    assert learner.ranking(features).tolist() == [made, 0]
    assert learner.winner(features, 1) == made and learner.greedy(features) == 1


def test_negative_targets_rank_the_agreeing_rules_by_the_spread_of_the_targets() -> None:
    """The rank c |q - target| + (1 - c)(q_max - q_min) with q_min = -100: the unconfident rule's
    term is the spread, 100 (not q_max + q_min), so it ranks after both confident rules."""
    learner = PartialRuleLearner(4, 2, np.random.default_rng(0), PRConfig(replay=0, delta=0.0, tau=1, mu=10))
    features, nothing_known = np.array([True, True, True, False]), np.array([False, False, False, True])
    learner.learn(features, 0b11, 0.0, nothing_known)  # rules (f0, 11), (f1, 11), (f2, 11); no error yet
    assert [learner.rule(s)[0] for s in (1, 2, 3)] == [(0,), (1,), (2,)]
    eta = learner.config.eta
    learner.q[1:4], learner.e[1:4], learner.i[1:4] = [-95.0, 0.0, -50.0], [1.0, 0.0, 1.0], [eta, 0, eta]
    # Next target -100: ranks slot 1 0.99 * 5 + 0.01 * 100 = 5.95, slot 3 0.99 * 50 + 1 = 50.5, slot 2
    # (c = 0) 100. The winner, slot 1, errs by 5 > delta: the first pair, slots 1 and 3, is joined.
    learner.learn(features, 0b11, -100.0, nothing_known)
    assert learner.rule(4) == ((0, 2), {0: True, 1: True}) and learner.n_rules == 5


def test_rules_that_tie_in_rank_are_joined_in_slot_order_however_many() -> None:
    """Twenty agreeing rules tie in rank: the first pair joined is the first two of them by slot, also
    where numpy's default sort (not stable beyond 16 elements) would pick others."""
    n = 31
    learner = PartialRuleLearner(n, 2, np.random.default_rng(0), PRConfig(replay=0, delta=0.0, tau=1, mu=100, cover=0))
    features, nothing_known = np.arange(n) < 30, np.arange(n) == 30
    learner.learn(features, 0b11, 0.0, nothing_known)  # rules (f0, 11) ... (f29, 11), in slots 1 ... 30
    assert learner.rule(11) == ((10,), {0: True, 1: True}) and learner.n_rules == 31
    eta = learner.config.eta
    # Next target 100 (spread 100). Slot 1 wins (c = 0.99, e = 0) and errs by 50; slots 2-10 know
    # nothing (rank 100); slots 11-30 predict the target (rank 0.01 * 100, all equal).
    learner.q[1], learner.e[1], learner.i[1] = 150.0, 0.0, eta
    learner.q[2:11], learner.e[2:11], learner.i[2:11] = 0.0, 0.0, 0
    learner.q[11:31], learner.e[11:31], learner.i[11:31] = 100.0, 10.0, eta
    learner.learn(features, 0b11, 100.0, nothing_known)
    assert learner.rule(31) == ((10, 11), {0: True, 1: True}) and learner.n_rules == 32


def test_with_one_target_seen_the_unknown_is_worth_that_target() -> None:
    """q_min = q_max = 10: an unconfident guess is 10 exactly, so the empty rule's 10 beats a confident
    rule predicting 9 (0.99 * 9 + 0.01 * 10), every time."""
    learner = PartialRuleLearner(3, 2, np.random.default_rng(3), PRConfig(replay=0, tau=0))
    features = np.array([True, False, False])
    a = learner._add(features.copy(), 0b11, 0b10)
    learner.q[a], learner.e[a], learner.i[a] = 9.0, 0.0, learner.config.eta
    learner._tested_in(np.array([a]), features)
    learner.q_min = learner.q_max = 10.0
    assert all(learner.act(features) != 0b10 for _ in range(50))
    assert learner.greedy(features) == 0b10  # the greedy policy trusts what is known


def test_the_action_search_agrees_with_brute_force_over_many_partial_rules() -> None:
    """Random rules with random partial and full commands: the greedy action's winner predicts the best value that
    any action's winner (its first ranked rule claiming it) predicts, found by trying all 16 actions."""
    rng = np.random.default_rng(11)
    n_legs, n_features = 4, 5
    learner = PartialRuleLearner(n_features, n_legs, np.random.default_rng(0), PRConfig(replay=0, tau=0, mu=200))
    for _ in range(60):
        view = rng.random(n_features) < 0.3
        care = (1 << n_legs) - 1 if rng.random() < 0.3 else int(rng.integers(1, 1 << n_legs))  # a third full
        slot = learner._add(view, care, int(rng.integers(0, 1 << n_legs)) & care)
        if slot is not None:
            learner.q[slot], learner.e[slot] = rng.normal(0.0, 10.0), rng.random() * 5.0
            learner.i[slot] = int(rng.integers(0, learner.config.eta + 1))
            learner._tested_in(np.array([slot]), view)  # as if tested widely: it competes wherever active
    learner.q_min, learner.q_max = -30.0, 30.0
    partial = 0
    for _ in range(300):
        features = rng.random(n_features) < 0.6
        ranked = learner.ranking(features)
        care, val = learner.claims(ranked)
        partial += int(np.sum(care[:-1] != (1 << n_legs) - 1))
        best = max(learner.q[ranked[np.flatnonzero((a ^ val) & care == 0)[0]]] for a in range(1 << n_legs))
        action = learner.greedy(features)
        assert learner.q[learner.winner(features, action)] == best
        assert learner.value(features) == best
    assert partial > 1000  # the searches met many partial claims


def test_equal_values_go_to_the_more_relevant_rule_however_many() -> None:
    """Thirty rules naming every leg, ranked by relevance; twenty of them tie on the best value: the greedy
    action is the most relevant of those twenty's (numpy's default sort is not stable beyond 16)."""
    learner = PartialRuleLearner(1, 6, np.random.default_rng(0), PRConfig(replay=0, tau=0))
    on = np.array([True])
    slots = [learner._add(on.copy(), 0b111111, action) for action in range(30)]
    learner.i[slots], learner.e[slots] = learner.config.eta, np.arange(30.0)  # relevance falls with the slot
    learner.q[slots] = [3.0] * 10 + [5.0] * 20
    assert learner.ranking(on).tolist() == slots + [0]
    assert learner.greedy(on) == 10 and learner.winner(on, 10) == slots[10]


def test_a_rule_behind_a_more_relevant_one_with_the_same_command_wins_nothing() -> None:
    """A (both legs: 01) is more relevant than C (01 too), so A wins 01 even though C predicts more;
    the best action is B's 10 (5 > A's 1)."""
    learner = PartialRuleLearner(2, 2, np.random.default_rng(0), PRConfig(replay=0, tau=0))
    a, b, c = (learner._add(np.array([i == 0, i == 2]), 0b11, val) for i, val in enumerate((0b01, 0b10, 0b01)))
    learner.q[[a, b, c]], learner.e[[a, b, c]], learner.i[[a, b, c]] = [1.0, 5.0, 9.0], [0.0, 1.0, 2.0], 10
    both = np.array([True, True])
    assert learner.ranking(both).tolist() == [a, b, c, 0]
    assert learner.greedy(both) == 0b10 and learner.value(both) == 5.0 and learner.winner(both, 0b01) == a


def test_leg_rules_claim_the_orders_tried_on_their_free_leg() -> None:
    """After "leg 0 steps, leg 1 descends" (01): "leg 0 steps" claims 01 only (leg 1 only seen
    descending), "leg 1 descends" claims 01 too; the untried leg rules and the empty rule claim as made."""
    learner = PartialRuleLearner(1, 2, np.random.default_rng(0), PRConfig(replay=0, tau=0, leg_rules=True))
    on = np.array([True])
    learner.learn(on, 0b01, 1.0, on)
    assert [learner.rule(s)[1] for s in range(1, 5)] == [{0: False}, {0: True}, {1: False}, {1: True}]
    care, val = learner.claims(np.arange(5))
    assert care.tolist() == [0, 0b01, 0b11, 0b11, 0b10] and val.tolist() == [0, 0, 0b01, 0b01, 0b10]


def test_every_lookup_after_learning_sees_the_rules_as_they_are() -> None:
    """After each learn(), the situations it looked up rank as a learner without the cache ranks them,
    also when the learn generated rules after updating (the cache's version must have moved on)."""
    rng = np.random.default_rng(2)
    learner = PartialRuleLearner(4, 2, np.random.default_rng(0), PRConfig(replay=0, delta=0.0, tau=2, mu=40, protect=0))
    situations = [np.array(s) for s in ([1, 1, 1, 0], [1, 1, 0, 1], [0, 1, 1, 1])]
    for step in range(120):
        now = situations[step % 3] if step % 4 else situations[0]
        after = now if step % 2 else situations[(step + 1) % 3]
        learner.learn(now.astype(bool), int(rng.integers(4)), float(rng.normal(0, 10)), after.astype(bool))
        fresh = copy.deepcopy(learner)
        fresh._cache = (-1, b"", ())
        for looked_up in (after, now):
            assert learner.ranking(looked_up.astype(bool)).tolist() == fresh.ranking(looked_up.astype(bool)).tolist()
    assert learner.rules_generated > 30 and learner.rules_removed > 0


@contextlib.contextmanager
def _fails_after(seconds: int) -> Iterator[None]:
    """Raise in the block if it runs longer than ``seconds`` (a search that loops fails, not hangs)."""
    def expire(signum, frame):
        raise TimeoutError(f"still running after {seconds} s")
    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_the_search_goes_past_a_partial_candidate_whose_actions_are_all_taken() -> None:
    """Greedy with action 11 excluded, by value: X (11, excluded) is skipped; P ("leg 1 descends":
    00 and 01) comes next, but A (00) and B (01) are more relevant, so P wins nothing; A's 00 is the
    answer. The walk must go on past P, not start over before it (it would come back to P for ever)."""
    learner = PartialRuleLearner(1, 2, np.random.default_rng(0), PRConfig(replay=0, tau=0, claim_tried=False))
    on = np.array([True])
    x, a, b, p = (learner._add(on.copy(), care, val) for care, val in ((0b11, 0b11), (0b11, 0b00), (0b11, 0b01),
                                                                       (0b10, 0b00)))
    learner.i[[x, a, b, p]] = learner.config.eta
    learner.e[[x, a, b, p]] = [0.0, 0.0, 0.0, 1.0]
    learner.q[[x, a, b, p]] = [30.0, 10.0, 9.0, 20.0]
    assert learner.ranking(on).tolist()[-1] == 0 and learner.ranking(on).tolist().index(p) == 3
    with _fails_after(10):
        assert learner.greedy(on, exclude={0b11}) == 0b00 and learner.greedy(on) == 0b11


def _wins_of_two_confident_rules(config: PRConfig, seed: int, scale: np.ndarray) -> np.ndarray:
    """Two rules of q 10 and 7 with wide intervals (e 4, c > 0) and the empty rule, which claims the
    two actions they leave; 300 calls of ``act``, each checked against the seed paper's guesses made
    from the same draws and moved to q + scale (g - q), rule by rule. Returns the wins per rule, in the
    ranking's order (the two rules, then the empty rule)."""
    learner = PartialRuleLearner(3, 2, np.random.default_rng(seed), config)
    features = np.array([True, False, False])
    slots = [learner._add(features.copy(), 0b11, val) for val in (0b01, 0b10)]
    learner.q[slots], learner.e[slots], learner.i[slots] = [10.0, 7.0], [4.0, 4.0], 8
    learner._tested_in(np.array(slots), features)
    learner.q_min, learner.q_max = -10.0, 30.0
    ranked = slots + [0]
    assert learner.ranking(features).tolist() == ranked
    c, q, e = learner.confidence(np.array(ranked)), learner.q[ranked], learner.e[ranked]
    assert c[0] > 0.0 and c[1] > 0.0 and c[2] == 0.0
    sizes = np.array([1.0, 1.0, 2.0])
    won = np.zeros(len(ranked), dtype=int)
    for _ in range(300):
        u = copy.deepcopy(learner.rng).random((2, len(ranked))) ** (1.0 / sizes)
        guess = c * (q + 2.0 * e * (2.0 * u[0] - 1.0)) + (1.0 - c) * (-10.0 + u[1] * 40.0)
        winner = learner.winner(features, learner.act(features))
        assert winner == ranked[int(np.argmax(q + scale * (guess - q)))]
        won[ranked.index(winner)] += 1
    return won


@pytest.mark.parametrize("credit_after, explore_from, scale",
                         [(0, 1.0, 0.1), (10 ** 6, 1.0, 1.0), (10 ** 6, 0.0, 0.1), (100, 0.5, 1.0)])
def test_after_the_turnover_phase_act_moves_each_guess_towards_q(credit_after, explore_from, scale) -> None:
    """With late_explore 0.1 each guess g becomes q + 0.1 (g - q) once explore_from x credit_after
    steps are learned (here from the start: credit_after 0, or explore_from 0), and stays the seed
    paper's g before (a step count not reached). Two rules of q 10 and 7 with wide intervals: the
    paper's guesses make either win, the scaled ones almost always the first, draw by draw as the
    formula says. Every guess is shrunk here, the empty rule's too (the narrow shrink off; its own
    test is below)."""
    config = PRConfig(replay=0, tau=0, late_explore=0.1, credit_after=credit_after, explore_from=explore_from,
                      shrink_confident_only=False)
    won = _wins_of_two_confident_rules(config, 3, np.full(3, scale))
    assert (won[1] > 20) == (scale == 1.0), won  # the second rule wins often only with the paper's guesses


@pytest.mark.parametrize("confident_only", [False, True])
def test_the_narrow_shrink_leaves_the_draws_of_the_empty_rule(confident_only) -> None:
    """With ``shrink_confident_only`` the late shrink q + 0.1 (g - q) applies to rules with c > 0 only;
    the empty rule (c = 0) keeps the seed paper's guess, draw by draw. Without it every guess is
    shrunk, and the empty rule (q 0, its draw over [-10, 30] shrunk to [-1, 3]) never beats the
    confident rules' q 10 and 7 +- 0.8."""
    config = PRConfig(replay=0, tau=0, late_explore=0.1, credit_after=0, shrink_confident_only=confident_only)
    won = _wins_of_two_confident_rules(config, 5, np.array([0.1, 0.1, 1.0 if confident_only else 0.1]))
    assert (won[2] > 20) == confident_only, won  # the empty rule wins often only with its full draw
