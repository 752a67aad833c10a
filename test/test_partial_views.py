"""The partial-view learner, piece by piece, on hand-made cases (Algorithms 1-4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pv_gait.core.learners.partial_views import _C, PartialViewLearner, PVConfig, confidence_table, interval_similarity
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import GaitTask


def learner(n_features: int = 4, n_actions: int = 3, seed: int = 0, **cfg) -> PartialViewLearner:
    return PartialViewLearner(n_features, n_actions, np.random.default_rng(seed), PVConfig(**cfg))


def feats(*active: int, n: int = 4) -> np.ndarray:
    f = np.zeros(n, dtype=bool)
    f[list(active)] = True
    return f


def set_stat(pv: PartialViewLearner, view: int, action: int, q: float, e: float, i: int) -> None:
    c = pv._c_table[i]
    pv.stats[view, action] = (q, e, i, c, q - 2 * e, q + 2 * e)
    pv.score[view, action] = c / (1 + e)


# -- confidence function --------------------------------------------------------

def test_confidence_function_is_sigmoid_like_increasing_and_reaches_beta_at_eta():
    c = confidence_table(0.99, 10)
    assert c[0] == 0.0 and c[10] == pytest.approx(0.99)
    assert np.all(np.diff(c) > 0)  # strictly increasing up to eta
    assert c[1] < 0.05  # slow start: first, noisy data barely count as confident
    increments = np.diff(c)
    assert increments.argmax() in (4, 5)  # steepest in the middle: sigmoid-like
    fig1 = confidence_table(0.8, 7)  # the paper's Figure 1
    assert fig1[7] == pytest.approx(0.8) and np.all(fig1 <= 0.8)


@pytest.mark.parametrize("beta", [0.5, 0.8, 0.9, 0.95, 0.99])
def test_confidence_table_is_the_smoothstep_by_the_c_librarys_pow(beta):
    """To the bit min(beta, beta (3u^2 - 2u^3)) with u^2 = u * u and u^3 by math.pow, whatever
    loops numpy's own pow takes on this CPU (test_same_on_every_host.py)."""
    for eta in range(1, 40):
        u = [k / eta for k in range(eta + 1)]
        expected = [min(beta, beta * (3 * (x * x) - 2 * math.pow(x, 3.0))) for x in u]
        assert confidence_table(beta, eta).tolist() == expected


# -- winner and action selection ------------------------------------------------

def test_winner_maximises_relevance_times_confidence():
    pv = learner()
    set_stat(pv, 0, 1, q=10, e=5.0, i=10)  # rho*c = 0.99/6
    set_stat(pv, 1, 1, q=20, e=0.5, i=6)  # rho*c = c(6)/1.5, higher
    set_stat(pv, 2, 1, q=99, e=0.0, i=10)  # best, but not observed below
    winners = pv.winners(pv.observed(feats(0, 1)))
    assert winners[1] == 1
    assert pv.winners(pv.observed(feats(0, 1, 2)))[1] == 2


def test_observed_views_need_all_their_features():
    pv = learner()
    pv._create(0, 1, error=50.0)  # view {0, 1}
    assert list(pv.observed(feats(0, 2))) == [0, 2]
    assert list(pv.observed(feats(0, 1))) == [0, 1, 4]
    with pytest.raises(ValueError, match="no partial view is observed"):
        pv.observed(feats())


def test_guess_is_the_winner_q_plus_uniform_noise_in_its_interval():
    pv = learner(n_features=1, n_actions=2, beta=0.99)
    pv.q_min, pv.q_max = 0.0, 0.0  # noise collapses to 0: guess = c * (q + U(-2e, 2e))
    set_stat(pv, 0, 0, q=10.0, e=1.0, i=10)
    set_stat(pv, 0, 1, q=9.0, e=1.0, i=10)
    picks = [pv.act(feats(0, n=1)) for _ in range(4000)]
    # guess(0) in 0.99*[8, 12], guess(1) in 0.99*[7, 11]: P(1 wins) = P(U1 > U0) with offset 1 = 1/8 * ... = 0.28125
    share = np.mean(np.array(picks) == 1)
    assert share == pytest.approx(9 / 32, abs=0.03)


