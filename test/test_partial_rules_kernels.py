"""The compiled hot path of `pr` (partial_rules_kernels): the same runs to the bit as the numpy code
it replaced, and each kernel against the definition it implements."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from pv_gait.core.learners import partial_rules_kernels as kernels
from pv_gait.core.learners.partial_rules import PRConfig, pack_features
from pv_gait.core.runner import make_env, run
from pv_gait.core.task import TaskConfig

# Reward sums of the numpy implementation (cadd2a4), before the kernels: the kernels must not move
# them. The cases reach every branch the kernels had then: claims of tried and untried legs, partial
# rules (leg_rules) and find_action, proportional confidence, support narrowed on hits only, r, alpha.
# The later squared_error branch has no numpy twin; test_partial_rule_statistics checks it by hand.
# They were recorded with the defaults of then: the seed paper's discount 0.9, the paper's guess throughout,
# no fading, the mean |error|, no replay, two joins per erring step.
THEN = dict(gamma=0.9, late_explore=1.0, forget=0, squared_error=False, replay=0, tau=2)
BEFORE_THE_KERNELS = {
    "defaults": (dict(seed=100, steps=2500, pr_config=PRConfig(**THEN)), -65776.85253085115),
    "6 irrelevant features at rate 0.9": (
        dict(seed=101, steps=1500, task_config=TaskConfig(n_irrelevant=6, irrelevant_rate=0.9),
             pr_config=PRConfig(**THEN)), -46044.041990582286),
    "leg rules, credit from the start": (
        dict(seed=100, steps=1500, pr_config=PRConfig(credit_after=0, leg_rules=True, **THEN)), -19454.145486250767),
    "proportional, support on hits, credit vetoes, alpha": (
        dict(seed=102, steps=1500, pr_config=PRConfig(credit_after=0, proportional=True, support_on_hits=True,
                                                      credit_vetoes=True, alpha=0.05, credit_deciders=False,
                                                      **THEN)),
        -39536.312785253955),
    "claims of commands only, active rules compete, credit losses": (
        dict(seed=103, steps=1500, pr_config=PRConfig(claim_tried=False, tested_situations=False, credit_after=500,
                                                      credit_losses=True, credit_deciders=False, **THEN)),
        -40559.81872815614),
}


@pytest.mark.parametrize("case", BEFORE_THE_KERNELS)
def test_a_run_is_the_same_to_the_bit_as_before_the_kernels(case: str) -> None:
    kwargs, reward_sum = BEFORE_THE_KERNELS[case]
    assert float(run("pr", **kwargs).rewards.sum()) == reward_sum


def test_greedy_winner_and_value_with_exclusions_are_the_same_as_before_the_kernels() -> None:
    learner = run("pr", 104, 1500, pr_config=PRConfig(**THEN)).learner
    env = make_env(TaskConfig())
    obs, _ = env.reset(seed=7)
    rng = np.random.default_rng(5)
    out = []
    for _ in range(300):
        features = obs.view(bool)
        exclude = set(rng.integers(64, size=int(rng.integers(0, 40))).tolist())
        out.append(learner.greedy(features, exclude))
        out += [learner.winner(features, out[-1]), learner.value(features)]
        obs, *_ = env.step(int(rng.integers(64)))
    # math.fsum, not np.dot: OpenBLAS picks its dot kernel by CPU, and the kernels round differently
    # (107430612.79290745 on the machine that first pinned it, ...46 on an AVX-512 EPYC, both
    # with the numpy code of cadd2a4); fsum of the products rounds once, the same everywhere
    # (measured ...46 with cadd2a4's code and with the kernels).
    assert math.fsum(k * float(x) for k, x in enumerate(out)) == 107430612.79290746


C_TABLE = np.array([0.0, 0.25, 0.5, 0.5, 0.99])  # a plateau (i = 2, 3): equal scores of unequal evidence


def lexsorted(slots: np.ndarray, i: np.ndarray, e: np.ndarray, c_table: np.ndarray = C_TABLE) -> np.ndarray:
    """The definition: by relevance c / (1 + e) down, then i down, then slot up."""
    score = c_table[i[slots].astype(np.int64)] / (1.0 + e[slots])
    return slots[np.lexsort((slots, -i[slots], -score))]


def through_the_empty_rule(order: np.ndarray) -> np.ndarray:
    """A ranking: the order cut after the empty rule (slot 0); the rules after it claim nothing."""
    return order[: int(np.flatnonzero(order == 0)[0]) + 1]


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 60), st.booleans(), st.data())
def test_reorder_keeps_every_rule_in_use_lexsorted_by_score_then_evidence_then_slot(n, long_runs, data) -> None:
    """Few distinct (i, e) make runs of equal scores, short and (with ``long_runs``, 30 copies of
    each rule) long; each new state changes some rules, puts some out of use and some back, as a
    step does. The order kept from state to state is, each time, the definition's."""
    n = n * 30 if long_runs else n
    rule = st.tuples(st.integers(0, 4), st.integers(0, 2), st.booleans())
    order = np.zeros(0, dtype=np.int64)
    order_score, order_i, order_e = (np.zeros(n + 1) for _ in range(3))
    ordered = np.zeros(n + 1, dtype=bool)
    for _ in range(data.draw(st.integers(1, 4))):
        rules = [(0, 0, True)] + data.draw(st.lists(rule, min_size=n, max_size=n))  # slot 0: the empty rule
        i = np.array([float(r[0]) for r in rules])
        e = np.array([float(r[1]) for r in rules])
        in_use = np.array([r[2] for r in rules])
        order = kernels.reorder(order, in_use, C_TABLE, i, e, order_score, order_i, order_e, ordered)
        want = lexsorted(np.flatnonzero(in_use), i, e)
        assert np.array_equal(order, want)
        # A situation's ranking: its competing rules in that order, cut after the empty rule.
        slots = np.flatnonzero(in_use & np.array([True] + data.draw(st.lists(st.booleans(), min_size=n, max_size=n))))
        cut = through_the_empty_rule(lexsorted(slots, i, e))
        held = np.isin(np.arange(n + 1), slots)
        bits = np.where(held, 0, 1).astype(np.int64)[:, None]  # the others need feature 0, absent
        nobody = np.zeros(n + 1, dtype=bool)
        assert np.array_equal(kernels.held_in_order(order, bits, np.zeros(1, dtype=bool), nobody), cut)
        also = held & (np.arange(n + 1) % 2 == 1)  # half of them marked instead of held
        bits = np.where(held & ~also, 0, 1).astype(np.int64)[:, None]
        assert np.array_equal(kernels.held_in_order(order, bits, np.zeros(1, dtype=bool), also), cut)


