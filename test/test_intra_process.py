"""Intra-process delivery in a container (pv_gait.ros.intra_process): order, safety, and the DDS side."""

from __future__ import annotations

import time

import pytest
from rclpy.node import Node
from ros_harness import shared_context
from std_msgs.msg import Int32

from pv_gait.ros import contract, intra_process
from pv_gait.ros.container import COMPONENTS, component
from pv_gait.ros.intra_process import LOOP_TOPICS, DeliveryError, IntraProcess
from pv_gait.ros.lean_executor import LeanExecutor
from pv_gait.ros.node_support import publisher, subscription

pytestmark = pytest.mark.ros


def test_deliveries_run_in_order_after_the_callback_that_published_them() -> None:
    """A reader that publishes does not run the next reader inside its publish (no recursion
    through the loop): its messages queue behind the ones already queued."""
    local = IntraProcess({contract.FEATURES, contract.LEG_COMMANDS})
    seen: list[tuple[str, int]] = []

    def on_features(msg: Int32) -> None:
        seen.append(("features", msg.data))
        local.publish(contract.LEG_COMMANDS, Int32(data=msg.data * 10))
        seen.append(("published", msg.data))

    local.subscribe(contract.FEATURES, on_features)
    local.subscribe(contract.FEATURES, lambda m: seen.append(("second reader", m.data)))
    local.subscribe(contract.LEG_COMMANDS, lambda m: seen.append(("commands", m.data)))
    local.publish(contract.FEATURES, Int32(data=1))
    local.publish(contract.FEATURES, Int32(data=2))
    assert local.pending and not seen
    local.run()
    assert seen == [("features", 1), ("published", 1), ("second reader", 1), ("features", 2), ("published", 2),
                    ("second reader", 2), ("commands", 10), ("commands", 20)]
    assert not local.pending and local.delivered == 6


def test_a_message_object_published_again_while_queued_is_refused() -> None:
    """The nodes re-use their message objects: one still queued must not be changed under its readers."""
    local = IntraProcess({contract.ODOMETRY})
    got = []
    local.subscribe(contract.ODOMETRY, got.append)
    msg = Int32(data=1)
    local.publish(contract.ODOMETRY, msg)
    with pytest.raises(DeliveryError, match="published again"):
        local.publish(contract.ODOMETRY, msg)
    local.run()
    local.publish(contract.ODOMETRY, msg)  # delivered meanwhile: it may go again
    local.run()
    assert got == [msg, msg]


def test_only_loop_topics_are_local() -> None:
    assert IntraProcess({contract.ODOMETRY, contract.MARKERS, contract.CLOCK}).topics == {contract.ODOMETRY}


def test_local_topics_reach_the_container_in_process_and_other_readers_through_dds() -> None:
    """Under intra-process delivery, a node's reader of a local topic is served from the queue
    by the lean executor, a monitor's reader (another process, a recorder) still through DDS,
    and the publisher's subscription count includes the local reader."""
    context = shared_context()
    local = IntraProcess({contract.FEATURES})
    executor = LeanExecutor(context=context, local=local)
    intra_process.activate(local)
    try:
        node = Node("intra_test", context=context)
        pub = publisher(node, contract.FEATURES)
        got, watched = [], []
        local_sub = subscription(node, contract.FEATURES, got.append)
        subscription(node, contract.FEATURES, watched.append, monitor=True)
    finally:
        intra_process.activate(None)
    executor.add_node(node)
    try:
        assert local_sub.topic_name == contract.FEATURES and len(list(node.subscriptions)) == 1  # the monitor's only
        deadline = time.monotonic() + 10
        while pub.get_subscription_count() < 2:  # the local reader and the monitor's DDS reader
            assert time.monotonic() < deadline
            executor.spin_once(timeout_sec=0.05)
        msgs = [contract.features_msg(k, ("a", "b"), [True, k % 2 == 1]) for k in range(5)]
        for msg in msgs:
            pub.publish(msg)
        executor.spin_once(timeout_sec=0)  # published outside a callback: the next spin delivers
        assert got == msgs  # the objects themselves, in order
        while len(watched) < 5:
            assert time.monotonic() < deadline
            executor.spin_once(timeout_sec=0.05)
        assert [contract.parse_features(m, ("a", "b"))[0] for m in watched] == list(range(5))
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()


