"""The lean executor of the pv_gait nodes: the same callbacks as rclpy's executor, in-process, real DDS."""

from __future__ import annotations

import threading
import time

import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_harness import shared_context
from std_msgs.msg import Int32

from pv_gait.ros.contract import STEP_QOS
from pv_gait.ros.lean_executor import LeanExecutor
from pv_gait.ros.node_support import EXECUTOR_ENV, executor_kind, make_executor

pytestmark = pytest.mark.ros


def spin_until(executor, done, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, "timed out"
        executor.spin_once(timeout_sec=0.05)


@pytest.fixture
def lean():
    context = shared_context()
    executor = LeanExecutor(context=context)
    node = Node("lean_test", context=context)
    executor.add_node(node)
    yield executor, node
    executor.remove_node(node)
    node.destroy_node()
    executor.shutdown()


def test_every_message_reaches_its_callback_in_order_and_timers_fire(lean):
    executor, node = lean
    got, ticks = [], []
    node.create_subscription(Int32, "/lean_test/numbers", lambda m: got.append(m.data), STEP_QOS)
    pub = node.create_publisher(Int32, "/lean_test/numbers", STEP_QOS)
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    spin_until(executor, lambda: pub.get_subscription_count() == 1)
    for k in range(500):
        pub.publish(Int32(data=k))
    spin_until(executor, lambda: len(got) == 500)
    assert got == list(range(500))
    spin_until(executor, lambda: len(ticks) >= 5)


def test_entities_created_while_spinning_are_served(lean):
    """rclpy wakes the executor when a node gains an entity: the wait set is rebuilt."""
    executor, node = lean
    pub = node.create_publisher(Int32, "/lean_test/late", STEP_QOS)
    executor.spin_once(timeout_sec=0.01)  # built without the subscription
    got = []
    node.create_subscription(Int32, "/lean_test/late", lambda m: got.append(m.data), STEP_QOS)
    spin_until(executor, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=7))
    spin_until(executor, lambda: got == [7])


def test_services_answer_a_client_of_another_executor(lean):
    """The node's parameter services (used by ros2 param) answer through the lean executor."""
    executor, node = lean
    node.declare_parameter("answer", 42)
    context = shared_context()
    asker = Node("lean_test_client", context=context)
    other = SingleThreadedExecutor(context=context)
    other.add_node(asker)
    stop = threading.Event()
    server = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)])
    server.start()
    try:
        client = asker.create_client(GetParameters, "/lean_test/get_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(GetParameters.Request(names=["answer"]))
        other.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.result().values[0].integer_value == 42
    finally:
        stop.set()
        server.join()
        other.remove_node(asker)
        asker.destroy_node()
        other.shutdown()


def test_tasks_run_through_rclpys_path(lean):
    executor, _ = lean
    task = executor.create_task(lambda: 5)
    spin_until(executor, task.done)
    assert task.result() == 5


def test_the_executor_kind_comes_from_the_environment_and_bad_kinds_are_refused(monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    assert executor_kind() == "lean"
    monkeypatch.setenv(EXECUTOR_ENV, "rclpy")
    assert executor_kind() == "rclpy"
    executor = make_executor(context=shared_context())
    assert type(executor) is SingleThreadedExecutor
    executor.shutdown()
    executor = make_executor(context=shared_context(), kind="lean")
    assert isinstance(executor, LeanExecutor)
    executor.shutdown()
    monkeypatch.setenv(EXECUTOR_ENV, "events")
    with pytest.raises(ValueError, match="lean, rclpy"):
        executor_kind()