@pytest.mark.parametrize("config", [PRConfig(), PRConfig(tested_situations=False), PRConfig(pessimistic_views=True)],
                         ids=["supports", "views", "pessimistic views"])
def test_a_learners_ranking_is_the_definition_also_after_its_rules_are_changed_by_hand(config) -> None:
    """The kept order serves every way a rule competes, and follows statistics set from outside."""
    learner = run("pr", 5, 800, pr_config=config).learner
    rng = np.random.default_rng(0)

    def check() -> None:
        for _ in range(30):
            features = rng.random(learner.n_features) < 0.5
            want = lexsorted(learner.competing(features), learner.i, learner.e, learner._c_table)
            assert np.array_equal(learner.ranking(features), through_the_empty_rule(want))

    check()
    changed = rng.choice(np.flatnonzero(learner.in_use)[1:], 200, replace=False)
    learner.i[changed] = rng.integers(0, learner.config.eta + 1, changed.size)
    learner.e[changed] = rng.choice([0.0, 1.0, 7.5], changed.size)
    learner._version += 1  # the situation cache's contract, as for every change the learner makes
    check()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 15), st.integers(0, 15)), min_size=1, max_size=40))
def test_undominated_keeps_exactly_the_claims_no_earlier_claim_contains(claims) -> None:
    care = np.array([c for c, _ in claims], dtype=np.int64)
    val = care & np.array([v for _, v in claims], dtype=np.int64)
    actions = range(16)

    def held(k: int) -> set[int]:
        return {a for a in actions if (a ^ val[k]) & care[k] == 0}

    want = [k for k in range(care.size) if not any(held(k) <= held(j) for j in range(k))]
    assert kernels.undominated(care, val, 15).tolist() == want


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(0, 2**62 - 1), min_size=1, max_size=60), st.integers(1, 1500), st.integers(0, 2**32))
def test_undominated_keeps_the_first_full_claim_of_each_action_with_62_legs(pool, n, seed) -> None:
    """Full claims only (62 legs, as many as a learner takes), drawn from a small pool of actions so
    that most repeat: the first of each action is kept. Up to 1,500 claims, many more than the table
    of seen actions has in a run, so lookups run through collisions and long probe sequences."""
    val = np.random.default_rng(seed).choice(np.array(pool, dtype=np.int64), n)
    first = {}
    for k, v in enumerate(val.tolist()):
        first.setdefault(v, k)
    all_legs = 2**62 - 1
    assert kernels.undominated(np.full(n, all_legs, dtype=np.int64), val, all_legs).tolist() == sorted(first.values())


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 130), st.integers(1, 40), st.integers(0, 2**32))
def test_held_lists_the_slots_in_use_whose_mask_the_situation_holds(n_features, n_slots, seed) -> None:
    """The definition, on masks of one to three words; the empty masks of free slots (a learner's
    before its pool fills) are held by every situation but are not rules."""
    rng = np.random.default_rng(seed)
    masks = rng.random((n_slots, n_features)) < rng.choice([0.02, 0.2])
    masks[rng.random(n_slots) < 0.3] = False
    in_use = rng.random(n_slots) < 0.7
    features = rng.random(n_features) < 0.8
    want = [s for s in range(n_slots) if in_use[s] and not (masks[s] & ~features).any()]
    assert kernels.held(pack_features(masks), in_use, features).tolist() == want


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 130), st.integers(1, 40), st.integers(0, 2**32))
def test_held_in_order_keeps_the_order_of_the_held_or_marked_slots_up_to_the_empty_rule(
        n_features, n_slots, seed) -> None:
    """The definition, on masks of one to three words, slot 0 the empty rule's empty mask."""
    rng = np.random.default_rng(seed)
    masks = rng.random((n_slots, n_features)) < rng.choice([0.02, 0.2])
    masks[0] = False
    order = rng.permutation(n_slots)
    also = rng.random(n_slots) < 0.2
    features = rng.random(n_features) < 0.8
    kept = [int(s) for s in order if also[s] or not (masks[s] & ~features).any()]
    want = kept[: kept.index(0) + 1]
    assert kernels.held_in_order(order, pack_features(masks), features, also).tolist() == want


