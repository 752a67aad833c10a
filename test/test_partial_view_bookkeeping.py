"""What `pv` keeps to avoid recomputing, checked against a recomputation along a run in which views are
generated, eliminated and orphaned: the redundancy inputs (_judged) and the parent links."""

from __future__ import annotations

import numpy as np

from pv_gait.core.learners import PVConfig
from pv_gait.core.learners.partial_views import _C, PartialViewLearner
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import GaitTask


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
