"""The statistics of a `pr` rule driven through learn(): the confidence index's steps at the edges of
[q - 2e, q + 2e], its floor, and the count of updates (uses)."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig

SEEN, NOTHING_KNOWN = np.array([True, False]), np.array([False, True])  # next: no rule, value 0


def learner_with_rule(**config: object) -> tuple[PartialRuleLearner, int]:
    """A learner whose rule (f0, leg 0 steps) was made and updated once with a target equal to its
    prediction, 0: e becomes 0 and the target lies on the interval's edge, |0 - 0| <= 2 * 0."""
    # eta 10 unless told (the worked numbers below step the index from 9)
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0),
                                 PRConfig(replay=0, **{"tau": 0, "eta": 10, **config}))  # type: ignore[arg-type]
    learner.learn(SEEN, 1, 0.0, NOTHING_KNOWN)
    slot = learner._keys[learner._key(SEEN, 1, 1)]
    assert (learner.q[slot], learner.e[slot]) == (0.0, 0.0)
    return learner, slot


def test_a_target_on_the_edge_counts_as_inside() -> None:
    learner, slot = learner_with_rule()
    assert learner.i[slot] == 1.0 and learner.uses[slot] == 1.0


@pytest.mark.parametrize("squared_error", [True, False])
def test_a_first_update_takes_the_target_whole_and_the_empty_rule_never_learns(squared_error: bool) -> None:
    learner = PartialRuleLearner(2, 1, np.random.default_rng(0), PRConfig(replay=0, tau=0, squared_error=squared_error))
    learner.learn(SEEN, 1, 10.0, NOTHING_KNOWN)
    slot = learner._keys[learner._key(SEEN, 1, 1)]
    assert (learner.q[slot], learner.e[slot], learner.i[slot]) == (10.0, 10.0, 1.0)  # c = 0: rate 1
    assert learner.q[0] == 0.0 and learner.uses[0] == 0  # the empty rule never learns


@pytest.mark.parametrize(
    "target, inside",
    [
        (15.0, True),  # 0.96 * 5 = 4.81 off, within 2e (10.0 either way; but not within 2 / e)
        (24.0, False),  # 13.5 off: outside 2e (10.7 as a mean, 11.3 as a root mean square; within 3e)
    ],
)
@pytest.mark.parametrize("squared_error", [True, False])
def test_the_confidence_index_steps_by_one_inside_and_outside_twice_the_error(
        target: float, inside: bool, squared_error: bool) -> None:
    """Algorithm 3 of the seed paper at c = c(9): q and e move at rate 1 - c, e as the root mean square
    of the errors (the default) or, as in the paper, their mean; the index steps by one."""
    learner, slot = learner_with_rule(squared_error=squared_error)
    learner.q[slot], learner.e[slot], learner.i[slot] = 10.0, 5.0, 9.0
    c = learner._c_table[9]
    q = c * 10.0 + (1.0 - c) * target
    e = ((c * 5.0 ** 2 + (1.0 - c) * (10.0 - target) ** 2) ** 0.5 if squared_error
         else c * 5.0 + (1.0 - c) * abs(10.0 - target))
    assert bool(abs(target - q) <= 2.0 * e) == inside and abs(target - q) > 2.0 / e and abs(target - q) <= 3.0 * e
    learner.learn(SEEN, 1, target, NOTHING_KNOWN)
    assert learner.q[slot] == pytest.approx(q) and learner.e[slot] == pytest.approx(e)
    assert learner.i[slot] == (10.0 if inside else 8.0)
    assert learner.uses[slot] == 2.0


def test_the_confidence_index_never_falls_below_zero() -> None:
    learner, slot = learner_with_rule(eta=1)  # one step of evidence gives full confidence
    assert learner.i[slot] == 1.0
    learner.learn(SEEN, 1, 100.0, NOTHING_KNOWN)  # q 1, e 1: 99 off, outside
    assert learner.i[slot] == 0.0
    learner.learn(SEEN, 1, -100.0, NOTHING_KNOWN)  # c = 0: the target replaces q and lies inside
    assert learner.i[slot] == 1.0 and learner.q[slot] == -100.0 and learner.uses[slot] == 3.0