@given(st.integers(1, 200).flatmap(lambda n: st.lists(st.booleans(), min_size=n, max_size=n)))
def test_pack_is_numpys_packbits_in_64_bit_words(features) -> None:
    """Lengths drawn evenly up to 200: masks of one, two, three and four words."""
    mask = np.array(features)
    packed = np.packbits(mask)
    words = np.concatenate([packed, np.zeros(-packed.size % 8, dtype=np.uint8)]).view(np.uint64)
    assert np.array_equal(kernels.pack(mask), words)
    assert np.array_equal(pack_features(np.stack([mask, ~mask])), np.stack([words, kernels.pack(~mask)]))


@given(st.lists(st.integers(0, 2 ** 10 - 1), min_size=1, max_size=30))
def test_claim_sizes_are_the_powers_of_two_of_the_free_legs_and_the_empty_rules_rest(care) -> None:
    care = np.array(care, dtype=np.int64)
    sizes = np.exp2(10 - np.bitwise_count(care)).astype(float)
    sizes[-1] = max(1.0, 2.0 ** 10 - sizes[:-1].sum())
    assert np.array_equal(kernels.claim_sizes(care, 10), sizes)


@settings(max_examples=100, deadline=None)
@given(st.sets(st.integers(0, 7), max_size=7), st.integers(0, 2 ** 32))
def test_greedy_never_returns_an_excluded_action_also_when_the_empty_rule_decides(exclude, seed) -> None:
    """A fresh learner has only the empty rule, a partial claim of every action: the excluded
    actions must reach the action search as points to avoid."""
    from pv_gait.core.learners.partial_rules import PartialRuleLearner

    learner = PartialRuleLearner(4, 3, np.random.default_rng(seed))
    assert learner.greedy(np.array([True, False, True, False]), exclude) not in exclude


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.integers(0, 40), st.sampled_from([0.0, 0.0, 5e-324, 0.5, 1.0, 1.7, 3.0]),
                          st.integers(0, 40)), min_size=2, max_size=30), st.integers(0, 3))
