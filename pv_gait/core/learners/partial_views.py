"""The partial-view learner of "Learning in Categorizable Environments" (Algorithms 1-4).

Names follow the paper, explained once here:

- v       a partial view: a set of features, *observed* when all are active.
- V       the views observed in the current situation; V_ant: before the action.
- q[v,a]  reward estimate of action a when v is observed (discounted return).
- e[v,a]  error estimate: running mean of |prediction - target|.
- i[v,a]  confidence index, moved +1/-1 by the interval test.
- c[v,a]  confidence min(beta, f(i)), also the weight of the old value in the
          updates (a learning rate of 1 - c).
- rho     relevance 1 / (1 + e); the winner view for a maximises rho * c.
- I[v,a]  the interval [q - 2e, q + 2e] the reward is expected to fall in.
- gamma   discount factor.       beta    top confidence.
- eta     index at which f reaches beta.
- delta   prediction error that triggers view generation.
- tau     views generated (or removed) per wrong prediction.
- mu      maximum number of views.   lambda  redundancy that eliminates a view.

Every choice the paper leaves open is listed, with its reason, in
docs/algorithm.md; the comments marked "choice" point at them.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from pv_gait.core.learners.base import argmax_excluding, argmax_random_tie, check_action, check_config, check_features

# Fields of PartialViewLearner.stats[v, a].
_Q, _E, _I, _C, _LO, _HI = range(6)


@dataclass(frozen=True)
class PVConfig:
    """Parameters of the partial-view learner; defaults are the paper's (Sec. 4.1)."""

    gamma: float = 0.9
    """Discount factor of the return that q estimates."""
    beta: float = 0.99
    """Top value of the confidence c (so statistics stay under revision)."""
    eta: int = 10
    """Confidence index at which the confidence function reaches beta."""
    delta: float = 10.0
    """Winner prediction error |q_v(a) - q| above which new views are generated."""
    tau: int = 3
    """Maximum number of views generated, or removed, per wrong prediction."""
    mu: int = 124
    """Maximum number of partial views, order-1 views included."""
    lam: float = 0.95
    """lambda: redundancy above which a generated view is eliminated."""
    generate_views: bool = True
    """If False, only the order-1 views are used (the paper's Figure 6 ablation)."""

    def __post_init__(self) -> None:
        check_config(self, {
            "gamma must be in [0, 1)": 0.0 <= self.gamma < 1.0,
            "beta must be in (0, 1)": 0.0 < self.beta < 1.0,
            "eta must be an integer >= 1": isinstance(self.eta, int) and self.eta >= 1,
            "delta must be >= 0": self.delta >= 0.0,
            "tau must be an integer >= 1": isinstance(self.tau, int) and self.tau >= 1,
            "mu must be an integer >= 1": isinstance(self.mu, int) and self.mu >= 1,
            "lam must be in [0, 1]": 0.0 <= self.lam <= 1.0,
        })


def confidence_table(beta: float, eta: int) -> np.ndarray:
    """c(i) = min(beta, f(i)) for i = 0..eta, with f(i) = beta * smoothstep(i / eta).

    Choice: smoothstep 3u^2 - 2u^3 is sigmoid-like (slow start, as in the
    paper's Figure 1), f(0) = 0 (first data fully replaces the initial values)
    and f(eta) = beta. The index never leaves [0, eta], so the table is all
    that is ever needed.
    """
    u = np.arange(eta + 1) / eta
    # u^3 by the C library's pow, not numpy's: on a CPU with AVX-512 numpy's own SIMD pow differs
    # from libm's in the last bit for a few entries (on AVX2 numpy calls libm), and the table, and
    # every run, would depend on the host. u^2 is u * u on every path.
    cube = np.array([math.pow(x, 3.0) for x in u])
    return np.minimum(beta, beta * (3 * u**2 - 2 * cube))


