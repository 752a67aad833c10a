"""The partial-rule learner (`pr`): its search, statistics, generation, determinism and checkpoints;
and the pinned run of the paper's `pv`, which `pr` must not move."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from pv_gait.core.learners import make_learner
from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig, find_action
from pv_gait.core.runner import run
from pv_gait.core.seeding import spawn_rngs

L1, L2, R1 = 1 << 0, 1 << 1, 1 << 3


def test_find_action_avoids_the_more_relevant_claims() -> None:
    # Candidate "L1 steps"; a more relevant rule claims "L1 steps and R1 steps" (clause on R1).
    action = find_action(L1, L1, [(R1, R1)], default=R1 | L2)
    assert action is not None and action & L1 and not action & R1 and action & L2  # L2 kept from the default
    # A more relevant rule claiming every action with R1 stepping or R1 descending covers it all.
    assert find_action(L1, L1, [(R1, R1), (R1, 0)], default=0) is None
    # Clauses already met by the default cost nothing.
    assert find_action(0, 0, [(L1 | L2, L1 | L2)], default=L1) == L1


def test_find_action_searches_past_a_bad_default() -> None:
    clauses = [(L1, 0), (L2, L2)]  # L1 must step, L2 must descend
    assert find_action(0, 0, clauses, default=L2) == L1


def test_find_action_agrees_with_brute_force_on_random_claims() -> None:
    """Found exactly when some action of the command escapes every clause, and then a valid one."""
    rng = np.random.default_rng(4)
    for _ in range(2000):
        legs = int(rng.integers(1, 7))
        care = int(rng.integers(0, 1 << legs)) & int(rng.integers(0, 1 << legs))
        val = int(rng.integers(0, 1 << legs)) & care
        clauses = []
        points = rng.random() < 0.5  # every clause naming every free leg: points, as full commands give
        for _ in range(int(rng.integers(0, 1 << legs))):
            r = ((1 << legs) - 1 if points else int(rng.integers(1, 1 << legs))) & ~care
            if r:
                clauses.append((r, int(rng.integers(0, 1 << legs)) & r))
        ok = [x for x in range(1 << legs) if (x & care) == val and all((x & r) != v for r, v in clauses)]
        found = find_action(care, val, clauses, default=int(rng.integers(0, 1 << legs)))
        assert (found is None) == (not ok)
        if found is not None:
            assert found in ok


def trained(steps: int = 1500, seed: int = 3, **config: object) -> PartialRuleLearner:
    learner = PartialRuleLearner(24, 6, spawn_rngs(seed)["learner"], PRConfig(replay=0, **config))  # type: ignore[arg-type]
    run("pr", seed, steps, learner=learner)
    return learner


@pytest.fixture(scope="module")
def learner() -> PartialRuleLearner:
    return trained(leg_rules=True)


def situations(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        air, adv = rng.random(6) < 0.3, rng.random(6) < 0.5
        out.append(np.concatenate([air, ~air, adv | air, ~(adv | air)]))
    return out


def test_search_finds_the_best_winner_value(learner: PartialRuleLearner) -> None:
    """The rule-ordered search equals brute force over the 64 actions (here only, as a check)."""
    for features in situations(60):
        brute = max(learner.q[learner.winner(features, a)] for a in range(64))
        assert learner.value(features) == pytest.approx(brute)
        action = learner.greedy(features)
        assert learner.q[learner.winner(features, action)] == pytest.approx(brute)


def test_ranking_lists_the_competing_rules_by_relevance_down_to_the_empty_rule(learner: PartialRuleLearner) -> None:
    relevant_seen = 0
    for features in situations(20, seed=2):
        ranked = learner.ranking(features)
        assert ranked[-1] == 0 and np.all(learner.in_use[ranked])
        assert np.all(learner.view[ranked][:, ~features].sum(axis=1) == 0)  # all active
        assert not (learner.support[ranked] & ~features).any()  # and tested in situations like this one
        relevance = learner.confidence(ranked) / (1.0 + learner.e[ranked])
        assert np.all(np.diff(relevance[:-1]) <= 0) and np.all(relevance[:-1] >= relevance[-1])
        competing = learner.competing(features)
        relevant = competing[learner.confidence(competing) > 0]
        assert set(relevant.tolist()) <= set(ranked.tolist())  # every relevant one is in
        relevant_seen += relevant.size
    assert relevant_seen > 0
    with pytest.raises(ValueError, match="expected a feature vector of length 24"):
        learner.ranking(np.zeros(23, dtype=bool))


def test_act_returns_an_action_its_winner_claims(learner: PartialRuleLearner) -> None:
    for features in situations(30, seed=1):
        action = learner.act(features)
        w = learner.winner(features, action)
        care, val = learner.claims(np.array([w]))
        assert (action ^ int(val[0])) & int(care[0]) == 0


def test_targets_bootstrap_on_the_next_situation_and_errors_decide_generation() -> None:
    """target = r + gamma * (the best winner q next, or the recorded next action's winner q); a winner
    within delta of its target generates nothing; each win is counted with decay."""
    s1, s2 = np.array([True, False, False]), np.array([False, True, True])
    learner = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0, tau=1, delta=25.0, horizon=100.0))
    learner.learn(s2, 1, 20.0, s1)  # nothing known next: target 20 (error 20 < delta); rules (f1, step), (f2, step)
    f1_step = learner._keys[learner._key(np.array([False, True, False]), 1, 1)]
    assert learner.q[f1_step] == 20.0 and learner.wins[0] == 1.0  # the empty rule was the winner
    recorded = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, gamma=0.9))
    recorded.learn(s2, 1, 20.0, s1)
    recorded.learn(s1, 1, 5.0, s2, next_action=1)  # the recorded next action's winner: q = 20
    recorded.learn(s1, 0, 5.0, s2, next_action=0)  # only the empty rule claims "descend" in s2: 0
    f0 = np.array([True, False, False])
    assert recorded.q[recorded._keys[recorded._key(f0, 1, 1)]] == pytest.approx(5.0 + 0.9 * 20.0)
    assert recorded.q[recorded._keys[recorded._key(f0, 1, 0)]] == pytest.approx(5.0)
    with pytest.raises(ValueError, match="^reward must be finite, got nan$"):
        recorded.learn(s1, 0, float("nan"), s2)
    best = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, gamma=0.8))
    best.learn(s2, 1, 20.0, s1)
    best.learn(s1, 0, 5.0, s2)  # without a recorded action: the best action's winner next, 20
    assert best.q[best._keys[best._key(f0, 1, 0)]] == pytest.approx(5.0 + 0.8 * 20.0)
    # The winner (f1, step) now predicts 20; a target of 25 is within delta = 25: nothing generated.
    generated = learner.rules_generated
    learner.learn(s2, 1, 25.0, s1)
    assert learner.rules_generated == generated
    w = int(learner.ranking(s2)[0])
    assert learner.wins[w] == 1.0 and learner.last_win[w] == learner.steps
    learner.steps += 49  # the next win comes 50 steps later: the count decays by exp(-50 / 100)
    learner.learn(s2, 1, 60.0, s1)  # and this target is about 35 off: the pair (f1, step) + (f2, step) is made
    assert learner.wins[w] == pytest.approx(np.exp(-0.5) + 1.0)
    assert learner.rules_generated == generated + 1
    assert learner.rule(int(np.flatnonzero(learner.in_use)[-1])) == ((1, 2), {0: True})


def test_generation_unites_views_and_commands() -> None:
    learner = PartialRuleLearner(3, 2, np.random.default_rng(0), PRConfig(replay=0, delta=0.0, tau=3, leg_rules=True))
    features = np.array([True, True, False])
    learner.learn(features, 0b01, 5.0, features)  # rules (f0, 01), (f1, 01), leg rules agree
    learner.learn(features, 0b01, 30.0, features)  # winner wrong by > delta: pairs joined
    rules = [learner.rule(s) for s in np.flatnonzero(learner.in_use)]
    assert ((0, 1), {0: True, 1: False}) in rules  # views f0 + f1 with the full command
    assert learner.rules_generated >= 3


def test_generation_joins_the_best_ranked_pairs_first_and_at_most_tau() -> None:
    """Agreeing rules are ranked by c |q - target| + (1 - c)(q_max - q_min) before the update
    (ascending: the confident and nearly right first) and joined in the order (0,1), (0,2), (1,2), ..."""
    learner = PartialRuleLearner(4, 2, np.random.default_rng(0), PRConfig(replay=0, delta=0.0, tau=2, mu=10))
    features, nothing_known = np.array([True, True, True, False]), np.array([False, False, False, True])
    learner.learn(features, 0b11, 0.0, nothing_known)  # rules (f0, 11), (f1, 11), (f2, 11); no error yet
    assert [learner.rule(s)[0] for s in (1, 2, 3)] == [(0,), (1,), (2,)] and learner.n_rules == 4
    eta = learner.config.eta
    learner.q[1:4], learner.e[1:4], learner.i[1:4] = [95.0, 201.0, 0.0], [1.0, 1.0, 0.0], [eta, eta, 0]
    # The next target is 100 (nothing known next), the spread 100 - 0. Ranks: slot 1 0.99 * 5 + 0.01 * 100
    # = 5.95, slot 3 (c = 0) 100, slot 2 0.99 * 101 + 1 = 100.99: order 1, 3, 2. The winner (slot 1,
    # the most relevant) errs by 5 > delta, so the pairs (1, 3) then (1, 2) are joined, and no third.
    learner.learn(features, 0b11, 100.0, nothing_known)
    assert learner.rules_generated == 3 + 2 and learner.n_rules == 6
    assert [learner.rule(s) for s in (4, 5)] == [((0, 2), {0: True, 1: True}), ((0, 1), {0: True, 1: True})]


def test_generation_unites_partial_commands_leg_by_leg() -> None:
    learner = PartialRuleLearner(1, 2, np.random.default_rng(0), PRConfig(replay=0, delta=0.0, tau=1, mu=20, leg_rules=True))
    assert [learner.rule(s)[1] for s in range(1, 5)] == [{0: False}, {0: True}, {1: False}, {1: True}]
    learner.learn(np.array([True]), 0b11, 10.0, np.array([True]))
    # Agreeing with "both legs step": the two leg rules "L step" and the new (f0, 11); all unconfident,
    # so ranked as they stand; the first pair joins the two leg rules: no view, both legs step.
    assert learner.rule(6) == ((), {0: True, 1: True}) and learner.rules_generated == 2


def test_rules_are_never_duplicate_or_inconsistent() -> None:
    learner = trained(3000, seed=5, leg_rules=True, mu=300, protect=100)
    slots = np.flatnonzero(learner.in_use)
    keys = {learner._key(learner.view[s], learner.care[s], learner.val[s]) for s in slots}
    assert len(keys) == slots.size == learner.n_rules <= 300
    assert np.all((learner.val[slots] & ~learner.care[slots]) == 0)
    assert learner.rules_removed > 0  # eviction ran under this small mu


def test_eviction_spares_the_initial_and_the_protected_rules() -> None:
    learner = trained(2000, seed=6, leg_rules=True, mu=200, protect=300)
    assert learner.in_use[: 1 + 12].all()  # the empty rule and the leg rules
    recent = learner.created[learner.in_use] > learner.steps - 300
    assert recent.any()


@pytest.mark.parametrize("credit, evicted", [(0.0, 2), (0.1, 1)])
def test_a_creation_credit_lets_a_long_unused_rule_go_before_a_never_used_one(credit, evicted) -> None:
    """Slot 1 won 20 times, the last at step 0; slot 2 was made at step 800 and never used. At step
    1000 (horizon 100) slot 1's usefulness is 20 e^-10 = 0.0009, slot 2's 0 without a creation
    credit and 0.1 e^-2 = 0.0135 with new_rule_credit 0.1: the least useful goes for the new rule."""
    learner = PartialRuleLearner(4, 1, np.random.default_rng(0),
                                 PRConfig(replay=0, mu=5, protect=10, horizon=100.0, tau=0, new_rule_credit=credit))
    f = np.eye(4, dtype=bool)
    for features, action in [(f[0] | f[1], 1), (f[2] | f[3], 0)]:
        learner.learn(features, action, 1.0, features)
    assert learner.in_use.all() and np.array_equal(learner.wins[1:], [credit] * 4)  # made, never used
    learner.steps = 999
    learner.created[1:], learner.wins[1:], learner.last_win[1:] = [0, 800, 0, 0], [20, credit, 5, 5], [0, 800, 990, 990]
    learner.learn(f[1], 0, 1.0, f[1])  # makes rule (feature 1, descend)
    assert learner.rules_removed == 1 and learner.rule(evicted) == ((1,), {0: False})


def test_eviction_removes_the_rule_with_the_fewest_recent_wins() -> None:
    """Usefulness = wins decayed by exp(-(now - last win) / horizon); the least useful rule past its
    protection goes, its slot and key are freed, and the new rule takes the slot. When every rule
    is protected, the new rule is not made."""
    learner = PartialRuleLearner(4, 1, np.random.default_rng(0), PRConfig(replay=0, mu=6, protect=10, horizon=100.0, tau=0))
    f = np.eye(4, dtype=bool)
    for features, action in [(f[0] | f[1], 1), (f[2] | f[3], 0), (f[0], 0)]:
        learner.learn(features, action, 1.0, features)
    step, descend = {0: True}, {0: False}
    assert [learner.rule(s) for s in range(6)] == [((), {}), ((0,), step), ((1,), step), ((2,), descend),
                                                   ((3,), descend), ((0,), descend)]
    learner.steps = 999  # learn() counts its step first: the first eviction happens at step 1000
    learner.created[:] = [0, 0, 0, 0, 998, 0]  # slot 4 is protected until step 1008
    learner.wins[1:6] = [10.0, 1.0, 0.5, 0.0, 2.0]
    learner.last_win[1:6] = [540.0, 1000.0, 1000.0, 1000.0, 900.0]
    # Usefulness at step 1000: slot 1 0.10, 2 1.0, 3 0.5, 5 0.74. Each learn below is in a situation
    # where only the empty rule claims the action, so no candidate's wins change, and makes one new rule.
    for feature, action, evicted in [(1, 0, 1), (2, 1, 3), (3, 1, 5), (0, 1, 2)]:
        before = learner.in_use.copy()
        learner.learn(f[feature], action, 1.0, f[feature])
        assert learner.in_use.all() and learner.rule(evicted) == ((feature,), {0: bool(action)})
        assert learner.created[evicted] == learner.steps and before.all()
    assert (learner.rules_removed, learner.rules_generated) == (4, 9)
    learner.learn(f[1], 1, 1.0, f[1])  # every rule is now younger than protect: nothing is made
    assert (learner.rules_removed, learner.rules_generated) == (4, 9)
    assert learner._key(f[1], 1, 1) not in learner._keys and sorted(learner._keys.values()) == list(range(6))
    assert [learner.rule(s) for s in range(1, 6)] == [((1,), descend), ((0,), step), ((2,), step), ((3,), descend),
                                                      ((3,), step)]
    learner.steps = 1007  # at 1008 slot 4 is exactly protect = 10 steps old: it may go, the others not yet
    learner.learn(f[2], 0, 1.0, f[2])
    assert learner.rules_removed == 5 and learner.rule(4) == ((2,), descend)


@pytest.mark.parametrize("credit", ["executed", "deciders", "losses", "vetoes"])
@pytest.mark.parametrize("bad_reward", [-50.0, 0.5])
@pytest.mark.parametrize("next_value", [0.0, 300.0])
def test_credit_counts_the_winner_of_an_avoided_action_as_a_use(credit: str, bad_reward: float,
                                                                  next_value: float) -> None:
    """A rule that rates a command low decides that command's value in its situation although the
    command is no longer executed: with credit_deciders its usefulness is refreshed there (it is not
    evicted for never winning the executed action), with credit_losses only if it predicts a negative
    return (a veto's -50 where nothing follows, not a poor 0.5, nor a veto before a situation worth
    300: -50 + 0.9 * 300 > 0), with credit_vetoes if its rewards were a loss (the veto's -50, whatever
    follows); by default only the executed action's winner counts."""
    config = PRConfig(replay=0, tau=0, credit_deciders=credit == "deciders", credit_losses=credit == "losses",
                      credit_vetoes=credit == "vetoes", credit_after=0)
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), config)
    here, there = np.array([True, False]), np.array([False, True])
    if next_value:
        learner.learn(there, 0, next_value, here)  # descending there is worth next_value
        learner.learn(there, 0, next_value, here)
    t0 = learner.steps
    for _ in range(3):
        learner.learn(here, 1, bad_reward, there)  # stepping here is vetoed (or poor)
    bad = learner._keys[learner._key(here, 1, 1)]
    assert learner.last_win[bad] == t0 + 3 and learner.confidence(np.array([bad]))[0] > 0
    assert (learner.q[bad] < 0) == (bad_reward < 0 and not next_value)
    wins = learner.wins[bad]
    learner.learn(here, 0, 60.0, there)  # descending is executed: the bad rule still decides "step"
    assert learner.winner(here, 1) == bad
    descend = learner.winner(here, 0)
    assert learner.last_win[descend] == t0 + 4  # the executed action's winner always counts
    if (credit == "deciders" or (credit == "losses" and learner.q[bad] < 0)
            or (credit == "vetoes" and bad_reward < 0)):
        assert learner.last_win[bad] == t0 + 4 and learner.wins[bad] > wins
    else:
        assert learner.last_win[bad] == t0 + 3 and learner.wins[bad] == wins
    assert learner.values_stored == (12 if credit == "vetoes" else 11) * config.mu  # r, and idle (forget)