def test_low_confidence_blends_in_noise_from_q_min_to_q_max():
    pv = learner(n_features=1, n_actions=2)
    pv.q_min, pv.q_max = -100.0, 100.0
    set_stat(pv, 0, 0, q=50.0, e=0.0, i=10)  # confident: about 0.99 * 50
    set_stat(pv, 0, 1, q=0.0, e=0.0, i=0)  # unknown: pure noise U(-100, 100)
    picks = np.array([pv.act(feats(0, n=1)) for _ in range(4000)])
    # action 1 wins when its noise exceeds 0.99 * 50 + 0.01 * U(-100, 100), about 25% of the time
    assert np.mean(picks == 1) == pytest.approx(0.25, abs=0.03)


def test_before_any_target_all_guesses_tie_and_ties_are_broken_at_random():
    pv = learner(n_features=2, n_actions=8)
    picks = {pv.act(feats(0, n=2)) for _ in range(300)}
    assert picks == set(range(8))


# -- statistics update (Algorithm 3) ---------------------------------------------

def test_first_update_takes_the_target_and_keeps_a_nonzero_interval():
    pv = learner()
    pv.learn(feats(0, 1), 2, reward=12.0, next_features=feats(2, 3))
    # target = 12 + 0.9 * 0; c was 0, so q jumps to the target and e to |0 - 12|
    for view in (0, 1):
        assert pv.q[view, 2] == 12.0 and pv.e[view, 2] == 12.0
        assert pv.i[view, 2] == 1  # the target lies in the updated interval [-12, 36]
    assert pv.q[2, 2] == 0.0  # not observed before the action: untouched
    assert (pv.q_min, pv.q_max) == (12.0, 12.0)


def test_update_arithmetic_uses_confidence_as_the_weight_of_the_old_value():
    pv = learner(gamma=0.5)
    set_stat(pv, 0, 1, q=10.0, e=1.0, i=10)
    set_stat(pv, 2, 0, q=30.0, e=0.0, i=10)  # next situation: winner q = 30 for action 0
    c = pv._c_table[10]
    pv.learn(feats(0), 1, reward=5.0, next_features=feats(2))
    target = 5.0 + 0.5 * 30.0
    q_new = c * 10.0 + (1 - c) * target
    e_new = c * 1.0 + (1 - c) * abs(10.0 - target)
    assert pv.q[0, 1] == pytest.approx(q_new)
    assert pv.e[0, 1] == pytest.approx(e_new)
    assert abs(target - q_new) > 2 * e_new  # outside the updated interval ...
    assert pv.i[0, 1] == 9  # ... so the index falls
    assert pv.c[0, 1] == pv._c_table[9]
    assert pv.score[0, 1] == pytest.approx(pv.c[0, 1] / (1 + pv.e[0, 1]))


def test_index_moves_up_inside_the_interval_until_beta():
    pv = learner(eta=3)
    set_stat(pv, 0, 0, q=10.0, e=5.0, i=1)
    pv.learn(feats(0), 0, reward=12.0, next_features=feats(3))  # inside
    assert pv.i[0, 0] == 2
    set_stat(pv, 0, 0, q=10.0, e=5.0, i=3)  # at eta: c = beta, no further increase
    pv.learn(feats(0), 0, reward=12.0, next_features=feats(3))
    assert pv.i[0, 0] == 3


