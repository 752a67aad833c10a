"""A small harness for ROS tests: a private context, one executor, a probe node that records topics."""

from __future__ import annotations

import atexit
import time
from collections import defaultdict
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from pv_gait.ros import contract
from pv_gait.ros.node_support import subscription

_CONTEXT: "Context | None" = None


def shared_context() -> Context:
    """One rclpy context (one DDS participant) for the whole test session.

    Creating and destroying a participant per test made later participants of
    this process occasionally never match the node processes (seen 2 runs in
    4); one long-lived participant avoids that.
    """
    global _CONTEXT
    if _CONTEXT is None:
        _CONTEXT = Context()
        rclpy.init(context=_CONTEXT)
        atexit.register(rclpy.try_shutdown, context=_CONTEXT)
    return _CONTEXT


class RosHarness:
    """Nodes under test and a probe node spun by one executor in this process (real DDS traffic)."""

    def __init__(self) -> None:
        self.context = shared_context()
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = Node("test_probe", context=self.context)
        self.executor.add_node(self.probe)
        self.nodes: list[Node] = [self.probe]
        self.received: dict[str, list] = defaultdict(list)
        self._pubs: dict[str, object] = {}

    def add(self, factory: Callable[..., Node], **kwargs) -> Node:
        node = factory(context=self.context, **kwargs)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def record(self, topic: str) -> list:
        subscription(self.probe, topic, self.received[topic].append, monitor=True)
        return self.received[topic]

    def publish(self, topic: str, msg) -> None:
        if topic not in self._pubs:
            self._pubs[topic] = self.probe.create_publisher(contract.TOPIC_TYPES[topic], topic, contract.TOPIC_QOS[topic])
            self.wait_for_subscribers(topic)
        self._pubs[topic].publish(msg)

    def wait_for_subscribers(self, topic: str, timeout: float = 10.0) -> None:
        pub = self._pubs[topic]
        self.spin_until(lambda: pub.get_subscription_count() > 0, timeout, f"nobody subscribed to {topic}")

    def spin_until(self, condition: Callable[[], bool], timeout: float = 10.0, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