def test_same_seed_same_run() -> None:
    a = run("pr", 7, 800).rewards
    b = run("pr", 7, 800).rewards
    c = run("pr", 8, 800).rewards
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_make_learner_builds_pr_with_irrelevant_features() -> None:
    learner = make_learner("pr", 6, np.random.default_rng(0))
    assert isinstance(learner, PartialRuleLearner) and learner.n_features == 30 and learner.n_actions == 64
    # 1,875 slots of 11 values and 1,000 remembered transitions of 5: more than pv's 23,808 here;
    # issue 13's memory target is at K = 0, 1,500 slots: 21,500
    assert learner.values_stored == 1875 * 11 + 5 * 1000
    assert make_learner("pr", 0, np.random.default_rng(0)).values_stored == 21_500 <= 23_808


def test_invalid_configuration_is_refused() -> None:
    with pytest.raises(ValueError, match="eta"):
        PRConfig(replay=0, eta=0)
    with pytest.raises(ValueError, match="mu"):
        PartialRuleLearner(24, 6, np.random.default_rng(0), PRConfig(replay=0, mu=10))


@pytest.mark.parametrize("field, bad, edge", [
    ("gamma", 1.0, 0.0), ("beta", 1.0, 0.5), ("eta", 0, 1), ("delta", -1.0, 0.0), ("tau", -1, 0), ("mu", 0, 1),
    ("mu_features", -1, 0), ("protect", -1, 0), ("horizon", 0.0, 1e-9), ("horizon_growth", -0.1, 0.0),
    ("credit_after", -1, 0), ("credit_after", 1.5, 0), ("credit_per_slot", -0.1, 0.0), ("credit_per_slot", math.nan, 0.0), ("cover", -1, 0), ("cover", 1.5, 0), ("alpha", 1.5, 1.0),
    ("alpha", -0.1, 0.0), ("settle_rate", 1.01, 1.0), ("settle_rate", 2.0, 0.0), ("settle_window", 0, 1),
    ("settle_window", 1.5, 1), ("late_explore", 1.01, 1.0), ("late_explore", -0.01, 0.0),
    ("explore_from", 1.01, 1.0), ("explore_from", -0.01, 0.0), ("new_rule_credit", -0.1, 0.0),
    ("forget", -1, 0), ("forget", 1.5, 1), ("retry_check", -1, 0), ("retry_check", 1.5, 0),
    ("retry_below", math.inf, -1e300), ("retry_below", math.nan, 0.0), ("retry_turnover", -1, 0),
    ("retry_turnover", 2.5, 1), ("retry_limit", -1, 0), ("retry_limit", 1.5, 0), ("replay", -1, 0), ("replay", 1.5, 0),
    ("replay_window", 0, 1), ("replay_window", 2.5, 1), ("replay_focus", 1.01, 1.0),
    ("replay_focus", -0.01, 0.0), ("replay_focus", math.nan, 0.0)])