@pytest.mark.parametrize("i", [0, 1, 5, 6])
def test_a_barely_confident_view_is_never_penalised(i):
    """With the test after the update, |target - q_new| = c * miss and 2 e_new >= 2 (1 - c) miss,
    so for c < 2/3 the target always lies inside: the index can only fall from c >= 2/3."""
    pv = learner()
    assert pv._c_table[i] < 2 / 3
    set_stat(pv, 0, 0, q=10.0, e=0.5, i=i)
    pv.learn(feats(0), 0, reward=500.0, next_features=feats(3))  # wildly off
    assert pv.i[0, 0] == i + 1
    assert pv.i.min() >= 0


# -- similarity, redundancy, generation, removal (Algorithm 4) --------------------

def test_interval_similarity():
    sim = interval_similarity(np.array([0.0, 0.0, 0.0, 5.0, 5.0]), np.array([10.0, 10.0, 4.0, 5.0, 5.0]),
                              np.array([0.0, 5.0, 6.0, 5.0, 4.0]), np.array([10.0, 20.0, 8.0, 5.0, 4.0]))
    assert sim.tolist() == [1.0, 5.0 / 15.0, 0.0, 1.0, 0.0]
    # Narrow intervals are divided like wide ones (only width 0 is the points' special case).
    assert interval_similarity(np.array([0.0]), np.array([0.5]), np.array([0.25]), np.array([0.5])).tolist() == [0.5]


def test_redundancy_is_zero_for_barely_tried_views_and_high_when_a_view_copies_its_component():
    pv = learner(n_actions=2)
    pv._create(0, 1, error=50.0)
    v = 4
    set_stat(pv, 0, 0, q=10.0, e=1.0, i=10)
    set_stat(pv, 0, 1, q=10.0, e=1.0, i=10)
    set_stat(pv, v, 0, q=10.0, e=1.0, i=3)
    pv._refresh_similarity(np.array([v]), slice(None))
    assert pv.redundancy(np.array([v]))[0] == 0.0  # low confidence: not judged
    set_stat(pv, v, 0, q=10.0, e=1.0, i=10)
    pv._refresh_similarity(np.array([v]), slice(None))
    assert pv.redundancy(np.array([v]))[0] == pytest.approx(1.0)
    set_stat(pv, v, 1, q=30.0, e=1.0, i=10)  # predicts something else for action 1
    pv._refresh_similarity(np.array([v]), slice(None))
    assert pv.redundancy(np.array([v]))[0] == 0.0


def test_redundant_generated_views_are_eliminated_on_the_next_update():
    pv = learner(n_actions=1, delta=1e9)  # no generation in this test
    pv._create(0, 1, error=50.0)
    for view in (0, 1, 4):
        set_stat(pv, view, 0, q=10.0, e=1.0, i=10)
    pv.learn(feats(0, 1), 0, reward=10.0, next_features=feats(2))
    assert not pv.in_use[4] and pv.n_views == 4
    assert pv.views_removed == 1


def test_generation_combines_the_best_ranked_pairs_without_duplicates():
    pv = learner(n_features=5, n_actions=1, tau=2, mu=20, delta=1.0)
    # Rank: c|q_v - target| + (1 - c)(q_max - q_min); view 3 predicts the target best, then 1, then 0.
    pv.q_min, pv.q_max = 0.0, 100.0
    set_stat(pv, 0, 0, q=10.0, e=1.0, i=10)
    set_stat(pv, 1, 0, q=40.0, e=1.0, i=10)
    set_stat(pv, 3, 0, q=50.0, e=1.0, i=10)
    pv.learn(feats(0, 1, 3, n=5), 0, reward=50.0, next_features=feats(2, n=5))
    made = {pv.view_features(s) for s in range(5, pv.capacity) if pv.in_use[s]}
    assert made == {(1, 3), (0, 3)}  # pairs (best, 2nd) and (best, 3rd)
    # Creation error: that of the winner (view 0: all tie on rho * c, first wins), |10 - 50|.
    assert pv.creation_error[5] == pv.creation_error[6] == pytest.approx(40.0)
    assert list(pv.parents[5]) == [3, 1]
    for _ in range(5):  # more wrong predictions in the same situation
        pv.learn(feats(0, 1, 3, n=5), 0, reward=90.0, next_features=feats(2, n=5))
    views = [pv.view_features(s) for s in range(pv.capacity) if pv.in_use[s]]
    assert len(views) == len(set(views))  # no syntactic duplicates
    # Every union of the observed views {0}, {1}, {3} exists exactly once by now.
    assert {(0, 1), (0, 3), (1, 3), (0, 1, 3)} <= set(views)


