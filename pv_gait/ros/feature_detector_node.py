"""``feature_detector`` node: leg states in, the paper's binary features out.

Subscribes to the robot's joint states and stability reports and publishes, with
the same step stamp, the 24 features (+ K irrelevant random ones) computed by
pv_gait.core.features, once it has both the joint states of a step and the report
of that step by the robot's run it follows (docs/interfaces.md, "Run identity"): the
steps of another run (a replay onto the live names, a second robot) get no features
and draw no random ones. A re-published step gets the features already computed for
it (the random ones are not drawn again), so re-sends never change what the learner
sees. After three re-sent reports of an older step of its run (the robot counts
again) it resynchronises, as the learner does.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rclpy.node import Node

from pv_gait.core.features import FeatureDetector
from pv_gait.core.seeding import spawn_rngs
from pv_gait.ros import contract
from pv_gait.ros.node_support import InputMonitor, Param, declare_all, publisher, run_node, subscription, warn_once


class FeatureDetectorNode(Node):
    """Binary feature detectors over the robot's measured leg states."""

    #: The loop topics it publishes (a container delivers them in process, pv_gait.ros.intra_process).
    STEP_OUTPUTS = (contract.FEATURES,)

    #: Steps with every foot in the air after which the node warns: a robot stands on its feet.
    AIRBORNE_STEPS = 20

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("feature_detector", **node_kwargs)
        seed, k, rate = declare_all(self, self.parameters()).values()
        self.detector = FeatureDetector(spawn_rngs(seed)["features"], k, rate)
        self.monitor = InputMonitor(self)
        self.last_step = -1
        self._last_msg = None
        self._airborne = 0  # consecutive steps with no foot carrying CONTACT_THRESHOLD
        self.run: "str | None" = None  # the robot's run followed
        self._run_seen = 0.0  # time.monotonic() of its latest report
        self._legs: dict[int, contract.LegStates] = {}  # joint states of steps not published yet
        self._reported: set[int] = set()  # steps reported by the run followed, not published yet
        self._stale_reports = 0
        self.pub = publisher(self, contract.FEATURES)
        subscription(self, contract.JOINT_STATES, self.on_joint_states, losses=self.monitor)
        subscription(self, contract.STABILITY, self.on_stability, losses=self.monitor)
        self.monitor.expect([contract.JOINT_STATES])
        self.get_logger().info(f"feature_detector ready: {self.detector.n_features} features (K = {k})")

    @classmethod
    def parameters(cls) -> tuple[Param, ...]:
        """Every parameter of the node (declared by the constructor, listed by --help)."""
        return (Param("seed", 0, "Seed of the irrelevant features (same stream as the in-process runs).", 0, 2**31 - 1),
                Param("n_irrelevant", 0, "Number K of irrelevant random features appended to the 24.", 0, 100000),
                Param("irrelevant_rate", 0.5, "Probability that an irrelevant feature is active.", 0.0, 1.0))

    #: Steps held while waiting for their other half (joint states or report).
    WINDOW = 64
    #: As the learner's (pv_gait.ros.learner_node.LearnerNode).
    RESYNC_AFTER, FOLLOW_TIMEOUT = 3, 2.0

    def on_joint_states(self, msg) -> None:
        """Keep the joint states of a step; publish its features once the robot reported it."""
        try:
            legs = contract.parse_joint_states(msg)
        except contract.ContractError as exc:
            self.monitor.reject(contract.JOINT_STATES, exc)
            return
        if legs.step == self.last_step and self._last_msg is not None:
            self.pub.publish(self._last_msg)  # a re-send: same features, no new draws
            return
        if legs.step < self.last_step:
            self.monitor.reject(contract.JOINT_STATES, "stale step")
            return
        self._airborne = self._airborne + 1 if legs.in_air.all() else 0
        if self._airborne == self.AIRBORNE_STEPS:
            warn_once(self, "airborne", f"no foot has carried {contract.CONTACT_THRESHOLD} N for {self.AIRBORNE_STEPS} "
                      "steps: every leg reads as On_the_air. Are the foot forces (effort of the *_beta joints) in "
                      "newtons (docs/interfaces.md)?")
        if legs.step not in self._legs and len(self._legs) >= self.WINDOW:
            self._legs.pop(max(self._legs, key=lambda k: abs(k - self.last_step - 1)))
        self._legs[legs.step] = legs
        self._publish(legs.step)

    def on_stability(self, msg) -> None:
        """The robot's report of a step: the step is its run's (the learner counts bad reports)."""
        try:
            report = contract.parse_stability(msg)
        except contract.ContractError:
            return
        now = time.monotonic()
        verdict = contract.run_verdict(self.run, report.run, now - self._run_seen, self.FOLLOW_TIMEOUT)
        if verdict == "foreign":
            warn_once(self, f"run {report.run}", f"reports of another run ({report.run or 'no run id'}) while "
                      f"following run {self.run}: its joint states get no features")
            return
        if verdict == "switch":
            self.get_logger().warning(f"run {self.run} silent for {self.FOLLOW_TIMEOUT} s: following run {report.run}")
            self._restart_numbering()
        self.run, self._run_seen = report.run, now
        if report.step < self.last_step:
            self._stale_reports += 1
            if self._stale_reports < self.RESYNC_AFTER:
                return
            self.get_logger().warning(f"resynchronising: the robot is at step {report.step}, this node was at "
                                      f"{self.last_step}")
            self._restart_numbering()
        self._reported.add(report.step)
        if len(self._reported) > self.WINDOW:
            self._reported.discard(min(self._reported))
        self._publish(report.step)

    def _restart_numbering(self) -> None:
        self.last_step, self._last_msg, self._stale_reports = -1, None, 0
        self._legs.clear()
        self._reported.clear()

    def _publish(self, step: int) -> None:
        """The features of ``step``, once its joint states and its report are both in."""
        if step not in self._legs or step not in self._reported or step <= self.last_step:
            return
        legs = self._legs.pop(step)
        self.monitor.accept()
        values = self.detector.detect(legs.in_air, legs.alpha)  # Advanced(x) iff alpha > 0
        self._last_msg = contract.features_msg(legs.step, self.detector.names, values, out=self._last_msg)
        self.last_step, self._stale_reports = legs.step, 0
        self._legs = {k: v for k, v in self._legs.items() if k > step}
        self._reported = {k for k in self._reported if k > step}
        self.pub.publish(self._last_msg)


def main(args: "list[str] | None" = None) -> int:
    """Console script ``feature_detector``."""
    return run_node(FeatureDetectorNode, args)


if __name__ == "__main__":
    sys.exit(main())