def test_each_configuration_check_refuses_its_field_with_its_own_message_and_keeps_its_edge(field, bad, edge) -> None:
    with pytest.raises(ValueError, match=rf"invalid PRConfig \{{.*\}}: {field} must be [^;]*$"):
        PRConfig(**{field: bad})
    assert getattr(PRConfig(**{field: edge}), field) == edge


def test_pv_pinned_run_is_unchanged() -> None:
    """The paper's algorithm is the reproduction: its fixed-seed run must not move."""
    assert float(run("pv", 0, 2000).rewards.sum()) == -38999.05014405634


def test_inspect_shows_the_rules_that_decide_the_tripod_cycle(tmp_path, capsys) -> None:
    from pv_gait.core.inspection import describe_rules
    from pv_gait.core.persistence import save_checkpoint
    from pv_gait.tools.cli import main

    learner = trained(3000, seed=103)
    lines = describe_rules(learner, top=3)
    assert len(lines) == 4 + 3 and all("decided by" in line for line in lines[:4])
    assert lines[0].startswith("tripod A behind, on the ground: ") and lines[3].startswith("tripod B in the air: ")
    path = save_checkpoint(learner, tmp_path / "pr.npz", extra={"learned": 3000})
    assert main(["inspect", str(path), "--top", "3"]) == 0
    out = capsys.readouterr().out
    assert "PartialRuleLearner" in out and f"{learner.n_rules} rules" in out and out.count("decided by") == 4