def test_view_count_never_exceeds_mu_and_order1_views_are_never_removed():
    pv = learner(n_features=6, n_actions=4, mu=10, tau=3, delta=0.0)
    rng = np.random.default_rng(1)
    for _ in range(3000):
        f = rng.random(6) < 0.6
        f[0] = True
        g = rng.random(6) < 0.6
        g[0] = True
        pv.learn(f, int(rng.integers(4)), float(rng.normal(0, 30)), g)
        assert pv.n_views <= 10
        assert pv.in_use[:6].all()
        assert pv.n_views == pv.in_use.sum()
    assert pv.views_generated > 4  # generation happened and was capped


def test_a_full_pv_replaces_views_created_for_smaller_errors():
    pv = learner(n_features=4, n_actions=1, mu=6, tau=1, delta=5.0)
    pv._create(0, 1, error=8.0)
    pv._create(2, 3, error=100.0)
    assert pv.n_views == 6
    set_stat(pv, 0, 0, q=0.0, e=0.0, i=10)
    pv.learn(feats(0, 2, 3), 0, reward=50.0, next_features=feats(1))  # winner error 50
    kept = {pv.view_features(s) for s in range(4, 6) if pv.in_use[s]}
    assert (0, 1) not in kept  # created for error 8 < 50: removed
    assert (2, 3) in kept  # created for error 100 > 50: kept
    assert pv.n_views == 6  # and a new view took the free slot


def test_mu_must_hold_the_order1_views():
    with pytest.raises(ValueError, match="mu = 10 cannot hold the 24 order-1 views"):
        PartialViewLearner(24, 64, np.random.default_rng(0), PVConfig(mu=10))
    with pytest.raises(ValueError, match="invalid PVConfig"):
        PVConfig(beta=1.5)


def test_bad_transitions_are_rejected_and_change_nothing():
    pv = learner()
    before = pv.stats.copy()
    for bad in [
        dict(features=feats(0)[:3], action=0, reward=1.0, next_features=feats(1)),
        dict(features=feats(0), action=7, reward=1.0, next_features=feats(1)),
        dict(features=feats(0), action=0, reward=float("nan"), next_features=feats(1)),
        dict(features=np.array([0, 2, 0, 1]), action=0, reward=1.0, next_features=feats(1)),
    ]:
        with pytest.raises(ValueError):
            pv.learn(**bad)
    with pytest.raises(ValueError, match="^reward must be finite, got inf$"):
        pv.learn(feats(0), 0, float("inf"), feats(1))
    with pytest.raises(ValueError, match=r"^action must be an integer in \[0, 3\), got 3$"):
        pv.learn(feats(0), 0, 1.0, feats(1), next_action=3)
    with pytest.raises(ValueError, match="^no partial view is observed: at least one feature must be active$"):
        pv.learn(feats(), 0, 1.0, feats(1))
    assert np.array_equal(pv.stats, before) and pv.steps == 0
    with pytest.raises(AssertionError, match="^order-1 views are never removed$"):
        pv._remove(np.array([3]))


