"""``feature_detector`` node: leg states in, the paper's binary features out.

Subscribes to the robot's joint states and publishes, with the same step
stamp, the 24 features (+ K irrelevant random ones) computed by
pv_gait.core.features. A re-published step gets the features already computed for
it (the random ones are not drawn again), so re-sends never change what the
learner sees.
"""

from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node

from pv_gait.core.features import FeatureDetector
from pv_gait.core.seeding import spawn_rngs
from pv_gait.ros import contract
from pv_gait.ros.node_support import InputMonitor, Param, declare_all, publisher, run_node, subscription, warn_once


class FeatureDetectorNode(Node):
    """Binary feature detectors over the robot's measured leg states."""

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
        self.pub = publisher(self, contract.FEATURES)
        subscription(self, contract.JOINT_STATES, self.on_joint_states, losses=self.monitor)
        self.monitor.expect([contract.JOINT_STATES])
        self.get_logger().info(f"feature_detector ready: {self.detector.n_features} features (K = {k})")

    @classmethod
    def parameters(cls) -> tuple[Param, ...]:
        """Every parameter of the node (declared by the constructor, listed by --help)."""
        return (Param("seed", 0, "Seed of the irrelevant features (same stream as the in-process runs).", 0, 2**31 - 1),
                Param("n_irrelevant", 0, "Number K of irrelevant random features appended to the 24.", 0, 100000),
                Param("irrelevant_rate", 0.5, "Probability that an irrelevant feature is active.", 0.0, 1.0))

    def on_joint_states(self, msg) -> None:
        """Publish the features of the step these joint states belong to."""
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
        self.monitor.accept()
        self._airborne = self._airborne + 1 if legs.in_air.all() else 0
        if self._airborne == self.AIRBORNE_STEPS:
            warn_once(self, "airborne", f"no foot has carried {contract.CONTACT_THRESHOLD} N for {self.AIRBORNE_STEPS} "
                      "steps: every leg reads as On_the_air. Are the foot forces (effort of the *_beta joints) in "
                      "newtons (docs/interfaces.md)?")
        values = self.detector.detect(legs.in_air, legs.alpha)  # Advanced(x) iff alpha > 0
        self._last_msg = contract.features_msg(legs.step, self.detector.names, values, out=self._last_msg)
        self.last_step = legs.step
        self.pub.publish(self._last_msg)


def main(args: "list[str] | None" = None) -> int:
    """Console script ``feature_detector``."""
    return run_node(FeatureDetectorNode, args)


if __name__ == "__main__":
    sys.exit(main())