def test_horizon_growth_lengthens_the_usefulness_decay_with_age() -> None:
    """With horizon_growth g the decay's time constant at step t is horizon + g t: a win 50 steps
    after the last one, at step 1,000, keeps exp(-50 / (100 + 0.4 * 1000)) of the count."""
    here = np.array([True, False])
    for growth in (0.0, 0.4):
        learner = PartialRuleLearner(2, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, horizon=100.0,
                                                                              horizon_growth=growth))
        learner.learn(here, 1, 5.0, here)
        learner.learn(here, 1, 5.0, here)  # now (f0, step) predicts 5 and wins "step" here
        w = learner.winner(here, 1)
        assert w != 0 and learner.wins[w] == 1.0
        learner.wins[w], learner.last_win[w], learner.steps = 2.0, 950, 999
        learner.learn(here, 1, 5.0, here)  # learn() counts step 1,000 before it credits
        assert learner.wins[w] == pytest.approx(2.0 * np.exp(-50.0 / (100.0 + growth * 1000.0)) + 1.0)


def test_credit_applies_only_after_credit_after_steps() -> None:
    """With credit_after = 4 the veto rule is not credited at step 4 (four steps have not yet passed)
    and is at step 5: a turnover phase first, then the memory of the vetoes."""
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, credit_vetoes=True, credit_after=4))
    here, there = np.array([True, False]), np.array([False, True])
    for _ in range(3):
        learner.learn(here, 1, -50.0, there)  # stepping here is vetoed
    bad = learner._keys[learner._key(here, 1, 1)]
    assert learner.r[bad] == -50.0 and learner.last_win[bad] == 3
    learner.learn(here, 0, 60.0, there)  # step 4: descending is executed, the veto rule decides "step"
    assert learner.winner(here, 1) == bad and learner.last_win[bad] == 3
    learner.learn(here, 0, 60.0, there)  # step 5
    assert learner.last_win[bad] == 5


@pytest.mark.parametrize("n_features, per_slot, turnover", [
    (24, 0.0, 25000),  # off: credit_after alone
    (24, 10.0, 15000),  # 1,500 slots
    (30, 10.0, 18750),  # 1,875 slots: the pool grows with the features (mu_features = 24)
    (124, 10.0, 25000),  # 7,750 slots: capped at credit_after
    (24, 3.3335, 5000),  # rounded to the nearest step (5,000.25)
])
def test_credit_per_slot_sets_the_turnover_phase_from_the_pools_slots(n_features: int, per_slot: float,
                                                                       turnover: int) -> None:
    learner = PartialRuleLearner(n_features, 6, np.random.default_rng(0), PRConfig(replay=0, credit_per_slot=per_slot))
    assert learner.turnover_steps == turnover and learner.credit_from == turnover
    learner.steps = turnover - 1
    assert not learner._late()
    learner.steps = turnover
    assert learner._late() and learner._late(0.5)
    learner.steps = turnover // 2 - 1
    assert not learner._late(0.5)