# A used slot with wins of exactly 1 (one use, this step) before an unused one: the scan passes it.
# Random draws reach this case too, but not in every run (scripts/kernel_mutants.py once saw a
# comparison > 1.0 survive the 300 examples).
@example([(True, 0, 0.0, 0), (True, 0, 1.0, 45), (True, 0, 0.0, 0)], 0)
def test_first_unused_is_the_slot_the_usefulness_decay_evicts(slots, protect) -> None:
    """Where it answers, the slot is np.argmin of wins exp(-age / horizon) over the evictable slots,
    as the eviction computed it; it declines (-1) exactly when no evictable slot is unused or some
    evictable slot before the first unused one has wins strictly between 0 and 1 (a count a use
    cannot leave): the smallest double, 5e-324, decays to 0 here (a horizon of 10 steps) and ties
    with the unused slots, which the argmin resolves to the first of them."""
    in_use = np.array([u for u, *_ in slots])
    created = np.array([float(c) for _, c, _, _ in slots])
    wins = np.array([w for *_, w, _ in slots])
    last_win = np.array([float(lw) for *_, lw in slots])
    steps, n_initial = 45, 1
    found = kernels.first_unused(in_use, created, wins, steps, n_initial, protect)
    ev, age = kernels.evictable(in_use, created, last_win, steps, n_initial, protect)
    unused = np.flatnonzero(wins[ev] == 0.0)
    fractional = (wins[ev] > 0.0) & (wins[ev] < 1.0)
    declines = unused.size == 0 or bool(fractional[:unused[0]].any())
    assert (found < 0) == declines
    if found >= 0:
        assert found == int(ev[np.argmin(wins[ev] * np.exp(-age / 10.0))])


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(-2, 2), st.sampled_from([0.0, 0.25, 0.5, 1.0])), max_size=30),
       st.integers(-2, 2), st.sampled_from([0.0, 1.0, 3.5]), st.randoms(use_true_random=False))
def test_generation_order_is_the_stable_sort_of_the_joining_keys(rules, target, spread, shuffle) -> None:
    """The rules in the order of c |q - target| + (1 - c) spread, ties (frequent with so few
    values) in the order they came: Python's stable sort of the keys, slots in a shuffled order."""
    agree = list(range(100, 100 + len(rules)))
    shuffle.shuffle(agree)
    q = np.array([float(qq) for qq, _ in rules])
    c = np.array([cc for _, cc in rules])
    keys = [cc * abs(qq - target) + (1.0 - cc) * spread for qq, cc in zip(q.tolist(), c.tolist())]
    want = [slot for _, slot in sorted(zip(keys, agree), key=lambda pair: pair[0])]
    got = kernels.generation_order(np.array(agree, dtype=np.int64), q, c, float(target), spread)
    assert got.tolist() == want


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 15), st.integers(0, 15), st.integers(-3, 3)), min_size=1, max_size=25),
       st.sets(st.integers(0, 15), max_size=15), st.integers(0, 15))
def test_best_action_maximises_the_winners_value_over_the_actions_not_avoided(claims, avoid, default) -> None:
    """Over 4 legs by brute force: each action's winner is its first claimer; the answer's winner
    value is the largest over the actions not avoided (and some claimer has it), and the answer is
    an action its winner claims."""
    care = np.array([c for c, _, _ in claims] + [0], dtype=np.int64)  # the last claims every action
    val = care & np.array([v for _, v, _ in claims] + [0], dtype=np.int64)
    values = np.array([float(x) for *_, x in claims] + [0.0])
    allowed = [a for a in range(16) if a not in avoid]
    action, k = kernels.best_action(values, care, val, np.array(sorted(avoid), dtype=np.int64), 15, default)
    if not allowed:
        assert (action, k) == (-1, -1)
        return
    winner = {a: kernels.first_claim(care, val, a) for a in allowed}
    assert action in allowed and winner[action] == k
    assert values[k] == max(values[winner[a]] for a in allowed)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2 ** 32), st.floats(1.0, 1e5))
def test_decay_and_max_of_draws_are_the_c_librarys_exp_and_pow(seed, horizon) -> None:
    """Elementwise to the bit math.exp and math.pow (the C library's), whatever loops numpy's own
    exp and pow take on this CPU (test_same_on_every_host.py)."""
    rng = np.random.default_rng(seed)
    age = rng.integers(0, 200_000, 2_000)
    assert kernels.decay(age, horizon).tolist() == [math.exp(-a / horizon) for a in age.tolist()]
    assert kernels.decay(age.astype(float), horizon).tolist() == [math.exp(-a / horizon) for a in age.tolist()]
    u = rng.random((2, 500))
    sizes = np.exp2(rng.integers(0, 8, 500)).astype(float)
    expected = [[math.pow(x, 1.0 / s) if s > 1.0 else x for x, s in zip(row, sizes.tolist())] for row in u.tolist()]
    kernels.max_of_draws(u, sizes)
    assert u.tolist() == expected
