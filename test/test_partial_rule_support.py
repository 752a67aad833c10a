"""`tested_situations`: a `pr` rule competes for actions only in situations that hold every feature present
at all of its updates (its support), so a rule learned in one kind of situation does not decide another."""

from __future__ import annotations

import numpy as np

from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig

# Features: 0 "leg on the ground" (every situation here), 1 and 2 tell two kinds of situation apart;
# 3 alone is a situation no rule is ever tested in (its value is 0: nothing known).
KIND_1, KIND_2 = np.array([True, True, False, False]), np.array([True, False, True, False])
BOTH, NOTHING_KNOWN = np.array([True, True, True, False]), np.array([False, False, False, True])
F0 = np.array([True, False, False, False])


def learner(**config: object) -> PartialRuleLearner:
    return PartialRuleLearner(4, 1, np.random.default_rng(0), PRConfig(tau=0, **config))  # type: ignore[arg-type]


def test_a_rule_competes_only_where_its_tests_features_all_hold() -> None:
    lrn = learner()
    lrn.learn(KIND_1, 1, 10.0, KIND_1)  # "leg steps" in kind 1: rules (f0, 1) and (f1, 1)
    f0 = lrn._keys[lrn._key(F0, 1, 1)]
    assert lrn.support[f0].tolist() == [True, True, False, False]  # what the one situation held
    assert f0 in lrn.ranking(KIND_1) and f0 in lrn.ranking(BOTH)  # a situation holding more is covered
    assert f0 in lrn.active(KIND_2) and f0 not in lrn.ranking(KIND_2)  # active, but never tested there
    assert lrn.ranking(KIND_2).tolist() == [0] and lrn.winner(KIND_2, 1) == 0  # so nothing is known there
    lrn.learn(KIND_2, 1, 10.0, KIND_2)  # tested in kind 2 too: the support is what both held
    assert lrn.support[f0].tolist() == [True, False, False, False] and f0 in lrn.ranking(KIND_2)


def test_without_the_option_every_active_rule_competes() -> None:
    lrn = learner(tested_situations=False)
    lrn.learn(KIND_1, 1, 10.0, KIND_1)
    f0 = lrn._keys[lrn._key(F0, 1, 1)]
    assert f0 in lrn.ranking(KIND_2) and lrn.winner(KIND_2, 1) == f0


def test_a_confident_low_rule_does_not_block_an_action_in_an_untested_kind_of_situation() -> None:
    """Learned in kind 1 that stepping is worth 0; in kind 2 descending is worth 50 and stepping is
    unknown, so act tries it (the empty rule's guess U(q_min, q_max), q_max = 100 from descending in
    kind 1) instead of trusting the 0 learned elsewhere."""
    for tested, expected_steps in ((True, True), (False, False)):
        lrn = learner(tested_situations=tested)
        for _ in range(12):
            lrn.learn(KIND_1, 1, 0.0, NOTHING_KNOWN)  # stepping in kind 1: 0, confidently
            lrn.learn(KIND_1, 0, 100.0, NOTHING_KNOWN)
            lrn.learn(KIND_2, 0, 50.0, NOTHING_KNOWN)
        steps = sum(lrn.act(KIND_2) == 1 for _ in range(200))
        assert (steps > 20) == expected_steps, (tested, steps)


def test_the_empty_rule_and_untested_rules_have_the_supports_that_make_them_what_they_are() -> None:
    lrn = learner(leg_rules=True)
    assert not lrn.support[0].any()  # the empty rule: in every situation
    assert [lrn.rule(s)[1] for s in (1, 2)] == [{0: False}, {0: True}]
    assert lrn.support[[1, 2]].all()  # untested leg rules: in none (no situation holds every feature)
    assert lrn.ranking(BOTH).tolist() == [0]
    lrn.learn(BOTH, 1, 5.0, NOTHING_KNOWN)  # the empty rule never learns: its support stays empty
    steps = lrn._keys[lrn._key(np.zeros(4, dtype=bool), 1, 1)]
    assert not lrn.support[0].any() and lrn.support[steps].tolist() == BOTH.tolist() and lrn.support[1].all()
