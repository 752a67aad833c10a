"""Bare rclpy round trips between two processes: the yardstick of the ROS loop benchmark.

``python -m pv_gait.tools.pingpong`` runs the echo side; :func:`ping` runs the
measuring side in the calling process. Messages are std_msgs/UInt8MultiArray
of 30 bytes (the size of a feature vector), reliable QoS as in the contract.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from rclpy.node import Node
from std_msgs.msg import UInt8MultiArray

from pv_gait.ros.contract import STEP_QOS
from pv_gait.ros.node_support import EXECUTOR_ENV, run_node

PING, PONG = "/pv_gait_bench/ping", "/pv_gait_bench/pong"


class Echo(Node):
    """Publishes every ping back as a pong."""

    def __init__(self, **kwargs) -> None:
        super().__init__("pv_gait_pong", **kwargs)
        self.pub = self.create_publisher(UInt8MultiArray, PONG, STEP_QOS)
        self.create_subscription(UInt8MultiArray, PING, self.pub.publish, STEP_QOS)


def ping(round_trips: int, timeout: float = 60.0) -> np.ndarray:
    """Round-trip times (s) of ``round_trips`` pings to a running echo process."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = Node("pv_gait_ping")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    got: list[float] = []
    node.create_subscription(UInt8MultiArray, PONG, lambda m: got.append(time.perf_counter()), STEP_QOS)
    pub = node.create_publisher(UInt8MultiArray, PING, STEP_QOS)
    msg = UInt8MultiArray(data=bytes(30))
    deadline = time.monotonic() + timeout
    try:
        while pub.get_subscription_count() == 0 or node.count_publishers(PONG) == 0:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("the echo process did not show up")
        # Discovery may match one direction before the other: warm up until echoes return.
        while not got:
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() > deadline:
                raise RuntimeError("no echo came back")
        rtts = np.empty(round_trips)
        for k in range(round_trips):
            n, sent = len(got), time.perf_counter()
            pub.publish(msg)
            while len(got) == n:
                executor.spin_once(timeout_sec=1.0)
                if time.monotonic() > deadline:
                    raise RuntimeError("echo stopped answering")
            rtts[k] = got[-1] - sent
        return rtts
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()


def main(args: "list[str] | None" = None) -> int:
    """Echo side, ``python -m pv_gait.tools.pingpong``: rclpy's own executor unless
    $PV_GAIT_EXECUTOR says otherwise (the yardstick is bare rclpy)."""
    return run_node(Echo, args, executor=os.environ.get(EXECUTOR_ENV) or "rclpy")


if __name__ == "__main__":
    sys.exit(main())
