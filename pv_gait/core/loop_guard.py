"""The loop guard of the deployable (greedy) policies: no command repeated in a loop that gains nothing.

A greedy policy with learning off is deterministic, so where its values are
wrong it can cycle for ever: on the hexapod, stepping a tripod whose legs are
already advanced, letting it down, and stepping it again (three situations,
nothing gained), or a command that changes nothing alternating with a vetoed
one. Online, learning and the exploration noise break such loops; with
learning off nothing does. The guard does what a robot's progress checker
does (Nav2's, for instance) in the smallest form. When the robot is back in
a situation it was in before (the same watched features: on the hexapod
its posture, the 24 leg features, as a progress checker watches the pose,
since irrelevant sensors make every observation new) and no step since gained
any reward, it closed a loop: the command that brought it back is barred in
the situation it was taken in, and the policy takes its next best command
there. Bars add up while nothing is gained and are all lifted by the first
rewarded step. Nothing is learned and nothing random is drawn, and a policy
that never comes back to a situation without progress is not changed at all:
a walking gait comes back to its situations with reward gained every cycle.

docs/algorithm.md, "The deployable policy", gives what it buys for each
learner, measured with and without it, and what the option ``keep_no_ops``
(a command that changed nothing stays barred where it did) measured.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np


class LoopGuard:
    """The commands a deterministic policy must not take now, from what it did and gained since."""

    def __init__(self, n_actions: int, memory: int = 256, watched: "int | None" = None,
                 keep_no_ops: bool = True) -> None:
        """``n_actions``: the policy's commands (a situation where all are barred starts over);
        ``memory``: situations remembered (the most recent ones); a loop through more of them goes
        unnoticed, which bounds the guard's memory on a robot that runs for days; ``watched``: the
        leading features that make a situation (the robot's posture, as a progress checker watches
        the pose), None for all of them. Sensors that change at every step whatever the robot does
        make every observation new, and a guard keyed on them never sees a loop. ``keep_no_ops``: a
        command that left the robot where it was without a reward (a no-op or a veto) stays barred
        there until the episode ends; a rewarded step lifts only the other bars (off: it lifts all; on by
        default since session 24, docs/algorithm.md, "The deployable policy")."""
        checked = {"n_actions": n_actions, "memory": memory} | ({} if watched is None else {"watched": watched})
        for name, value in checked.items():
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        self.n_actions, self.memory, self.watched, self.keep_no_ops = n_actions, memory, watched, keep_no_ops
        self._visited: OrderedDict[bytes, int] = OrderedDict()  # situation -> step of its last visit
        self._barred: dict[bytes, set[int]] = {}  # situation -> commands barred there (the no-ops among them)
        self._no_ops: dict[bytes, set[int]] = {}  # situation -> commands that changed nothing there (keep_no_ops)
        self._previous: "tuple[bytes, int] | None" = None  # the last (situation, command) taken
        self._steps = 0
        self._progress = -1  # the last step whose reward was positive
        self.loops = 0
        """Loops closed (each barred one command)."""

    def exclude(self, features: np.ndarray) -> tuple[int, ...]:
        """The commands not to take in ``features``, where the robot is now. Call it once per step,
        before acting: coming back to a situation without progress since bars the command that came
        back."""
        key = self._key(features)
        last = self._visited.get(key)
        if last is not None and self._progress < last and self._previous is not None:
            situation, command = self._previous
            barred = self._barred.setdefault(situation, set())
            barred.add(command)
            if self.keep_no_ops and situation == key:  # it stayed where it was: it will again
                self._no_ops.setdefault(key, set()).add(command)
            if len(barred) == self.n_actions:  # every command was tried there: start over
                barred.clear()
                self._no_ops.pop(situation, None)
            self.loops += 1
        return tuple(sorted(self._barred.get(key, ())))

    def _key(self, features: np.ndarray) -> bytes:
        """The situation ``features`` make: the watched ones."""
        features = np.asarray(features, dtype=bool)
        if self.watched is not None:
            if features.shape[-1] < self.watched:
                raise ValueError(f"{features.shape[-1]} features, fewer than the {self.watched} watched")
            features = features[: self.watched]
        return features.tobytes()

    def record(self, features: np.ndarray, action: int, reward: float) -> None:
        """The policy took ``action`` in ``features`` and received ``reward``."""
        if not np.isfinite(reward):
            raise ValueError(f"reward must be finite, got {reward!r}")
        key = self._key(features)
        self._visited.pop(key, None)
        self._visited[key] = self._steps
        while len(self._visited) > self.memory:
            forgotten, _ = self._visited.popitem(last=False)
            self._barred.pop(forgotten, None)
            self._no_ops.pop(forgotten, None)
        self._previous = (key, int(action))
        if reward > 0.0:  # progress lifts every bar but the no-ops'
            self._progress = self._steps
            self._barred = {situation: set(commands) for situation, commands in self._no_ops.items()}
        self._steps += 1

    def reset(self) -> None:
        """Forget every situation (a new episode: the robot was set in a new posture)."""
        self._visited.clear()
        self._barred.clear()
        self._no_ops.clear()
        self._previous = None
        self._steps, self._progress = 0, -1
