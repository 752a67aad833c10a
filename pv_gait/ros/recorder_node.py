"""``recorder`` node: every topic of the contract into a rosbag2-compatible MCAP bag.

Subscribes to each topic of pv_gait.ros.contract (and /clock) with a *raw*
subscription and writes the serialized bytes as received, stamped with the
receive time, through pv_gait.ros.bag.rosbag.BagWriter. The offered QoS of each
topic comes from discovery (the publishers' profiles), as rosbag2 does.

Once it has received the robot's first joint states, odometry and stability
report and the feature detector's first features (both re-publish step 0
until the learner answers) it publishes a status ``recorder: recording`` on
/diagnostics (and then every second with the counts), which ``pv-gait
bringup`` waits for before it starts the learner; the learner's commands are
offered transient local, so those published before the recorder matched the
learner are delivered too. No step is missed. On Ctrl-C / SIGTERM the
bag is finalised (summary, index, metadata.yaml); after a SIGKILL,
``pv-gait bag recover`` gets back every complete chunk.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from pv_gait.ros import contract
from pv_gait.ros.bag.rosbag import BagWriter, now_ns, qos_profiles_yaml
from pv_gait.ros.node_support import Param, check_new_directory, declare_all, publisher, run_node, subscription

RECORDER_STATUS = "recorder: recording"
_NEEDED = (contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY, contract.FEATURES)


def type_name(msg_class: type) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    return f"{msg_class.__module__.split('.')[0]}/msg/{msg_class.__name__}"


def _qos_dict(profile: Any) -> dict:
    # One table per policy: the policy enums are IntEnums whose values overlap.
    history = {HistoryPolicy.KEEP_LAST: "keep_last", HistoryPolicy.KEEP_ALL: "keep_all"}
    reliability = {ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT: "best_effort"}
    durability = {DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.TRANSIENT_LOCAL: "transient_local"}
    return {"history": history.get(profile.history, "keep_last"), "depth": int(profile.depth),
            "reliability": reliability.get(profile.reliability, "reliable"),
            "durability": durability.get(profile.durability, "volatile")}


class RecorderNode(Node):
    """Records the contract topics to a bag."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("recorder", **node_kwargs)
        output, chunk = declare_all(self, self.parameters()).values()
        if not output:  # the default: a new bag under runs/ (the one directory made on the way)
            output = str(Path("runs") / time.strftime("%Y%m%d-%H%M%S"))
            Path("runs").mkdir(exist_ok=True)
        self.output = check_new_directory(output, "output")
        self.writer = BagWriter(self.output, chunk_size=chunk)
        self.status_pub = publisher(self, contract.DIAGNOSTICS)
        self.seen: dict[str, int] = {}
        for topic, msg_type in contract.TOPIC_TYPES.items():
            subscription(self, topic, self._callback(topic, msg_type), monitor=True, raw=True)
        self.create_timer(1.0, self.publish_status)
        self.get_logger().info(f"recorder ready: {len(contract.TOPIC_TYPES)} topics into {self.output}")

    @classmethod
    def parameters(cls) -> tuple[Param, ...]:
        """Every parameter of the node (declared by the constructor, listed by --help)."""
        return (Param("output", "", "Bag directory to create (its parent must exist); empty: runs/<date-time>."),
                Param("chunk_size", 65536, "Bytes per MCAP chunk (what a crash can lose at most).", 1024, 1 << 30))

    def _callback(self, topic: str, msg_type: type):
        def on_message(data: bytes) -> None:
            received = now_ns()
            if topic not in self.writer.topics:
                offered = [_qos_dict(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
                self.writer.add_topic(topic, type_name(msg_type), qos_profiles_yaml(offered or [_qos_dict(contract.TOPIC_QOS[topic])]))
            self.writer.write(topic, data, received)
            first = topic not in self.seen
            self.seen[topic] = self.seen.get(topic, 0) + 1
            if first and all(t in self.seen for t in _NEEDED):
                self.publish_status()
        return on_message

    @property
    def ready(self) -> bool:
        """True once the per-step topics of the robot and the feature detector are being recorded."""
        return all(t in self.seen for t in _NEEDED)

    def closing_report(self) -> str:
        """Finalise the bag; the closing line of the node (pv_gait.ros.node_support.run_node)."""
        path = self.writer.close()
        counts = ", ".join(f"{t} {n}" for t, n in sorted(self.seen.items()))
        return f"bag finalised: {path} ({sum(self.seen.values())} messages: {counts})"

    def publish_status(self) -> None:
        """/diagnostics status of the recording (OK once ready)."""
        status = DiagnosticStatus(name=RECORDER_STATUS if self.ready else "recorder: waiting", hardware_id="pv_gait",
                                  level=DiagnosticStatus.OK if self.ready else DiagnosticStatus.WARN,
                                  message=str(self.output))
        status.values = [KeyValue(key=t, value=str(n)) for t, n in sorted(self.seen.items())]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


def main(args: "list[str] | None" = None) -> int:
    """Console script ``recorder``."""
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
