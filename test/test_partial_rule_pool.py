"""The size of a `pr` learner's rule pool and what fills it: the slots that grow with the features
(mu_features) and the one-feature rules made per step (cover)."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.learners.partial_rules import PartialRuleLearner, PRConfig, pack_features
from pv_gait.core.runner import run
from pv_gait.core.task import TaskConfig


@pytest.mark.parametrize(
    "mu, mu_features, n_features, slots",
    [
        (1500, 0, 124, 1500),  # fixed whatever the features
        (1500, 24, 24, 1500),  # mu at the features it is sized for
        (300, 24, 10, 300),  # ... and with fewer
        (1500, 24, 30, 1875),
        (1500, 24, 124, 7750),
        (40, 16, 21, 53),  # 52.5 rounded up
        (100, 1, 24, 2400),  # sized for a single feature
    ],
)
def test_the_pool_grows_with_the_features_beyond_those_mu_is_sized_for(mu, mu_features, n_features, slots) -> None:
    learner = PartialRuleLearner(n_features, 2, np.random.default_rng(0), PRConfig(replay=0, mu=mu, mu_features=mu_features))
    assert learner.capacity == slots and learner.q.shape == learner.view.shape[:1] == (slots,)
    assert learner.values_stored == 11 * slots  # ten values per rule, and idle (the default forget)


def test_a_pool_too_small_for_one_situation_names_its_size() -> None:
    with pytest.raises(ValueError, match="mu = 20 cannot hold"):
        PartialRuleLearner(30, 2, np.random.default_rng(0), PRConfig(replay=0, mu=10, mu_features=15))
    with pytest.raises(ValueError, match="mu_features must be an integer >= 0"):
        PRConfig(replay=0, mu_features=-1)


def one_feature_rules(learner: PartialRuleLearner, action: int) -> set[int]:
    """Features whose one-feature rule for ``action`` is in the pool."""
    return {f for f in range(learner.n_features) if (learner._one_hot_keys[f], learner._all_legs, action) in learner._keys}


@pytest.mark.parametrize("cover", [0, 3, 8])
def test_cover_bounds_the_one_feature_rules_made_per_step(cover: int) -> None:
    features = np.zeros(10, dtype=bool)
    features[[0, 2, 3, 5, 7, 9]] = True
    learner = PartialRuleLearner(10, 2, np.random.default_rng(4), PRConfig(replay=0, tau=0, cover=cover))
    learner.learn(features, 1, 1.0, features)
    made = one_feature_rules(learner, 1)
    assert made <= set(np.flatnonzero(features)) and len(made) == (6 if cover in (0, 8) else 3)
    learner.learn(features, 1, 1.0, features)  # the next step covers those still missing
    assert one_feature_rules(learner, 1) == set(np.flatnonzero(features))


def test_cover_draws_only_when_more_rules_are_missing_than_it_allows() -> None:
    """With room for every missing rule the run is the one without ``cover``, to the bit (the
    reported runs at K = 0 need 12 at most); with less, the rules made vary with the seed."""
    features = np.zeros(10, dtype=bool)
    features[[0, 2, 3, 5, 7, 9]] = True
    runs = {}
    for cover, seed in [(0, 0), (6, 0), (2, 0), (2, 1), (2, 2)]:
        learner = PartialRuleLearner(10, 2, np.random.default_rng(seed), PRConfig(replay=0, tau=0, cover=cover))
        learner.learn(features, 1, 1.0, features)
        runs[cover, seed] = (frozenset(one_feature_rules(learner, 1)), learner.rng.random())
    assert runs[0, 0] == runs[6, 0]
    assert runs[2, 0][1] != runs[0, 0][1]  # a draw was taken
    assert len({runs[2, s][0] for s in range(3)}) > 1 and all(len(runs[2, s][0]) == 2 for s in range(3))


def test_the_packed_masks_stay_those_of_the_rules_while_the_pool_turns_over() -> None:
    """The packed views and supports that situations are tested against are made incrementally (a
    one-feature view from a table, a joined view as the or of its parents' words, a freed slot
    reused without a search): after a run that filled the pool, generated and evicted thousands of
    rules, each row equals the packing of its rule, and the free slots hold no mask."""
    learner = run("pr", 5, 3000, TaskConfig(n_irrelevant=70)).learner  # 94 features: two words per mask
    assert learner.rules_removed > 1000 and learner.rules_generated > 1000
    assert np.array_equal(learner._view_bits, pack_features(learner.view))
    assert np.array_equal(learner._support_bits[learner.in_use], pack_features(learner.support[learner.in_use]))
    assert not learner._view_bits[~learner.in_use].any() and len(learner._keys) == learner.n_rules


def test_a_rule_added_without_its_packed_view_is_active_only_where_its_features_are() -> None:
    learner = PartialRuleLearner(3, 1, np.random.default_rng(0), PRConfig(replay=0))
    slot = learner._add(np.array([True, False, True]), 1, 1)  # packed by _add itself
    assert slot in learner.active(np.array([True, True, True]))
    assert slot not in learner.active(np.array([True, True, False]))
