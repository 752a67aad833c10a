"""Off-policy learning from recorded transitions (a warm start from a bag's step log)."""

from __future__ import annotations

from pv_gait.core.learners import Learner, PartialViewLearner


def learn_from_recording(learner: Learner, transitions: list, bootstrap_on_recorded: bool = True) -> int:
    """Feed recorded (features, action, reward, next features, next action) transitions to
    ``learner`` without acting; returns how many it learned. With ``bootstrap_on_recorded`` a
    transition whose next action was not recorded is skipped (nothing to bootstrap on), and a
    PV learner bootstraps on the recorded next action; otherwise on its best action."""
    learned = 0
    for features, action, reward, next_features, next_action in transitions:
        if bootstrap_on_recorded and next_action is None:
            continue
        if bootstrap_on_recorded and isinstance(learner, PartialViewLearner):
            learner.learn(features, action, reward, next_features, next_action)
        else:
            learner.learn(features, action, reward, next_features)
        learned += 1
    return learned