def test_learning_from_a_recording_bootstraps_on_the_recorded_next_action():
    """With next_action the target is r + gamma q(next situation, that action), not the best one."""
    pv = learner(generate_views=False)
    set_stat(pv, 1, 0, 10.0, 1.0, 10)
    set_stat(pv, 1, 2, 40.0, 1.0, 10)
    pv.learn(feats(0), 1, 5.0, feats(1), next_action=0)
    assert pv.stats[0, 1, 0] == pytest.approx(5.0 + 0.9 * 10.0)  # c = 0 before: q takes the target
    pv.learn(feats(2), 1, 5.0, feats(1))
    assert pv.stats[2, 1, 0] == pytest.approx(5.0 + 0.9 * 40.0)  # without: the best action's value


def test_values_stored_use_the_paper_s_accounting():
    assert PartialViewLearner(24, 64, np.random.default_rng(0)).values_stored == 3 * 124 * 64 == 23808
    assert PartialViewLearner(24, 64, np.random.default_rng(0), PVConfig(generate_views=False)).values_stored == 3 * 24 * 64


def test_views_removed_in_a_step_are_not_combined_in_the_same_step():
    """Regression: a view of V_ant removed for its small creation error must not be a component
    of the views generated right after (it would leave an empty or wrong view)."""
    pv = learner(n_features=4, n_actions=1, mu=6, tau=2, delta=5.0)
    pv._create(0, 1, error=8.0)  # slots 4 and 5, both observed below and both removed (8, 9 < 50)
    pv._create(2, 3, error=9.0)
    set_stat(pv, 4, 0, q=49.0, e=0.0, i=10)  # the best-ranked views of V_ant (closest to the target)
    set_stat(pv, 5, 0, q=48.0, e=0.0, i=10)
    for order1 in range(4):  # confident and far from the target: ranked after 4 and 5
        set_stat(pv, order1, 0, q=0.0, e=0.0, i=10)
    pv.learn(feats(0, 1, 2, 3), 0, reward=50.0, next_features=feats(1))
    assert pv.views_removed == 2 and pv.views_generated == 4
    for slot in np.flatnonzero(pv.in_use):
        assert pv.masks[slot].any(), f"empty view in slot {slot}"
    views = [pv.view_features(s) for s in np.flatnonzero(pv.in_use)]
    assert len(views) == len(set(views))


def test_no_empty_or_duplicate_view_ever_appears_in_a_long_run():
    from pv_gait.core.runner import run

    pv = run("pv", 6, 20000).learner
    used = np.flatnonzero(pv.in_use)
    assert all(pv.masks[s].any() for s in used)
    keys = [pv.masks[s].tobytes() for s in used]
    assert len(keys) == len(set(keys)) and pv.n_views == len(used)
    for s in used[pv.n_features:]:  # components are subsets of the view
        for p in pv.parents[s]:
            if p >= 0:
                assert pv.in_use[p] and not np.any(pv.masks[p] & ~pv.masks[s])


# -- driven through learn() only, from a fresh learner -----------------------------

def test_confidence_saturates_at_beta_through_consistent_updates_only():
    """The same transition again and again (gamma 0: the target is the reward): the index
    of every observed view rises by one per update until eta, the confidence reaches beta
    and stays there, q is the reward, and the other action is never touched."""
    pv = learner(n_actions=2, eta=5, gamma=0.0, generate_views=False)
    observed = pv.observed(feats(0, 2))
    indices = []
    for _ in range(9):
        pv.learn(feats(0, 2), 0, reward=10.0, next_features=feats(1))
        indices.append(pv.i[observed, 0].tolist())
    assert indices == [[k, k] for k in (1, 2, 3, 4, 5, 5, 5, 5, 5)]
    assert np.all(pv.c[observed, 0] == pv.config.beta) and np.allclose(pv.q[observed, 0], 10.0)
    assert np.all(pv.i[:, 1] == 0) and np.all(pv.q[:, 1] == 0.0)  # action 1 was never taken
    unobserved = np.setdiff1d(np.arange(pv.n_features), observed)
    assert np.all(pv.i[unobserved] == 0)