def test_credit_per_slot_starts_the_credit_of_a_learning_run_at_its_step() -> None:
    """As test_credit_applies_only_after_credit_after_steps, with the phase set per slot: 4 slots
    at 1.25 steps each make a turnover phase of 5 steps, below credit_after's 100."""
    config = PRConfig(replay=0, tau=0, credit_vetoes=True, credit_after=100, credit_per_slot=1.25, mu=4, mu_features=0)
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), config)
    assert learner.turnover_steps == 5
    here, there = np.array([True, False]), np.array([False, True])
    for _ in range(3):
        learner.learn(here, 1, -50.0, there)
    bad = learner._keys[learner._key(here, 1, 1)]
    for step in (4, 5):
        learner.learn(here, 0, 60.0, there)
        assert learner.last_win[bad] == 3
    learner.learn(here, 0, 60.0, there)  # step 6
    assert learner.last_win[bad] == 6


@pytest.mark.parametrize("guard_early", [False, True])
@pytest.mark.parametrize("bad_reward", [-50.0, 0.5])
def test_guard_early_credits_the_rules_of_vetoed_commands_during_the_turnover_phase(guard_early: bool,
                                                                                     bad_reward: float) -> None:
    """Long before credit_after, guard_early counts the rule that decides a vetoed command (its mean
    reward -50) as used although the command is not executed; a rule whose command is poor but no
    loss (0.5) is not, nor is any without guard_early. r is learned, and stored, only with it."""
    config = PRConfig(replay=0, tau=0, guard_early=guard_early, credit_after=100)
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), config)
    here, there = np.array([True, False]), np.array([False, True])
    for _ in range(3):
        learner.learn(here, 1, bad_reward, there)
    bad = learner._keys[learner._key(here, 1, 1)]
    assert learner.r[bad] == (bad_reward if guard_early else 0.0) and learner.last_win[bad] == 3
    learner.learn(here, 0, 60.0, there)  # step 4: descending is executed, the bad rule decides "step"
    assert learner.winner(here, 1) == bad
    assert learner.last_win[bad] == (4 if guard_early and bad_reward < 0 else 3)
    assert learner.values_stored == (12 if guard_early else 11) * config.mu  # r, and idle (forget)


@pytest.mark.parametrize("forget, credit_after, lost", [(10, 100, 2), (10, 34, 1), (0, 100, 0)])
def test_forget_fades_the_rules_that_compete_without_being_updated_during_the_turnover_phase(
        forget: int, credit_after: int, lost: int) -> None:
    """A rule confident after 14 hits at "step" in one situation (steps 1-14), unseen for 10 steps,
    then competing there for 20 steps while "descend" is executed: with forget 10 it loses one unit of
    evidence at its 10th and 20th idle visit (the steps elsewhere do not count), once when the
    turnover phase ends at step 34, never without forget. The executed rule keeps its evidence."""
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0),
                                 PRConfig(replay=0, tau=0, forget=forget, credit_after=credit_after))
    here, there = np.array([True, False]), np.array([False, True])
    for _ in range(14):
        learner.learn(here, 1, 5.0, there)  # the same target every time: a hit from the second update on
    rule = learner._keys[learner._key(here, 1, 1)]
    assert learner.i[rule] == 14
    for _ in range(10):
        learner.learn(there, 0, 1.0, there)
    assert learner.i[rule] == 14 and learner.idle[rule] == 0
    for _ in range(20):
        learner.learn(here, 0, 5.0, there)
        assert rule in learner.ranking(here)
    assert learner.i[rule] == 14 - lost and learner.i[0] == 0  # the empty rule, always idle, stays at 0
    executed = learner._keys[learner._key(here, 1, 0)]
    assert learner.i[executed] > 0 and learner.idle[executed] == 0
    assert learner.values_stored == (11 if forget else 10) * learner.capacity


@pytest.mark.parametrize("on_hits", [False, True])
def test_support_on_hits_keeps_a_missed_situation_out_of_the_support(on_hits: bool) -> None:
    """A confident rule updated where it mispredicts: by default its support narrows to the features
    both situations share (it comes to compete there too); with support_on_hits it stays as its hits
    made it, while its statistics still take the miss."""
    learner = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, support_on_hits=on_hits))
    a, b, nowhere = np.array([True, True, False]), np.array([True, False, True]), np.array([False, False, True])
    for _ in range(20):
        learner.learn(a, 1, 10.0, nowhere)  # nothing is known where it goes: the target is the reward
    rule = learner._keys[learner._key(np.array([True, False, False]), 1, 1)]
    assert learner.support[rule].tolist() == [True, True, False]
    i_before = learner.i[rule]
    learner.learn(b, 1, 100.0, nowhere)  # far outside [q - 2e, q + 2e]
    assert learner.i[rule] == i_before - 1 and learner.q[rule] > 10.0
    assert learner.support[rule].tolist() == ([True, True, False] if on_hits else [True, False, False])
    learner.learn(a, 1, 10.0, nowhere)  # a hit where it was right keeps narrowing as before
    assert learner.support[rule].tolist() == ([True, True, False] if on_hits else [True, False, False])


@pytest.mark.parametrize("pessimistic", [False, True])
def test_pessimistic_views_let_a_rule_predicting_a_loss_compete_beyond_its_support(pessimistic: bool) -> None:
    """Rules of feature 0 learned where features 0 and 1 are both on (their supports hold both):
    where feature 1 is off, only with pessimistic_views does the one predicting a loss (command 1,
    -50) compete there; the one predicting a gain (command 0, +10) competes there in neither case."""
    learner = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, pessimistic_views=pessimistic))
    both, alone, nowhere = np.array([True, True, False]), np.array([True, False, False]), np.array([False, False, True])
    for _ in range(20):
        learner.learn(both, 1, -50.0, nowhere)
        learner.learn(both, 0, 10.0, nowhere)
    loss, gain = (learner._keys[learner._key(alone, 1, command)] for command in (1, 0))
    assert learner.q[loss] < 0.0 < learner.q[gain]
    assert learner.support[loss].tolist() == learner.support[gain].tolist() == [True, True, False]
    competing = learner.competing(alone).tolist()
    assert (loss in competing) == pessimistic
    assert gain not in competing
    assert {loss, gain} <= set(learner.competing(both).tolist())


@pytest.mark.parametrize(("correctors", "after", "delta", "credited"),
                         [(False, 0, 1.0, False), (True, 0, 1.0, True),
                          (True, 100, 1.0, False), (True, 0, 50.0, False)])
