"""Tabular Q-learning baseline (Watkins and Dayan, 1992), as in the paper's Section 4.2.

The state is the whole feature vector. Rows of the table are allocated when a
situation is first seen, but the memory accounting reports the full table, as
the paper does: 2^(12 + K) distinguishable situations times 64 actions.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import asdict, dataclass

import numpy as np

from pv_gait.core.learners.base import argmax_excluding, argmax_random_tie, check_action, check_features


@dataclass(frozen=True)
class QConfig:
    """Parameters of the Q-learning baseline; defaults are the paper's."""

    alpha: float = 0.1
    """Learning rate."""
    epsilon: float = 0.1
    """Probability of a uniformly random (exploratory) action."""
    gamma: float = 0.9
    """Discount factor."""

    def __post_init__(self) -> None:
        if not (0.0 < self.alpha <= 1.0 and 0.0 <= self.epsilon <= 1.0 and 0.0 <= self.gamma < 1.0):
            raise ValueError(f"invalid QConfig {asdict(self)}: need 0 < alpha <= 1, 0 <= epsilon <= 1, 0 <= gamma < 1")


class QLearner:
    """Epsilon-greedy tabular Q-learning over feature-vector situations.

    Args:
        n_features: length of the feature vector.
        n_actions: number of joint actions.
        rng: source of exploration and tie-breaking draws.
        config: algorithm parameters.
        n_situations: number of distinguishable situations, for the memory
            accounting (default 2^n_features; 2^(12+K) for the hexapod, whose 24
            leg features come in complementary pairs).
    """

    def __init__(
        self,
        n_features: int,
        n_actions: int,
        rng: np.random.Generator,
        config: QConfig = QConfig(),
        n_situations: "int | None" = None,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self.n_features, self.n_actions, self.rng, self.config = n_features, n_actions, rng, config
        self.n_situations = 2**n_features if n_situations is None else n_situations
        self.table: dict[bytes, np.ndarray] = {}

    @property
    def values_stored(self) -> int:
        """Size of the full table: situations x actions."""
        return self.n_situations * self.n_actions

    def _row(self, features: np.ndarray) -> np.ndarray:
        key = np.packbits(features).tobytes()
        row = self.table.get(key)
        if row is None:
            row = self.table[key] = np.zeros(self.n_actions)
        return row

    def act(self, features: np.ndarray) -> int:
        """Epsilon-greedy action."""
        row = self._row(check_features(features, self.n_features))
        if self.rng.random() < self.config.epsilon:
            return int(self.rng.integers(self.n_actions))
        return argmax_random_tie(row, self.rng)

    def greedy(self, features: np.ndarray, exclude: "Collection[int]" = ()) -> int:
        """The best-valued action of the situation not in ``exclude``, without exploration (for evaluation)."""
        return argmax_excluding(self._row(check_features(features, self.n_features)), exclude, self.rng)

    def learn(self, features: np.ndarray, action: int, reward: float, next_features: np.ndarray) -> None:
        """Q(s, a) += alpha * (r + gamma * max_a' Q(s', a') - Q(s, a))."""
        a = check_action(action, self.n_actions)
        if not np.isfinite(reward):
            raise ValueError(f"reward must be finite, got {reward!r}")
        row = self._row(check_features(features, self.n_features))
        target = float(reward) + self.config.gamma * float(self._row(check_features(next_features, self.n_features)).max())
        row[a] += self.config.alpha * (target - row[a])
