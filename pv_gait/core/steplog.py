"""The step log: one per-step record of a run, whoever observed it.

Step k of a run is what the robot reported at k (odometry, stability verdict,
episode start, legs in the air), the features computed from it, and the command
that answered it. The reward of the command of step k - 1 is settled once the
odometry of k - 1 and k and the stability report of k are in (the learner's own
rule, :func:`pv_gait.core.task.reward_from_odometry`).

One class serves every observer: the bringup watcher (live, from DDS), the bag
analysis (from a recording), the learner node (its inbox of incomplete steps)
and the summaries of in-process runs, so that they cannot disagree on what a
step, a reward or a gait is.

The rule for duplicates: the first report of a step stands. A robot re-sends a
step with the same content; anything else for a step already reported is stale.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pv_gait.core.gait import describe_pattern, dominant_pattern, is_tripod_gait
from pv_gait.core.task import OPTIMAL_AVERAGE, reward_from_odometry

#: The parts of a step that the learner needs before it can act on it.
LEARNER_PARTS = ("features", "odometry", "vetoed")


@dataclass
class StepLog:
    """Per-step record of a run: step k -> what the robot reported and the command answering it."""

    odometry: dict[int, float] = field(default_factory=dict)
    """Odometry x (m) reported at step k."""
    vetoed: dict[int, bool] = field(default_factory=dict)
    """Whether the command of step k - 1 was vetoed (the stability report of step k)."""
    episode_start: dict[int, bool] = field(default_factory=dict)
    """Whether step k starts a new episode (a new posture: no transition k - 1 -> k)."""
    in_air: dict[int, np.ndarray] = field(default_factory=dict)
    """Legs in the air at step k (joint states)."""
    features: dict[int, np.ndarray] = field(default_factory=dict)
    """Binary features of step k."""
    feature_names: tuple[str, ...] = ()
    """Names of the features, in the order of the feature vectors."""
    actions: dict[int, int] = field(default_factory=dict)
    """The command that answered step k."""
    rejected: int = 0
    """Messages that could not be read (counted by whoever fills the log)."""
    _reward: dict[int, float] = field(default_factory=dict, repr=False)
    _last_step: int = field(default=0, repr=False)
    _last_settled: int = field(default=0, repr=False)

    # -- filling: the first report of a step stands ---------------------------------------------
    def add_odometry(self, step: int, x: float) -> None:
        if step in self.odometry:
            return
        self.odometry[step] = x
        self._last_step = max(self._last_step, step)
        self._settle(step)
        self._settle(step + 1)

    def add_stability(self, step: int, vetoed: bool, episode_start: bool = False) -> None:
        if step in self.vetoed:
            return
        self.vetoed[step] = vetoed
        self.episode_start[step] = episode_start
        self._settle(step)

    def add_features(self, step: int, values: np.ndarray) -> None:
        self.features.setdefault(step, values)

    def add_joint_states(self, step: int, in_air: np.ndarray) -> None:
        self.in_air.setdefault(step, in_air)

    def add_command(self, step: int, action: int) -> None:
        # Whether a command is "ahead" of the robot cannot be told from arrival order: one
        # topic's reader can lag another's by 160 steps on a loaded machine (measured in a
        # recorded bag), and such a check dropped real commands. The first command stands.
        self.actions.setdefault(step, action)

    def has(self, step: int, parts: tuple[str, ...] = LEARNER_PARTS) -> bool:
        """True once every one of ``parts`` (attribute names) of ``step`` is in."""
        return all(step in getattr(self, part) for part in parts)

    def forget(self, steps: "list[int] | range") -> None:
        """Drop everything recorded for ``steps`` (a bounded inbox, such as the learner node's)."""
        for part in (self.odometry, self.vetoed, self.episode_start, self.in_air, self.features, self.actions, self._reward):
            for k in steps:
                part.pop(k, None)

    def newest(self, parts: tuple[str, ...]) -> dict[str, "int | None"]:
        """The newest step of each of ``parts`` (attribute names; None: nothing of it yet): where a
        stalled run stopped."""
        return {part: max(getattr(self, part), default=None) for part in parts}

    def steps_held(self) -> set[int]:
        """Every step of which something is recorded."""
        return set(self.odometry) | set(self.vetoed) | set(self.features) | set(self.in_air) | set(self.actions)

    # -- rewards ----------------------------------------------------------------------------------
    def _settle(self, k: int) -> None:
        """Reward of the command of step k - 1, once odometry k - 1, k and stability k are in."""
        if k >= 1 and k not in self._reward and k - 1 in self.odometry and k in self.odometry and k in self.vetoed:
            self._reward[k] = reward_from_odometry(self.odometry[k - 1], self.odometry[k], self.vetoed[k])
            self._last_settled = max(self._last_settled, k)

    @property
    def reward_by_step(self) -> dict[int, float]:
        """k -> reward of the command of step k - 1, for every settled k."""
        return self._reward

    @property
    def episode_starts(self) -> set[int]:
        """The steps that start an episode."""
        return {k for k, start in self.episode_start.items() if start}

    @property
    def last_step(self) -> int:
        """The highest step whose odometry was reported."""
        return self._last_step

    def rewards(self) -> tuple[np.ndarray, np.ndarray]:
        """(steps k, rewards of the commands of k - 1) in step order, settled steps only."""
        ks = sorted(self._reward)
        return np.array(ks, dtype=np.int64), np.array([self._reward[k] for k in ks])

    def recent_mean(self, n: int) -> "float | None":
        """Mean reward of the settled steps among the last ``n`` up to the latest settled one."""
        if not self._reward:
            return None
        last = self._last_settled
        values = [self._reward[k] for k in range(max(1, last - n + 1), last + 1) if k in self._reward]
        return float(np.mean(values))

    def learnable(self, up_to: int) -> int:
        """Transitions k - 1 -> k with k <= ``up_to`` that lie inside one episode and were reported
        completely: what any learner following this run could have learned."""
        starts = self.episode_starts
        return sum(1 for k in self._reward if k <= up_to and k not in starts)

    # -- transitions ------------------------------------------------------------------------------
    def transitions_with_next_action(self) -> list[tuple[np.ndarray, int, float, np.ndarray, "int | None"]]:
        """(features_k, action_k, reward, features_k+1, action_k+1 or None) of every recorded
        transition, episode starts excluded (a learner would not learn them either)."""
        out = []
        for k in sorted(self.actions):
            nxt = k + 1
            if k in self.features and nxt in self.features and nxt in self._reward and not self.episode_start.get(nxt, False):
                out.append((self.features[k], self.actions[k], self._reward[nxt], self.features[nxt], self.actions.get(nxt)))
        return out

    def transitions(self) -> list[tuple[np.ndarray, int, float, np.ndarray]]:
        """(features_k, action_k, reward, features_k+1) of every recorded transition."""
        return [t[:4] for t in self.transitions_with_next_action()]

    # -- summary ----------------------------------------------------------------------------------
    def summary(self, window: int) -> "StepSummary | None":
        """The run's summary over its last ``window`` settled steps (None before the first one)."""
        steps, rewards = self.rewards()
        if rewards.size == 0:
            return None
        tail = sorted(self.actions)[-min(window, rewards.size):]
        return summarise_steps(rewards, np.array([self.actions[k] for k in tail], dtype=np.int64),
                               np.array([self.vetoed.get(k + 1, False) for k in tail], dtype=bool),
                               window, last_step=self.last_step,
                               vetoes=int(sum(self.vetoed.get(k, False) for k in range(1, self.last_step + 1))))


@dataclass(frozen=True)
class StepSummary:
    """What a run amounted to: rewards, vetoes and the gait of its last window."""

    steps: int
    window: int
    final_average: float
    average: float
    vetoes: int
    pattern: list[tuple[str, float]]
    tripod: bool

    def lines(self) -> list[str]:
        """The summary in words (bringup, soak, the demo)."""
        return [f"steps: {self.steps}",
                f"average reward over the last {self.window} steps: {self.final_average:.2f} "
                f"(whole run {self.average:.2f}; optimum {OPTIMAL_AVERAGE:g})",
                f"commands vetoed as unstable: {self.vetoes}",
                "gait over the last window (legs stepping together): " + (describe_pattern(self.pattern) or "none")]


def summarise_steps(rewards: np.ndarray, tail_actions: np.ndarray, tail_vetoed: "np.ndarray | None", window: int,
                    last_step: int, vetoes: int) -> StepSummary:
    """One summary rule for every run: final average over the last ``window`` rewards, and the
    dominant stepping sets and tripod verdict of the commands of that window (vetoed ones aside)."""
    window = min(window, rewards.size)
    return StepSummary(steps=last_step, window=window, final_average=float(rewards[-window:].mean()),
                       average=float(rewards.mean()), vetoes=vetoes,
                       pattern=dominant_pattern(tail_actions, tail_vetoed),
                       tripod=bool(is_tripod_gait(tail_actions, tail_vetoed)))