def test_a_fresh_learner_has_taken_no_step_and_generated_no_rule() -> None:
    learner = PartialRuleLearner(3, 2, np.random.default_rng(0), PRConfig(replay=0, leg_rules=True))
    assert (learner.steps, learner.rules_generated, learner.rules_removed, learner.n_rules) == (0, 0, 0, 5)
    assert np.all(learner.created[:5] == 0) and np.all(learner.last_win[:5] == 0)
    for _ in range(3):
        learner.learn(np.array([True, False, True]), 0b01, 1.0, np.array([False, True, False]))
    assert learner.steps == 3 and learner.rules_generated == 2  # the rules (f0, 01) and (f2, 01)


@pytest.mark.parametrize("n_features, n_legs", [(0, 6), (24, 0), (24, 63)])
def test_sizes_out_of_range_are_refused_in_words(n_features: int, n_legs: int) -> None:
    with pytest.raises(ValueError) as error:
        PartialRuleLearner(n_features, n_legs, np.random.default_rng(0))
    assert str(error.value) == "n_features must be positive and n_legs in [1, 62]"


@pytest.mark.parametrize(
    "target, drop",
    [
        (15.0, 0),  # inside: +1, as without the option
        (24.0, 1),  # 13.5 off, 2e = 10.7: 1.26 intervals out, one step down
        (60.0, 3),  # 48.1 off, 2e = 13.4: 3.6 intervals out
        (1000.0, 9),  # far out: down to 0, never below
    ],
)
def test_proportional_confidence_falls_by_the_whole_intervals_the_target_misses(target: float, drop: int) -> None:
    learner, slot = learner_with_rule(proportional=True, squared_error=False)
    learner.q[slot], learner.e[slot], learner.i[slot] = 10.0, 5.0, 9.0
    c = learner._c_table[9]
    q, e = c * 10.0 + (1.0 - c) * target, c * 5.0 + (1.0 - c) * abs(10.0 - target)
    assert int(min(abs(target - q) / (2.0 * e), 9.0)) == drop or (drop == 0 and abs(target - q) <= 2.0 * e)
    learner.learn(SEEN, 1, target, NOTHING_KNOWN)
    assert learner.i[slot] == (10.0 if drop == 0 else 9.0 - drop)


def test_alpha_floors_the_learning_rate_of_a_confident_rule() -> None:
    """At c = 0.99 the seed paper's rate 1 - c moves q by 1% of the error; alpha = 0.25 by a quarter."""
    for alpha, moved in ((0.0, 0.01), (0.25, 0.25)):
        learner, slot = learner_with_rule(alpha=alpha, squared_error=False)
        learner.q[slot], learner.e[slot], learner.i[slot] = 10.0, 5.0, learner.config.eta
        learner.learn(SEEN, 1, 110.0, NOTHING_KNOWN)
        assert learner.q[slot] == pytest.approx(10.0 + moved * 100.0)
        assert learner.e[slot] == pytest.approx((1.0 - moved) * 5.0 + moved * 100.0)
    with pytest.raises(ValueError, match="alpha must be in"):
        PRConfig(replay=0, alpha=1.5)


@pytest.mark.parametrize("squared_error, e_after", [(False, 2.0 + 3.65 * 0.95 ** 20), (True, (4.0 + 281.05 * 0.95 ** 20) ** 0.5)])
def test_squared_error_makes_a_rule_that_errs_rarely_but_far_less_relevant(squared_error: bool, e_after: float) -> None:
    """A confident rule (rate 1 - c floored at alpha 0.05: 5% of each error) 2 off, then once 75 off
    (as an over-general rule where it is vetoed), then 2 off twenty times: the mean |error| returns
    to 3.3, near the common 2; the root mean square keeps the far miss, 10.2. Only then does the rule
    rank below one that is 4 off every time (e = 4 either way: relevance c / (1 + e))."""
    learner, slot = learner_with_rule(squared_error=squared_error, alpha=0.05)
    learner.e[slot], learner.i[slot] = 2.0, learner.config.eta
    for error in [2.0, 75.0] + [2.0] * 20:
        learner.q[slot] = 10.0  # the prediction held, so each update's error is the one given
        learner.learn(SEEN, 1, 10.0 + error, NOTHING_KNOWN)
    assert learner.i[slot] == learner.config.eta  # one step down at the far miss, back at the next hit
    assert learner.e[slot] == pytest.approx(e_after)
    assert (learner.e[slot] > 4.0) == squared_error  # at equal c, c / (1 + e) < c / (1 + 4)