def interval_similarity(lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> np.ndarray:
    """|I1 & I2| / max(|I1|, |I2|), elementwise; 1 for two equal points, 0 for different
    ones, 0 against the empty interval [+inf, -inf]."""
    overlap = np.maximum(0.0, np.minimum(hi1, hi2) - np.maximum(lo1, lo2))
    width = np.maximum(hi1 - lo1, hi2 - lo2)
    # width 0: both are points (overlap 0), similar only if they coincide
    return np.divide(overlap, width, out=(lo1 == lo2).astype(float), where=width > 0)


class PartialViewLearner:
    """Reinforcement learner that evaluates actions through competing partial views.

    Args:
        n_features: number of binary features (24 + K for the hexapod).
        n_actions: number of joint actions (64 for the hexapod).
        rng: source of every random draw (guess, noise, ties).
        config: algorithm parameters.
    """

    def __init__(self, n_features: int, n_actions: int, rng: np.random.Generator, config: PVConfig = PVConfig()) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        if n_features < 1 or n_actions < 1:
            raise ValueError("n_features and n_actions must be positive")
        capacity = config.mu if config.generate_views else n_features
        if capacity < n_features:
            raise ValueError(
                f"mu = {config.mu} cannot hold the {n_features} order-1 views, which are never removed; "
                f"use mu >= {n_features}"
            )
        self.n_features, self.n_actions, self.rng, self.config = n_features, n_actions, rng, config
        self._c_table = confidence_table(config.beta, config.eta)
        self._actions = np.arange(n_actions)

        # (Initialize) PV = all order-1 views; q = e = i = 0; q_min = +inf, q_max = -inf.
        self.masks = np.zeros((capacity, n_features), dtype=bool)  # features of each view slot
        self.masks[np.arange(n_features), np.arange(n_features)] = True
        self.in_use = np.zeros(capacity, dtype=bool)
        self.in_use[:n_features] = True
        self.parents = np.full((capacity, 2), -1, dtype=np.int64)  # components v1, v2 of v = v1 (+) v2
        self.creation_error = np.full(capacity, np.inf)  # order-1 views: never removed
        # q, e, i per (view, action), with derived values kept in step so the hot
        # path reads one record per (view, action): c = table[i] and the interval
        # I = [lo, hi] = [q - 2e, q + 2e]. One (mu, actions, 6) array; q, e, i, c
        # below are views of it. The winner score rho * c = c / (1 + e) is kept
        # contiguous in its own array because every winner search scans it.
        # One extra record after the last slot stands for a missing component
        # (parent index -1): its empty interval [+inf, -inf] has similarity 0 to any.
        self._records = np.zeros((capacity + 1, n_actions, 6))
        self._records[capacity, :, _LO], self._records[capacity, :, _HI] = np.inf, -np.inf
        self.stats = self._records[:capacity]
        self.score = np.zeros((capacity, n_actions))
        self.q_min, self.q_max = np.inf, -np.inf
        # For generated views: the larger similarity of I_v(a) to its components'
        # where c_v(a) >= beta, +inf elsewhere (what redundancy takes the minimum of).
        self._judged = np.full((capacity, n_actions), np.inf)
        self._mask_f = self.masks.astype(np.float32)
        self._keys: dict[bytes, int] = {self._key(self.masks[s]): s for s in range(n_features)}
        self._n_views = n_features
        self._structure = 0  # bumped when a view is added or removed
        self._observed_cache: tuple[int, bytes, np.ndarray] = (-1, b"", np.empty(0, dtype=np.int64))
        self.steps = 0  # transitions learned from
        self.views_generated = 0
        self.views_removed = 0

    # -- bookkeeping -------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        """Reward estimates q[v, a] (a view of the state, do not write)."""
        return self.stats[..., _Q]

    @property
    def e(self) -> np.ndarray:
        """Error estimates e[v, a]."""
        return self.stats[..., _E]

    @property
    def i(self) -> np.ndarray:
        """Confidence indices i[v, a] (integers in [0, eta])."""
        return self.stats[..., _I].astype(np.int64)

    @property
    def c(self) -> np.ndarray:
        """Confidences c[v, a] = min(beta, f(i[v, a]))."""
        return self.stats[..., _C]

    @property
    def capacity(self) -> int:
        """Number of view slots (mu, or n_features when generation is off)."""
        return self.masks.shape[0]

    @property
    def n_views(self) -> int:
        """Number of partial views in PV."""
        return self._n_views

    @property
    def values_stored(self) -> int:
        """3 values (q, e, i) per view slot and action: 3 * mu * 64 with the defaults."""
        return 3 * self.capacity * self.n_actions

    @staticmethod
    def _key(mask: np.ndarray) -> bytes:
        return np.packbits(mask).tobytes()

    def view_features(self, slot: int) -> tuple[int, ...]:
        """Indices of the features of the view in ``slot``."""
        return tuple(int(k) for k in np.flatnonzero(self.masks[slot]))

    def observed(self, features: np.ndarray) -> np.ndarray:
        """Slots of the views observed in a situation: those whose features are all active."""
        key = features.tobytes()
        version, cached_key, views = self._observed_cache
        if version == self._structure and cached_key == key:
            return views
        missing = self._mask_f @ (~features).astype(np.float32)
        views = np.flatnonzero(self.in_use & (missing == 0))
        if views.size == 0:
            raise ValueError("no partial view is observed: at least one feature must be active")
        self._observed_cache = (self._structure, key, views)
        return views

    def winners(self, views: np.ndarray) -> np.ndarray:
        """Winner(V, a) for every action a: the view of V maximising rho * c (first on ties)."""
        return views[self.score[views].argmax(axis=0)]

    # -- Algorithm 2: action selection ---------------------------------------
    def act(self, features: np.ndarray) -> int:
        """Pick the action with the highest confidence-blended guess."""
        features = check_features(features, self.n_features)
        won = self.stats[self.winners(self.observed(features)), self._actions]  # (actions, 6)
        q, e, c = won[:, _Q], won[:, _E], won[:, _C]
        u = self.rng.random((2, self.n_actions))
        guess = q + (4.0 * u[0] - 2.0) * e  # q + random(-2e, 2e)
        # Choice: before any target was seen (q_min > q_max) the noise is 0.
        noise = self.q_min + u[1] * (self.q_max - self.q_min) if self.q_min <= self.q_max else 0.0
        guess = c * guess + (1.0 - c) * noise
        return argmax_random_tie(guess, self.rng)

    def greedy(self, features: np.ndarray, exclude: "Collection[int]" = ()) -> int:
        """The action whose winner predicts the highest q, without exploration noise, among those
        not in ``exclude`` (for evaluating what was learned; the paper's learner acts with :meth:`act`)."""
        features = check_features(features, self.n_features)
        q = self.stats[self.winners(self.observed(features)), self._actions, _Q]
        return argmax_excluding(q, exclude, self.rng)

    # -- Algorithm 1, system update --------------------------------------------
    def learn(self, features: np.ndarray, action: int, reward: float, next_features: np.ndarray,
              next_action: "int | None" = None) -> None:
        """Statistics update (Algorithm 3) then partial view management (Algorithm 4).

        With ``next_action`` (learning from a recorded run, see docs/recording.md)
        the target bootstraps on the action the recorded controller took next
        instead of the best one: the recorded policy is evaluated, so actions the
        recording never tried cannot inflate the targets through the max.
        """
        features = check_features(features, self.n_features)
        next_features = check_features(next_features, self.n_features)
        a = check_action(action, self.n_actions)
        if not math.isfinite(reward):
            raise ValueError(f"reward must be finite, got {reward!r}")
        v_ant = self.observed(features)
        v_new = self.observed(next_features)

        # Target q = r + gamma * max_a' q_Winner(V, a')(a'), winners before the update.
        next_q = self.stats[self.winners(v_new), self._actions, _Q]
        bootstrap = next_q.max() if next_action is None else next_q[check_action(next_action, self.n_actions)]
        q_target = float(reward) + self.config.gamma * float(bootstrap)
        before = self.stats[v_ant, a]  # (|V_ant|, 6), a copy
        # Choice: the error that drives view management is the winner's, measured
        # before the statistics move towards the target.
        error = abs(before[self.score[v_ant, a].argmax(), _Q] - q_target)

        self._update_statistics(v_ant, a, q_target, before)
        self.steps += 1
        if self.config.generate_views:
            self._manage_views(v_ant, a, q_target, error, before[:, _Q], before[:, _C])

    # -- Algorithm 3: statistics update ---------------------------------------
    def _update_statistics(self, v_ant: np.ndarray, a: int, q_target: float, before: np.ndarray) -> None:
        cfg = self.config
        self.q_min, self.q_max = min(self.q_min, q_target), max(self.q_max, q_target)
        q_old, e_old, i, c = before[:, _Q], before[:, _E], before[:, _I], before[:, _C]
        after = np.empty_like(before)
        after[:, _Q] = c * q_old + (1.0 - c) * q_target
        # Choice: e learns from the error of the prediction that was made,
        # |q_old - target|, so that I = [q - 2e, q + 2e] does not collapse to
        # zero width after the first update (c = 0 makes q jump to the target).
        after[:, _E] = c * e_old + (1.0 - c) * np.abs(q_old - q_target)
        # The interval test comes after both updates, in the paper's order.
        inside = np.abs(q_target - after[:, _Q]) <= 2.0 * after[:, _E]
        # Choice: the index stays in [0, eta]; +1 only while c < beta.
        i = np.where(inside, np.where(c < cfg.beta, i + 1.0, i), np.maximum(i - 1.0, 0.0))
        after[:, _I] = i
        after[:, _C] = self._c_table[i.astype(np.int64)]
        after[:, _LO] = after[:, _Q] - 2.0 * after[:, _E]
        after[:, _HI] = after[:, _Q] + 2.0 * after[:, _E]
        self.stats[v_ant, a] = after
        self.score[v_ant, a] = after[:, _C] / (1.0 + after[:, _E])

    # -- Algorithm 4: partial view management ---------------------------------
    def _component_similarity(self, slots: "np.ndarray | slice", cols: "int | slice") -> np.ndarray:
        """max(similarity(I_v(a), I_v1(a)), similarity(I_v(a), I_v2(a))) for v in slots, a in cols.

        A component that was removed (or a free slot's missing one) counts as
        similarity 0.
        """
        own = self.stats[slots, cols][:, None]  # (n, 1, [actions,] 6)
        comp = self._records[self.parents[slots], cols]  # (n, 2, [actions,] 6); -1: the empty record
        return interval_similarity(own[..., _LO], own[..., _HI], comp[..., _LO], comp[..., _HI]).max(axis=1)

    def redundancy(self, slots: "np.ndarray | slice") -> np.ndarray:
        """redundancy(v) = min over actions a of the similarity of I_v(a) to its components'.

        Choice: the minimum runs over the actions on which v's confidence has
        reached beta; a view with no such action (barely tried) has
        redundancy 0, so it is not removed.
        """
        mins = self._judged[slots].min(axis=1)
        return np.where(np.isinf(mins), 0.0, mins)

    def _refresh_similarity(self, slots: "np.ndarray | slice", cols: "int | slice") -> None:
        """Recompute similarity (and what redundancy reads) of ``slots`` x ``cols``."""
        sim = self._component_similarity(slots, cols)
        self._judged[slots, cols] = np.where(self.stats[slots, cols, _C] >= self.config.beta, sim, np.inf)

    def _manage_views(
        self, v_ant: np.ndarray, a: int, q_target: float, error: float, q_old: np.ndarray, c_old: np.ndarray
    ) -> None:
        cfg = self.config
        n1 = self.n_features
        # (Partial view elimination) generated views too similar to their components.
        # Only column a changed at this step, so refreshing column a of every
        # generated slot keeps what redundancy reads (`_judged`) exact.
        if self._n_views > n1:
            generated = slice(n1, None)
            self._refresh_similarity(generated, a)
            redundant = np.flatnonzero(self.in_use[generated] & (self.redundancy(generated) > cfg.lam)) + n1
            if redundant.size:
                self._remove(redundant)

        if error <= cfg.delta:
            return
        # A wrong prediction with a full PV: drop up to tau views created for smaller errors.
        if self._n_views == self.capacity:
            generated = np.flatnonzero(self.in_use[n1:]) + n1
            weaker = generated[self.creation_error[generated] < error]
            self._remove(weaker[np.argsort(self.creation_error[weaker], kind="stable")[: cfg.tau]])

        # (Partial view generation) combine pairs of V_ant, best-ranked first.
        # Choice: rank by c|q_vi(a) - q| + (1 - c)(q_max - q_min) with the
        # pre-update q and c, then try pairs (0,1), (0,2), (1,2), (0,3), ...
        # Only views still in PV can be combined: some of V_ant may have just been removed.
        kept = self.in_use[v_ant]
        v_ant, q_old, c_old = v_ant[kept], q_old[kept], c_old[kept]
        spread = self.q_max - self.q_min
        rank = v_ant[np.argsort(c_old * np.abs(q_old - q_target) + (1.0 - c_old) * spread, kind="stable")]
        created = 0
        for hi_pos in range(1, len(rank)):
            for lo_pos in range(hi_pos):
                if created == cfg.tau or self._n_views >= self.capacity:
                    return
                if self._create(int(rank[lo_pos]), int(rank[hi_pos]), error):
                    created += 1

    def _create(self, v1: int, v2: int, error: float) -> bool:
        """Add v1 (+) v2 unless it is a syntactic duplicate; True if added."""
        mask = self.masks[v1] | self.masks[v2]
        key = self._key(mask)
        if key in self._keys:
            return False
        slot = int(np.flatnonzero(~self.in_use)[0])
        self.masks[slot] = mask
        self._mask_f[slot] = mask
        self.in_use[slot] = True
        self.parents[slot] = (v1, v2)
        self.creation_error[slot] = error
        self.stats[slot] = 0.0
        self.score[slot] = 0.0
        self._refresh_similarity(np.array([slot]), slice(None))
        self._keys[key] = slot
        self._n_views += 1
        self._structure += 1
        self.views_generated += 1
        return True

    def _remove(self, slots: np.ndarray) -> None:
        """Remove generated views; their children forget them as components."""
        for slot in slots:
            slot = int(slot)
            if slot < self.n_features:
                raise AssertionError("order-1 views are never removed")
            del self._keys[self._key(self.masks[slot])]
            self.masks[slot] = False
            self._mask_f[slot] = 0.0
            self.in_use[slot] = False
            self.parents[slot] = -1
            orphans = np.flatnonzero((self.parents == slot).any(axis=1))
            self.parents[self.parents == slot] = -1
            if orphans.size:
                self._refresh_similarity(orphans, slice(None))
            self.creation_error[slot] = np.inf
            self._n_views -= 1
            self._structure += 1
            self.views_removed += 1