def test_each_component_declares_the_loop_topics_it_publishes() -> None:
    """A container makes a topic local because a node's STEP_OUTPUTS names it: the declaration
    must be what the node really publishes, or its readers would wait for nothing."""
    context = shared_context()
    for name in COMPONENTS:
        if name in ("hexapod_mujoco", "recorder"):  # a subclass of hexapod_sim's node; publishes no loop topic
            continue
        node = component(name)(context=context)
        try:
            published = {p.topic_name for p in node.publishers} & LOOP_TOPICS
            assert published == set(getattr(type(node), "STEP_OUTPUTS", ())), name
        finally:
            node.destroy_node()
    assert component("hexapod_mujoco").STEP_OUTPUTS == component("hexapod_sim").STEP_OUTPUTS
    assert not hasattr(component("recorder"), "STEP_OUTPUTS")


def test_the_container_refuses_intra_process_delivery_on_rclpys_executor(monkeypatch, capsys) -> None:
    from pv_gait.ros.container import main

    monkeypatch.setenv("PV_GAIT_EXECUTOR", "rclpy")
    assert main(["hexapod_sim", "feature_detector"]) == 2
    assert "intra-process delivery needs the lean executor" in capsys.readouterr().err


@pytest.mark.parametrize("intra", [True, False], ids=["intra-process", "dds"])
def test_the_container_holds_the_learner_until_a_watcher_matched_the_odometry_and_the_stability_reports(
        intra: bool) -> None:
    """A watcher matches each topic on its own: one that had the odometry but not yet the
    stability reports missed the first steps' vetoes (a CI run, 84 of 500). The readers of the
    container's own nodes (the feature detector's of the stability reports, local or DDS) are no
    watcher."""
    from pv_gait.ros.container import readers_outside, unwatched

    context = shared_context()
    local = IntraProcess({contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY, contract.FEATURES})
    executor = LeanExecutor(context=context, local=local if intra else None)
    intra_process.activate(local if intra else None)
    try:
        nodes = [component("hexapod_sim")(context=context), component("feature_detector")(context=context)]
    finally:
        intra_process.activate(None)
    robot, watcher = nodes[0], Node("watcher_test", context=context)
    for node in (*nodes, watcher):
        executor.add_node(node)

    def spin_until(done) -> None:
        deadline = time.monotonic() + 10
        while not done():
            assert time.monotonic() < deadline
            executor.spin_once(timeout_sec=0.05)

    try:
        intra_process.activate(local if intra else None)  # as while the container builds its nodes
        # The feature detector reads the stability reports: matched, but not outside.
        spin_until(lambda: robot.pub_stability.get_subscription_count() >= 1)
        assert readers_outside(nodes, robot.pub_stability, contract.STABILITY) == 0
        assert unwatched(nodes, robot, 1) == [contract.ODOMETRY, contract.STABILITY]
        subscription(watcher, contract.ODOMETRY, lambda _msg: None, monitor=True)
        spin_until(lambda: readers_outside(nodes, robot.pub_odom, contract.ODOMETRY) == 1)
        assert unwatched(nodes, robot, 1) == [contract.STABILITY]  # the old wait would have let the learner go
        subscription(watcher, contract.STABILITY, lambda _msg: None, monitor=True)
        spin_until(lambda: not unwatched(nodes, robot, 1))
        assert unwatched(nodes, robot, 2) == [contract.ODOMETRY, contract.STABILITY]
    finally:
        intra_process.activate(None)
        for node in (*nodes, watcher):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