def test_credit_correctors_keeps_a_rule_that_is_right_where_the_winner_errs(correctors: bool, after: int,
                                                                           delta: float, credited: bool) -> None:
    """A confident general rule (f0, step) learned at 10 where f0 is alone errs by about 8 where f1
    is also present (worth 2): with credit_correctors the tested rule (f1, step), which predicted 2
    there, counts as used although it does not win; without it its usefulness stays zero (the
    first to be evicted). Untested rules (q not yet learned) are never credited, nor anything before
    credit_after steps or where the winner's error is within delta."""
    config = PRConfig(replay=0, tau=0, delta=delta, credit_deciders=False, credit_correctors=correctors, credit_after=after)
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), config)
    alone, both, nothing = np.array([True, False]), np.array([True, True]), np.array([False, False])
    for _ in range(6):
        learner.learn(alone, 1, 10.0, nothing)  # nothing follows: the target is the reward
    general = learner._keys[learner._key(alone, 1, 1)]
    learner.learn(both, 1, 2.0, nothing)  # creates (f1, step) and tests it once
    specific = learner._keys[learner._key(np.array([False, True]), 1, 1)]
    assert learner.uses[specific] == 1 and learner.wins[specific] == 0.0
    assert learner.winner(both, 1) == general and 1.0 < abs(learner.q[general] - 2.0) < 50.0
    wins, last = learner.wins[general], learner.last_win[general]
    learner.learn(both, 1, 2.0, nothing)
    # The winner is credited once, as the executed action's winner (not again as its own corrector).
    assert learner.wins[general] == pytest.approx(wins * np.exp(-(learner.steps - last) / 1000.0) + 1.0)
    if credited:
        assert learner.wins[specific] == 1.0 and learner.last_win[specific] == learner.steps
    else:
        assert learner.wins[specific] == 0.0 and learner.last_win[specific] == 7


def test_a_rule_is_credited_once_per_step_however_many_credits_name_it() -> None:
    """With ``leg_rules`` a rule can decide an action and correct the winner in the same step: its
    usefulness gains 1, not 2; the next step it gains again."""
    learner = PartialRuleLearner(3, 2, np.random.default_rng(0), PRConfig(replay=0, tau=0))
    slot = learner._add(np.array([True, False, False]), 0b11, 0b01)
    learner.steps += 1
    learner._credit(np.array([slot]))
    learner._credit(np.array([slot, 0]))
    assert learner.wins[slot] == 1.0 and learner.wins[0] == 1.0 and learner.last_win[slot] == learner.steps
    learner.steps += 1
    learner._credit(np.array([slot]))
    assert learner.wins[slot] == pytest.approx(1.0 + math.exp(-1.0 / learner.config.horizon))


def fed(rewards: list[float], **config: object) -> PartialRuleLearner:
    """A learner with one situation and one leg (``tau`` 0, the credit from step 4), taught the
    step command with these rewards in turn."""
    here = np.array([True, False])
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0),
                                 PRConfig(replay=0, **{"tau": 0, "credit_after": 4, **config}))  # type: ignore[arg-type]
    for reward in rewards:
        learner.learn(here, 1, reward, here, next_action=1)
    return learner


def test_a_credit_phase_whose_recent_reward_stays_low_renews_the_turnover_until_one_is_worth_keeping() -> None:
    """retry_check steps into a credit phase, a recent reward (average over settle_window steps)
    below retry_below puts the turnover back for retry_turnover steps: no credit, forget fading
    again, the guesses unshrunk; the next phase is checked the same way, and one that earns enough
    stays."""
    learner = fed([], retry_check=2, retry_below=5.0, retry_turnover=3, settle_window=2, retry_limit=2)
    late, recent = [], []
    for reward in [0.0] * 6 + [4.0] * 5 + [20.0] * 8:
        learner.learn(np.array([True, False]), 1, reward, np.array([True, False]), next_action=1)
        late.append(learner._late())
        recent.append(learner.recent_reward)
    # Credit from step 4; checked at step 6 (recent 0 < 5): turnover again for steps 7-9, credit
    # from 9; checked at 11 (recent 3.875 < 5): turnover for 12-14, credit from 14; at 16 recent
    # 19.496, so the credit stays.
    assert late == [s >= 4 and not 6 <= s < 9 and not 11 <= s < 14 for s in range(1, 20)]
    assert learner.retries == 2 and learner.credit_from == 14
    assert recent[10] == pytest.approx(3.875) and recent[15] == pytest.approx(19.49609375)


@pytest.mark.parametrize("rewards, retries", [
    ([5.0] * 8, 0),  # at the check the recent reward equals retry_below: not below it
    ([10.0] * 6 + [0.0] * 10, 0),  # above at the check (step 6), below only after it: checked once
    ([4.0] * 8, 1)])
def test_the_renewal_is_decided_once_per_credit_phase_strictly_below_retry_below(rewards, retries) -> None:
    learner = fed(rewards, retry_check=2, retry_below=5.0, retry_turnover=3, settle_window=1, retry_limit=5)
    assert learner.retries == retries


@pytest.mark.parametrize("retry_check, retry_limit, retries", [(0, 1, 0), (2, 0, 0), (2, 1, 1), (2, 3, 3)])
def test_renewals_stop_at_retry_limit_and_never_happen_without_retry_check(retry_check, retry_limit, retries) -> None:
    """A reward always below retry_below: one renewal per credit phase until retry_limit, then the
    credit stays (credit phases start at 4, 9, 14, 19 with check 2 and turnover 3)."""
    learner = fed([-50.0] * 30, retry_check=retry_check, retry_limit=retry_limit, retry_turnover=3)
    assert learner.retries == retries and learner.credit_from == 4 + 5 * retries and learner._late()