def test_a_surprise_lowers_the_index_through_learning():
    """After saturating, a target far outside the interval moves the index down by one."""
    pv = learner(n_actions=1, eta=5, gamma=0.0, generate_views=False)
    for _ in range(8):
        pv.learn(feats(1), 0, reward=10.0, next_features=feats(2))
    assert pv.i[1, 0] == 5
    pv.learn(feats(1), 0, reward=-50.0, next_features=feats(2))
    assert pv.i[1, 0] == 4 and pv.q[1, 0] < 10.0


def test_the_index_falls_to_zero_and_a_target_on_the_interval_s_edge_counts_as_inside():
    # eta = 1: one consistent update makes the view confident (c = beta), so the next surprise
    # takes the index from 1 down to 0, never below.
    pv = learner(n_actions=1, eta=1, gamma=0.0, generate_views=False)
    pv.learn(feats(1), 0, reward=10.0, next_features=feats(2))
    assert pv.i[1, 0] == 1
    pv.learn(feats(1), 0, reward=-50.0, next_features=feats(2))
    assert pv.i[1, 0] == 0
    pv.learn(feats(1), 0, reward=-50.0, next_features=feats(2))
    assert pv.i[1, 0] == 1  # c = 0 again: inside
    # e = 0 and the target equal to q: |target - q| = 0 = 2e, on the edge: inside, the index goes up.
    exact = learner(n_actions=1, gamma=0.0, generate_views=False)
    set_stat(exact, 1, 0, q=10.0, e=0.0, i=3)
    exact.learn(feats(1), 0, reward=10.0, next_features=feats(2))
    assert exact.i[1, 0] == 4 and exact.q[1, 0] == 10.0 and exact.e[1, 0] == 0.0


def test_views_generated_on_a_surprise_are_eliminated_once_they_merely_copy_their_components():
    """A constant world: the first update surprises (error 10 > delta), so conjunctions are
    generated; they learn exactly what their components learn, become redundant once
    confident, and are eliminated by learning alone, leaving the order-1 views."""
    pv = learner(n_actions=1, eta=3, gamma=0.0, delta=5.0, lam=0.95)
    pv.learn(feats(0, 1, 2), 0, reward=10.0, next_features=feats(3))
    assert pv.views_generated >= 1 and pv.n_views > pv.n_features
    generated = pv.views_generated
    for _ in range(12):
        pv.learn(feats(0, 1, 2), 0, reward=10.0, next_features=feats(3))
    assert pv.views_generated == generated  # nothing surprising any more: no new views
    assert pv.views_removed == generated and pv.n_views == pv.n_features
    assert pv.in_use[: pv.n_features].all()


def test_the_redundancy_inputs_stay_equal_to_a_recomputation_through_removals() -> None:
    rngs = spawn_rngs(4)
    task = GaitTask(rngs["robot"], rngs["features"])
    learner = PartialViewLearner(24, 64, rngs["learner"], PVConfig(mu=200, lam=0.6))
    features = task.reset()
    orphaned = 0
    for _ in range(1500):
        action = learner.act(features)
        reward, _ = task.step(action)
        following = task.observe()
        in_use, masks, parents = learner.in_use.copy(), learner.masks.copy(), learner.parents.copy()
        learner.learn(features, action, reward, following)
        same = in_use & learner.in_use & (masks == learner.masks).all(axis=1)  # views that stayed
        orphaned += int(((parents >= 0) & (learner.parents == -1))[same].sum())  # lost a component
        generated = np.flatnonzero(learner.in_use[24:]) + 24
        fresh = np.where(learner.stats[generated, :, _C] >= learner.config.beta,
                         learner._component_similarity(generated, slice(None)), np.inf)
        assert np.array_equal(learner._judged[generated], fresh)
        # A removed view is nobody's component any more.
        assert not np.isin(learner.parents[learner.in_use], np.flatnonzero(~learner.in_use)).any()
        features = following
    assert learner.views_removed > 300 and orphaned > 50
