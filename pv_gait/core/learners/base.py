"""What every learner offers, so that one loop drives them all."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import asdict
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Learner(Protocol):
    """A controller that picks one of ``n_actions`` joint actions from a feature vector.

    ``learn`` takes a whole transition, so the same call serves on-line
    learning and learning from recorded transitions (off-policy, from a bag).
    """

    n_features: int
    n_actions: int

    def act(self, features: np.ndarray) -> int:
        """The action to execute in the situation described by ``features``."""
        ...

    def learn(self, features: np.ndarray, action: int, reward: float, next_features: np.ndarray) -> None:
        """Update from one transition (features, action, reward, next_features)."""
        ...

    @property
    def values_stored(self) -> int:
        """Values the learner stores, with the paper's accounting."""
        ...


def check_config(config: object, checks: dict[str, bool]) -> None:
    """ValueError naming ``config`` (a dataclass) and every message in ``checks`` whose condition is False."""
    failed = [msg for msg, ok in checks.items() if not ok]
    if failed:
        raise ValueError(f"invalid {type(config).__name__} {asdict(config)}: " + "; ".join(failed))  # type: ignore[arg-type]


def check_features(features: np.ndarray, n_features: int) -> np.ndarray:
    """``features`` as a bool vector of length ``n_features``, or ValueError."""
    arr = np.asarray(features)
    if arr.shape != (n_features,):
        raise ValueError(f"expected a feature vector of length {n_features}, got shape {arr.shape}")
    if arr.dtype != bool:
        if not np.all((arr == 0) | (arr == 1)):
            raise ValueError("feature values must be 0/1 or booleans")
        arr = arr.astype(bool)
    return arr


def check_action(action: int, n_actions: int) -> int:
    """``action`` as an int in [0, n_actions), or ValueError."""
    if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action < n_actions:
        raise ValueError(f"action must be an integer in [0, {n_actions}), got {action!r}")
    return int(action)


def argmax_random_tie(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest value; ties broken uniformly at random."""
    best = np.flatnonzero(values == values.max())
    return int(best[0]) if best.size == 1 else int(rng.choice(best))


def argmax_excluding(values: np.ndarray, exclude: "Collection[int]", rng: np.random.Generator) -> int:
    """:func:`argmax_random_tie` over the indices not in ``exclude`` (the same draw when it is empty)."""
    if not exclude:
        return argmax_random_tie(values, rng)
    skip = [check_action(a, values.size) for a in exclude]
    if len(set(skip)) == values.size:
        raise ValueError(f"every action is excluded ({values.size})")
    values = values.astype(float)  # a copy: the learner's own values stay
    values[skip] = -np.inf
    return argmax_random_tie(values, rng)


class GreedyPolicy:
    """Acts with a learner's ``greedy`` method and learns nothing: the deployable policy, evaluation
    without exploration.

    With ``loop_guard`` (the default) a :class:`~pv_gait.core.loop_guard.LoopGuard` keeps the policy
    from repeating a command in a loop that gains nothing; ``learn`` then only tells the guard what
    the command brought; ``watched`` is its :class:`~pv_gait.core.loop_guard.LoopGuard` argument (the
    leading features that make a situation) and ``keep_no_ops`` its option of that name.
    ``loop_guard=False`` is the plain greedy policy (its ablation).
    """

    def __init__(self, learner: Learner, loop_guard: bool = True, watched: "int | None" = None,
                 keep_no_ops: bool = True) -> None:
        if not hasattr(learner, "greedy"):
            raise TypeError(f"{type(learner).__name__} has no greedy action")
        from pv_gait.core.loop_guard import LoopGuard

        self.learner = learner
        self.n_features, self.n_actions = learner.n_features, learner.n_actions
        self.guard = LoopGuard(learner.n_actions, watched=watched, keep_no_ops=keep_no_ops) if loop_guard else None

    @property
    def values_stored(self) -> int:
        """Those of the wrapped learner."""
        return self.learner.values_stored

    def act(self, features: np.ndarray) -> int:
        """The wrapped learner's greedy action, among those the loop guard allows."""
        if self.guard is None:
            return self.learner.greedy(features)  # type: ignore[attr-defined]
        return self.learner.greedy(features, self.guard.exclude(features))  # type: ignore[attr-defined]

    def learn(self, features: np.ndarray, action: int, reward: float, next_features: np.ndarray) -> None:
        """Nothing is learned; the loop guard hears what ``action`` brought."""
        if self.guard is not None:
            self.guard.record(features, action, reward)

    def reset(self) -> None:
        """A new episode: the loop guard forgets the situations of the last one."""
        if self.guard is not None:
            self.guard.reset()