def test_with_retry_trend_every_check_renews_unless_erring_is_still_falling_from_retry_settled() -> None:
    """retry_trend: a check every retry_check steps of a credit phase; a low recent reward renews
    when erring has not fallen since the previous check (the phase's start for the first) or is
    below retry_settled, and not while it is still falling from retry_settled or above. The step,
    erring and reward are set by hand, one check at a time (settle_window 1: recent = reward)."""
    learner = fed([], retry_check=2, retry_below=5.0, retry_turnover=3, settle_window=1, retry_limit=3,
                  retry_trend=True, retry_settled=0.1)
    # (step, erring, reward) -> (retries, credit_from) after it; the credit phase starts at 4.
    for step, erring, reward, after in [
            (4, 0.8, 0.0, (0, 4)),  # the phase's start: the first check's reference
            (5, 0.9, 0.0, (0, 4)),  # not a check step
            (6, 0.5, 0.0, (0, 4)),  # falling from 0.8: left to ramp
            (8, 0.5, 0.0, (1, 11)),  # not fallen since 6: renewed, the credit from 8 + 3
            (9, 0.5, 0.0, (1, 11)),  # in the renewed turnover: no check
            (11, 0.6, 0.0, (1, 11)),  # the new phase's start
            (13, 0.05, 0.0, (2, 16)),  # falling, but below retry_settled: settled on its gait, renewed
            (16, 0.9, 0.0, (2, 16)),  # the reference is this phase's start, not the last check (0.05)
            (18, 0.5, 0.0, (2, 16)),  # falling from 0.9: ramping
            (20, 0.55, 10.0, (2, 16)),  # not falling, but the reward is worth keeping
            (22, 0.1, 0.0, (2, 16)),  # falling from 0.55 to retry_settled itself: still ramping
            (24, 0.1, 0.0, (3, 27)),  # not fallen since 22
            (27, 1.0, 0.0, (3, 27)), (29, 1.0, 0.0, (3, 27))]:  # retry_limit reached
        learner.steps, learner.erring = step, erring
        learner._check_retry(reward)
        assert (learner.retries, learner.credit_from) == after, step


def test_without_retry_trend_only_the_first_check_of_a_phase_counts() -> None:
    """Without retry_trend a phase's one check is retry_check steps in (the reward is worth keeping
    there); a later check step with a low reward and a stalled erring renews only with it."""
    for trend, retries in [(False, 0), (True, 1)]:
        learner = fed([], retry_check=2, retry_below=5.0, settle_window=1, retry_trend=trend)
        for step, erring, reward in [(4, 0.5, 0.0), (6, 0.4, 10.0), (8, 0.4, 0.0)]:  # kept at 6, stalled at 8
            learner.steps, learner.erring = step, erring
            learner._check_retry(reward)
        assert learner.retries == retries, trend


def test_the_credit_starts_once_the_recent_fraction_of_erring_steps_falls_below_settle_rate() -> None:
    """erring is an exponential average of the steps whose winner erred by more than delta; the
    first step it is below settle_rate, the credit modes start (as after credit_after), for good."""
    here = np.array([True, False])
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), PRConfig(
        replay=0, tau=0, delta=5.0, settle_rate=0.31640625, settle_window=4, credit_after=10 ** 6))  # below it, not at it
    for reward, erring, settled in [(20.0, 1.0, None), (0.0, 0.75, None), (0.0, 0.5625, None),
                                    (0.0, 0.421875, None), (0.0, 0.31640625, None), (0.0, 0.2373046875, 6)]:
        learner.learn(here, 1, reward, here, next_action=1)
        assert (learner.erring, learner.settled_at) == (erring, settled)
    # Settled, the deciders are credited: the rule of the command not executed (0) gains a use.
    learner.learn(here, 0, 0.0, here, next_action=0)
    learner.learn(here, 1, 100.0, here, next_action=1)
    step_rule = learner._keys[learner._key(here, 1, 1)]
    wins_before = learner.wins.copy()
    learner.learn(here, 0, 0.0, here, next_action=0)
    assert learner.last_win[step_rule] == learner.steps and learner.wins[step_rule] > wins_before[step_rule]


def _random_transitions(n: int, seed: int = 0) -> list[tuple[np.ndarray, int, float, np.ndarray]]:
    """n transitions (situation, action, reward, next situation) of 24 random features, distinct actions."""
    rng = np.random.default_rng(seed)
    situations = rng.random((n + 1, 24)) < 0.5
    return [(situations[k], k, float(rng.choice([-50.0, 0.0, 50.0])), situations[k + 1]) for k in range(n)]


@pytest.mark.parametrize("restart", [False, True])
def test_a_renewal_with_retry_restart_empties_the_pool_but_the_initial_rules_and_keeps_the_replay(restart) -> None:
    """With ``retry_restart`` the renewal leaves only the initial rules (their statistics as they
    were), counted as removed; the replay memory and the transitions stay, and learning goes on
    from there. Without it the pool is kept. ``retry_turnover`` 0 renews for as
    long as the first phase (credit_after 1,000 here)."""
    cfg = PRConfig(credit_after=1000, credit_per_slot=0.0, retry_check=50, retry_below=1000.0, retry_turnover=0,
                   retry_restart=restart, leg_rules=True)
    learner = PartialRuleLearner(24, 6, np.random.default_rng(0), cfg)
    transitions = _random_transitions(60)
    for t in transitions[:40]:
        learner.learn(*t)  # 80 updates with the replay: still in the first turnover
    n, rules, removed = learner._n_initial, learner.n_rules, learner.rules_removed
    initial = [stat[:n].copy() for stat in (learner.q, learner.e, learner.i, learner.uses, learner.care, learner.val)]
    replay = copy.deepcopy((learner.replay_features, learner.replay_next, learner.replay_action, learner.replay_reward))
    assert n == 13 and rules > n
    learner.steps = 1050  # 50 updates into the credit phase: the check
    learner._check_retry(0.0)
    assert learner.retries == 1 and learner.credit_from == 1050 + 1000 and not learner._late()
    if restart:
        assert learner.n_rules == n and learner.rules_removed == removed + rules - n
        assert sorted(learner._keys.values()) == list(range(n)) and learner.active(transitions[40][0]).max() < n
        for before, stat in zip(initial, (learner.q, learner.e, learner.i, learner.uses, learner.care, learner.val)):
            assert np.array_equal(before, stat[:n])
    else:
        assert learner.n_rules == rules and learner.rules_removed == removed
    assert all(np.array_equal(a, b) for a, b in zip(replay, (learner.replay_features, learner.replay_next,
                                                             learner.replay_action, learner.replay_reward)))
    assert learner.transitions == 40
    for t in transitions[40:]:
        learner.learn(*t)
    assert learner.n_rules > n and learner.transitions == 60


