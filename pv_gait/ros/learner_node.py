"""``learner`` node: features and the robot's reports in, per-leg commands out.

For every control step k it waits until it has the features, the odometry and
the stability report of k (any arrival order), then:

1. learns from the transition k-1 -> k, with the reward computed from what the
   robot measured (odometry difference; -50 if the command was vetoed), unless
   the robot reports a new episode (new posture) or step k-1 was not seen;
2. picks the action for k and publishes it, stamped k.

A step already answered is answered again with the same command (the robot
re-published it) and never learned twice; older steps are ignored. The
algorithm is chosen by the ``algorithm`` parameter (pv, qlearning, handcoded).
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node

from hexapod_sim.model import N_ACTIONS
from pv_gait.core.features import N_LEG_FEATURES, feature_names
from pv_gait.core.learners import KINDS, make_learner
from pv_gait.core.learners.base import GreedyPolicy
from pv_gait.core.params import parameter_specs, params_from_dict
from pv_gait.core.persistence import CheckpointError, load_checkpoint, save_checkpoint, set_aside
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.steplog import StepLog
from pv_gait.core.task import reward_from_odometry
from pv_gait.ros import contract
from pv_gait.ros.node_support import (InputMonitor, Param, check_writable_file, declare_all, publisher, run_node,
                                      subscription, warn_once)


@dataclass
class Decision:
    """The last step acted on."""

    step: int
    features: np.ndarray
    odometry: float
    action: int
    msg: object = field(repr=False)


class LearnerNode(Node):
    """Runs a learner against the topic contract."""

    #: The loop topics it publishes (a container delivers them in process, pv_gait.ros.intra_process).
    STEP_OUTPUTS = (contract.LEG_COMMANDS,)

    #: Incomplete steps kept while waiting for their parts.
    WINDOW = 64
    #: Re-sends of an older step by the robot followed after which the learner takes the
    #: robot's numbering as the truth again (the learner was led ahead of it, or the robot
    #: restarted its numbering): it resynchronises, as after a restart, and answers the next
    #: re-send (0.5 s each in lockstep): four re-sends, two seconds, one step.
    RESYNC_AFTER = 3
    #: Seconds without a step of the run followed after which the learner follows another.
    FOLLOW_TIMEOUT = 2.0
    #: Seconds the first command waits for ``wait_for_readers`` readers at most.
    READERS_TIMEOUT = 10.0

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("learner", **node_kwargs)
        # The robot side owns the postures and the feature detector the random features.
        values = declare_all(self, self.parameters())
        own = {name: values.pop(name)
               for name in ("checkpoint", "checkpoint_every", "resume", "learn", "warm_start_bag", "wait_for_readers")}
        params = params_from_dict(values)
        checkpoint, self.checkpoint_every, resume, self.learning = (own[k] for k in ("checkpoint", "checkpoint_every",
                                                                                      "resume", "learn"))
        self.checkpoint = check_writable_file(checkpoint, "checkpoint") if checkpoint else None
        self.algorithm = params.algorithm
        self._params = params
        self._build_learner(params.task.n_irrelevant)
        self._refused_layouts: set[tuple[str, ...]] = set()
        self.resumed_from = 0
        if resume and self.checkpoint is not None and self.checkpoint.exists():
            self._resume(self.checkpoint)
        warm_bag = own["warm_start_bag"]
        self._warm = bool(warm_bag)
        if warm_bag:
            self._warm_start(Path(warm_bag))
        self.learned = self.resumed_from
        self._deployed: "GreedyPolicy | None" = None  # with learning off (see _deployed_policy)
        self.last: "Decision | None" = None
        self.monitor = InputMonitor(self, extra=lambda: {
            "learned": self.learned, "step": -1 if self.last is None else self.last.step})
        self.inbox = StepLog()  # the parts of the steps not acted on yet
        self._held: set[int] = set()  # the steps of which the inbox holds something (StepLog.steps_held, kept)
        self.run: "str | None" = None  # the robot's run followed (its stability reports' run id)
        self._runs: dict[int, str] = {}  # the run id of each held step's stability report
        self._stale_reports = 0  # consecutive reports of an older step of the run followed
        self._last_acted = 0.0  # time.monotonic() of the last step acted on
        self.rewards: deque[float] = deque(maxlen=1000)  # the latest rewards learned from (bounded: soaks)
        self._readers_wanted = own["wait_for_readers"]
        self._readers_deadline: "float | None" = None  # set at the first step held back for them

        self.pub = publisher(self, contract.LEG_COMMANDS)
        subscription(self, contract.FEATURES, self.on_features, losses=self.monitor)
        subscription(self, contract.ODOMETRY, self.on_odometry, losses=self.monitor)
        subscription(self, contract.STABILITY, self.on_stability, losses=self.monitor)
        self.monitor.expect([contract.FEATURES, contract.ODOMETRY, contract.STABILITY])
        self.create_timer(2.0, self._check_graph)
        self.get_logger().info(f"learner ready: {self.algorithm}, {len(self.names)} features, {N_ACTIONS} actions")

    def _build_learner(self, n_irrelevant: int) -> None:
        """A fresh learner over the 24 features and ``n_irrelevant`` random ones, from the seed."""
        p = self._params
        self.names = feature_names(n_irrelevant)
        self.learner = make_learner(p.algorithm, n_irrelevant, spawn_rngs(p.seed)["learner"], p.pv, p.q,
                                    p.handcoded_exploration)

    def _other_layout(self, msg: Any) -> bool:
        """Features named differently from what the learner expects: adapt if it has learned
        nothing yet (the same learner as one configured for that layout: same seed, same
        stream), else refuse once, loudly, naming both layouts. True if it adapted."""
        got = tuple(msg.name)
        k = len(got) - len(feature_names(0))
        if k >= 0 and got == feature_names(k) and self.learned == 0 and not self._warm and self.last is None:
            self.get_logger().warning(f"the feature detector publishes {len(got)} features (K = {k} irrelevant); this "
                                      f"learner was configured for {len(self.names)}: nothing learned yet, adapting")
            self._build_learner(k)
            return True
        if got not in self._refused_layouts:
            self._refused_layouts.add(got)
            self.get_logger().error(
                f"the feature detector publishes {len(got)} features "
                f"({', '.join(got[:3])}, ... {got[-1] if got else ''}), "
                f"this learner has learned {self.learned} transitions over {len(self.names)} "
                f"({', '.join(self.names[:3])}, ... {self.names[-1]}): refusing them; start the learner with "
                f"n_irrelevant:={k} (and a fresh checkpoint) or the detector with n_irrelevant:={len(self.names) - 24}")
        return False

    @classmethod
    def parameters(cls) -> tuple[Param, ...]:
        """Every parameter of the node (declared by the constructor, listed by --help): the
        learner's of pv_gait.core.params, then the node's own. The robot side owns the
        postures and the feature detector the random features."""
        learning = tuple(Param(name, spec.default, spec.description, spec.low, spec.high, spec.choices)
                         for name, spec in parameter_specs().items() if name not in ("reset_every", "irrelevant_rate"))
        return learning + (
            Param("checkpoint", "", "Checkpoint file (.npz) to save to and resume from (its directory must exist); "
                  "empty: none."),
            Param("checkpoint_every", 1000, "Save the checkpoint every this many learned transitions (0: only at "
                  "shutdown).", 0, 10**9),
            Param("resume", False, "Start from the checkpoint if the file exists."),
            Param("learn", True, "Learn from every transition; false: act greedily on what was learned (a loaded "
                  "checkpoint), learning nothing, with the loop guard (pv_gait.core.loop_guard)."),
            Param("warm_start_bag", "", "Before acting, learn off-policy from every transition of this recorded bag "
                  "(bootstrapping on the recorded next action); empty: none."),
            Param("wait_for_readers", 0, "Readers of the commands (the robot, a recorder, a watcher) to wait for "
                  "before the first command, so that none misses the start; at most "
                  f"{cls.READERS_TIMEOUT:g} s, then a warning. The robot re-sends its step meanwhile.", 0, 100),
        )

    # -- persistence -----------------------------------------------------------------
    def _resume(self, path: Path) -> None:
        """Load the checkpoint, or set it aside and refuse to start."""
        try:
            learner, extra = load_checkpoint(path)
            kind = KINDS[type(learner)]
            if kind != self.algorithm or learner.n_features != len(self.names):
                raise CheckpointError(f"checkpoint {path}: holds a {kind} learner over {learner.n_features} features, "
                                      f"this node runs {self.algorithm} over {len(self.names)}")
        except CheckpointError as exc:
            aside = set_aside(path)
            raise CheckpointError(f"{exc}; moved aside to {aside}, not resuming") from None
        self.learner = learner
        self.learned = self.resumed_from = int(extra.get("learned", 0))
        self.get_logger().info(f"resumed from {path}: {self.learned} transitions learned before")

    def _warm_start(self, bag: Path) -> None:
        from pv_gait.core.offline import learn_from_recording
        from pv_gait.ros.bag.reading import load_run
        from pv_gait.ros.bag.rosbag import BagError

        try:
            transitions = load_run(bag).transitions_with_next_action()
        except (BagError, OSError) as exc:
            raise ValueError(f"warm_start_bag {bag}: {exc}") from None
        if transitions and len(transitions[0][0]) != len(self.names):
            raise ValueError(f"warm_start_bag {bag}: {len(transitions[0][0])} features, this learner has {len(self.names)}")
        learned = learn_from_recording(self.learner, transitions)
        self.get_logger().info(f"warm start: learned {learned} transitions from {bag}")

    def save(self) -> None:
        """Write the checkpoint (atomically) if one is configured."""
        if self.checkpoint is not None:
            save_checkpoint(self.learner, self.checkpoint,
                            {"learned": self.learned, "step": None if self.last is None else self.last.step})

    def closing_report(self) -> str:
        """Save the checkpoint; the closing line of the node (pv_gait.ros.node_support.run_node)."""
        self.save()
        last = "none" if self.last is None else str(self.last.step)
        return (f"stopped: last step {last}, {self.learned} transitions learned ({self.resumed_from} before resuming), "
                f"{sum(self.monitor.rejected.values())} inputs rejected")

    # -- message handlers: parse, validate, store ----------------------------------
    def _receive(self, topic: str, parse: Callable[[Any], tuple[int, Any]], add: Callable[[int, Any], None], msg: Any) -> None:
        """Parse one message of ``topic`` into the inbox with ``add(step, value)``, then try to act."""
        try:
            step, value = parse(msg)
        except contract.ContractError as exc:
            self.monitor.reject(topic, exc)
            return
        self._take(topic, step, value, add)

    def _take(self, topic: str, step: int, value: Any, add: Callable[[int, Any], None]) -> None:
        """A parsed message of ``step`` into the inbox with ``add(step, value)``, then try to act."""
        if self.last is not None and step < self.last.step:
            if not self._resynchronise(topic, step, value):
                self.monitor.reject(topic, "stale step")
                return
        held = self._held
        if step not in held:
            if len(held) >= self.WINDOW:  # bounded memory: the step farthest from the next one goes
                expected = self.last.step + 1 if self.last is not None else min(held)
                self._forget([max(held, key=lambda k: abs(k - expected))])
            held.add(step)
        add(step, value)
        self._advance(step)

    def _forget(self, steps: "list[int]") -> None:
        self.inbox.forget(steps)
        self._held.difference_update(steps)
        for k in steps:
            self._runs.pop(k, None)

    def _resynchronise(self, topic: str, step: int, value: Any) -> bool:
        """An older step than the last acted on: after RESYNC_AFTER re-sent reports of it by the
        robot followed, take the robot's numbering again (a new episode: nothing is learned
        across the jump). True if the message is to be taken."""
        if topic != contract.STABILITY or (self.run is not None and value.run != self.run):
            return False
        self._stale_reports += 1
        if self._stale_reports < self.RESYNC_AFTER:
            return False
        self.get_logger().warning(f"resynchronising: the robot (run {value.run or '-'}) is at step {step}, this "
                                  f"learner was at {self.last.step}; continuing from the robot's step as a new episode")
        self._forget(sorted(self._held))
        self.last, self._stale_reports = None, 0
        return True

    def _check_graph(self) -> None:
        """Warn (once) about a second robot, a replay or a second learner on this graph."""
        robots = self.count_publishers(contract.ODOMETRY)
        if robots > 1:
            warn_once(self, "robots", f"{robots} publishers of {contract.ODOMETRY}: a second robot or a replay on this "
                            f"graph (ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}); this learner follows run "
                            f"{self.run} and ignores the others' reports")
        learners = self.count_publishers(contract.LEG_COMMANDS)
        if learners > 1:
            warn_once(self, "learners", f"{learners} publishers of {contract.LEG_COMMANDS}: a second learner on this "
                            "graph; the robot executes the first command of each step, whoever sent it")

    def on_features(self, msg) -> None:
        try:
            step, values = contract.parse_features(msg, self.names)
        except contract.ContractError as exc:
            # another layout: adapted to if nothing was learned yet, then read with it
            if exc.category != "layout" or not self._other_layout(msg):
                self.monitor.reject(contract.FEATURES, exc)
                return
            self._receive(contract.FEATURES, lambda m: contract.parse_features(m, self.names), self.inbox.add_features,
                          msg)
            return
        self._take(contract.FEATURES, step, values, self.inbox.add_features)

    def on_odometry(self, msg) -> None:
        self._receive(contract.ODOMETRY, contract.parse_odometry, self.inbox.add_odometry, msg)

    def on_stability(self, msg) -> None:
        try:
            report = contract.parse_stability(msg)
        except contract.ContractError as exc:
            self.monitor.reject(contract.STABILITY, exc)
            return
        if report.vetoed and report.level == 0:
            warn_once(self, "veto level", f"the robot reports step {report.step} as vetoed with level OK: a veto is "
                            "WARN (docs/interfaces.md); the veto is taken (reward -50)")
        verdict = contract.run_verdict(self.run, report.run, time.monotonic() - self._last_acted, self.FOLLOW_TIMEOUT)
        if verdict == "foreign":
            warn_once(self, f"run {report.run}", f"reports of another run ({report.run or 'no run id'}, step "
                            f"{report.step}) while following run {self.run}: a replay or a second robot on this "
                            "graph? Ignored, never learned from")
            self.monitor.reject(contract.STABILITY, contract.ContractError(
                f"stability: run {report.run!r} is not the run followed ({self.run!r})", "foreign run"))
            return
        if verdict == "switch":
            self.get_logger().warning(f"run {self.run} silent for {self.FOLLOW_TIMEOUT} s: following run {report.run} "
                                      f"from step {report.step} as a new episode")
            self.run, self.last = report.run, None
            self._forget(sorted(self._held))

        def add(step: int, report: contract.Stability) -> None:
            self.inbox.add_stability(step, report.vetoed, report.episode_start)
            self._runs.setdefault(step, report.run)

        self._take(contract.STABILITY, report.step, report, add)

    # -- the control step ---------------------------------------------------------
    def _readers_missing(self) -> bool:
        """True while the first command should wait for readers still to match (``wait_for_readers``):
        with transient-local history a late reader would get only the newest part of the start."""
        if self._readers_wanted == 0 or self.learned or self.last is not None:
            return False
        matched = self.pub.get_subscription_count()
        if matched >= self._readers_wanted:
            self._readers_wanted = 0
            return False
        now = time.monotonic()
        if self._readers_deadline is None:
            self._readers_deadline = now + self.READERS_TIMEOUT
        if now < self._readers_deadline:
            return True
        self.get_logger().warning(f"{contract.LEG_COMMANDS} has {matched} of {self._readers_wanted} readers after "
                                  f"{self.READERS_TIMEOUT:g} s; commanding anyway")
        self._readers_wanted = 0
        return False

    def _deployed_policy(self) -> "GreedyPolicy | None":
        """With learning off, the learner's greedy policy with its loop guard (None while learning, and
        for a learner without a greedy action, which then acts as it always does)."""
        if self.learning or not hasattr(self.learner, "greedy"):
            return None
        if self._deployed is None or self._deployed.learner is not self.learner:  # a resumed or adapted learner
            self._deployed = GreedyPolicy(self.learner, watched=N_LEG_FEATURES)  # the posture (see evaluate)
        return self._deployed

    def _advance(self, step: int) -> None:
        inbox = self.inbox
        if not inbox.has(step) or self._readers_missing():
            return
        last = self.last
        if last is not None and step == last.step:
            # The robot published this step again: answer again, learn nothing.
            self._forget([step])
            self.pub.publish(last.msg)
            return
        self.monitor.accept()
        if self.run is None:
            self.run = self._runs.get(step, "")
        self._stale_reports, self._last_acted = 0, time.monotonic()
        features, odometry = inbox.features[step], inbox.odometry[step]
        moved = None if last is None or step != last.step + 1 else odometry - last.odometry
        if moved is not None and abs(moved) > contract.MAX_STEP_DISTANCE_M:
            warn_once(self, "odometry jump", f"the odometry moved {moved:+.3f} m from step {last.step} to {step}: no "
                      f"walking robot covers {contract.MAX_STEP_DISTANCE_M} m in one step; is it in metres "
                      "(docs/interfaces.md)? The rewards are wrong while it is not")
        deployed = self._deployed_policy()
        if last is not None and step == last.step + 1 and not inbox.episode_start[step]:
            r = reward_from_odometry(last.odometry, odometry, inbox.vetoed[step])
            if self.learning:
                self.learner.learn(last.features, last.action, r, features)
                self.learned += 1
                self.rewards.append(r)
                if self.checkpoint_every and self.learned % self.checkpoint_every == 0:
                    self.save()
            elif deployed is not None:
                deployed.learn(last.features, last.action, r, features)  # only its loop guard hears it
        elif deployed is not None:
            deployed.reset()  # a new episode (new posture) or a gap: the last situations are gone
        action = self.learner.act(features) if deployed is None else deployed.act(features)
        msg = contract.command_msg(step, action, None if last is None else last.msg, self.run)  # publish copies it
        self.last = Decision(step, features, odometry, action, msg)
        self._forget([k for k in self._held if k <= step])
        self.pub.publish(msg)


def main(args: "list[str] | None" = None) -> int:
    """Console script ``learner``."""
    return run_node(LearnerNode, args)


if __name__ == "__main__":
    sys.exit(main())