def test_replay_learns_a_remembered_transition_as_an_update_like_the_steps_own() -> None:
    """With replay 1 and one transition remembered, the replay is that transition learned again:
    the rules end as those of a learner without replay given it twice (cover 0: no draw but the
    replay's); the transition counts once, the updates twice."""
    cfg = PRConfig(replay=1, replay_window=3, cover=0, credit_after=1000, credit_per_slot=0.0)
    replaying = PartialRuleLearner(24, 6, np.random.default_rng(0), cfg)
    twice = PartialRuleLearner(24, 6, np.random.default_rng(0), PRConfig(replay=0, cover=0, credit_after=1000, credit_per_slot=0.0))
    (f, a, r, nf), = _random_transitions(1)
    replaying.learn(f, a, r, nf)
    twice.learn(f, a, r, nf)
    twice.learn(f, a, r, nf)
    assert (replaying.transitions, replaying.steps, twice.steps) == (1, 2, 2)
    for name in ("view", "support", "care", "val", "in_use", "q", "e", "i", "uses", "wins", "last_win", "created"):
        assert np.array_equal(getattr(replaying, name), getattr(twice, name)), name
    assert replaying.n_rules > 1


def test_replay_remembers_the_latest_window_and_replays_only_in_the_turnover_phase() -> None:
    cfg = PRConfig(replay=2, replay_window=3, credit_after=9, credit_per_slot=0.0)
    learner = PartialRuleLearner(24, 6, np.random.default_rng(1), cfg)
    steps = []
    for f, a, r, nf in _random_transitions(6):
        learner.learn(f, a, r, nf)
        steps.append(learner.steps)
    # three updates a transition until the 9th update (the phase's end), then one
    assert steps == [3, 6, 9, 10, 11, 12] and learner.transitions == 6
    assert sorted(learner.replay_action.tolist()) == [3, 4, 5]  # the oldest went first
    assert learner.replay_action[5 % 3] == 5 and learner.replay_next_action.tolist() == [-1, -1, -1]
    assert learner.values_stored == PartialRuleLearner(24, 6, np.random.default_rng(1), PRConfig(replay=0)).values_stored + 5 * 3


def test_a_replayed_transition_of_a_recording_keeps_its_next_action_and_bad_input_changes_nothing() -> None:
    learner = PartialRuleLearner(24, 6, np.random.default_rng(2), PRConfig(replay=1, replay_window=4))
    (f, a, r, nf), = _random_transitions(1)
    with pytest.raises(ValueError, match="action"):
        learner.learn(f, a, r, nf, next_action=64)
    assert (learner.steps, learner.transitions, learner.n_rules) == (0, 0, 1)
    learner.learn(f, a, r, nf, next_action=5)
    assert learner.replay_next_action[0] == 5 and learner.replay_action[0] == a and learner.replay_reward[0] == r
    assert np.array_equal(learner.replay_features[0], f) and np.array_equal(learner.replay_next[0], nf)


def test_a_transition_is_marked_by_whether_its_latest_update_erred() -> None:
    """A fresh learner's winner is the empty rule (q 0): a reward of 50 misses it by more than
    delta, a reward of 0 (target 0) does not. The mark follows the row's latest update."""
    learner = PartialRuleLearner(24, 6, np.random.default_rng(3), PRConfig(replay=1, replay_window=4, cover=0,
                                                                           replay_focus=0.5))
    (f, a, _r, nf), = _random_transitions(1)
    learner.learn(f, a, 0.0, np.zeros(24, dtype=bool))
    assert learner.replay_erred[0] == np.False_
    learner.learn(f, (a + 1) % 64, 50.0, nf)
    assert learner.replay_erred[1] == np.True_
    assert learner.values_stored == PartialRuleLearner(24, 6, np.random.default_rng(3), PRConfig(
        replay=1, replay_window=4)).values_stored + 4  # one value more per remembered transition


@pytest.mark.parametrize("focus", [0.0, 0.5, 1.0])
def test_replay_focus_draws_that_share_from_the_erring_transitions(focus: float) -> None:
    """Rows 0-9 remembered, row 7 alone marked: about ``focus`` of the draws (plus the uniform
    draws' tenth of the rest) go to row 7; with no row marked every draw is uniform."""
    learner = PartialRuleLearner(24, 6, np.random.default_rng(4), PRConfig(replay=1, replay_window=10,
                                                                           replay_focus=focus))
    learner.transitions = 10
    learner.replay_erred[7] = True
    draws = np.array([learner._drawn() for _ in range(4000)])
    assert set(draws.tolist()) <= set(range(10))
    assert abs(np.mean(draws == 7) - (focus + (1 - focus) / 10)) < 0.03
    learner.replay_erred[:] = False
    assert abs(np.mean(np.array([learner._drawn() for _ in range(4000)]) == 7) - 0.1) < 0.03
    learner.transitions = 3  # only the rows filled so far
    learner.replay_erred[7] = True  # a row not yet filled is not drawn
    assert set(learner._drawn() for _ in range(300)) == {0, 1, 2}


def test_without_focus_a_replay_draw_is_the_one_uniform_draw_of_before_the_option() -> None:
    """With replay_focus 0 a row is drawn by one rng.integers over the rows filled, the replay's
    draw before the option (so the runs are those of before); the marks are kept either way, and
    a focus changes the run."""
    plain = run("pr", 5, 400, pr_config=PRConfig(credit_per_slot=1.0)).learner
    focused = run("pr", 5, 400, pr_config=PRConfig(credit_per_slot=1.0, replay_focus=0.5)).learner
    assert plain.replay_erred.any()
    assert plain.rng.bit_generator.state != focused.rng.bit_generator.state
    before = copy.deepcopy(plain.rng)
    filled = min(plain.transitions, len(plain.replay_action))
    assert [plain._drawn() for _ in range(50)] == [int(before.integers(filled)) for _ in range(50)]
    assert plain.rng.bit_generator.state == before.bit_generator.state


def test_without_replay_the_learner_keeps_no_memory_and_counts_each_transition_once() -> None:
    """(The pinned runs of test_partial_rules_kernels.py show the defaults' runs unchanged.)"""
    plain = run("pr", 4, 300, pr_config=PRConfig(replay=0)).learner
    assert plain.replay_action.size == 0 and plain.transitions == plain.steps == 299  # no transition across a reset
    assert plain.values_stored == 11 * plain.capacity
