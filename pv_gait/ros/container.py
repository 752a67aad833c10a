"""``pv_gait_container``: several pv_gait nodes in one process (ROS 2 composition).

    pv_gait_container hexapod_sim feature_detector learner [--wait-for-subscribers N] \\
        --ros-args --params-file config/paper.yaml -p seed:=3 -p hexapod_sim:max_steps:=5000

runs the named nodes in one process, one context and one executor, as
``rclcpp_components``' component container does for C++ nodes. The nodes, topics,
QoS, parameters and semantics are exactly those of the separate processes. The
loop topics the container's nodes publish go to its other nodes in process
(pv_gait.ros.intra_process, as rclcpp's intra-process communication: the message
object itself, no serialisation, no take) and to DDS for every other process, so
monitors in other processes (a recorder, a watcher, a viewer) see the same
traffic; ``--no-intra-process`` sends everything through DDS (Fast DDS then
delivers between the readers and writers of one process without a transport). No
step waits for another process to be scheduled.

``-p name:=value`` applies to every node of the container, ``-p node:name:=value``
to one node (rcl's node-specific rule); a parameter file may have a section per
node. ``--wait-for-subscribers N``: the learner (which sets the lockstep loop
going) is built only once the robot's odometry and its stability reports each
have N subscribers outside the container, so monitors started beside the
container miss no step, as ``pv-gait bringup`` ensures for separate processes by
starting the learner last.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from typing import Any, Callable

from rclpy.executors import Executor
from rclpy.node import Node

from pv_gait.ros import contract, intra_process
from pv_gait.ros.node_support import run_nodes

#: The nodes a container can hold: name -> "module:Class".
COMPONENTS = {
    "hexapod_sim": "hexapod_sim.sim_node:HexapodSimNode",
    "hexapod_mujoco": "hexapod_sim.mujoco_node:HexapodMujocoNode",
    "feature_detector": "pv_gait.ros.feature_detector_node:FeatureDetectorNode",
    "learner": "pv_gait.ros.learner_node:LearnerNode",
    "recorder": "pv_gait.ros.recorder_node:RecorderNode",
}


def component(name: str) -> Callable[[], Node]:
    """The node class of a component name."""
    module, cls = COMPONENTS[name].split(":")
    return getattr(importlib.import_module(module), cls)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pv_gait_container", description=__doc__.split("\n\n")[0],
                                epilog="Everything after --ros-args goes to rcl (parameters, remapping).")
    p.add_argument("nodes", nargs="+", choices=sorted(COMPONENTS), help="nodes to run, built in this order")
    p.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="build the learner only once the robot's odometry has N subscribers (default 0)")
    p.add_argument("--wait-timeout", type=float, default=30.0, metavar="S",
                   help="seconds to wait for them before building the learner anyway (default 30)")
    p.add_argument("--no-intra-process", dest="intra_process", action="store_false",
                   help="deliver between the container's nodes through DDS too (default: in process, "
                        "as rclcpp's intra-process communication; other processes see the same traffic)")
    return p


#: The robot's outputs a run's watcher logs from the first step, and their publishers. Each
#: topic's readers match on their own: a watcher that had matched the odometry but not yet the
#: stability reports missed the first steps' vetoes (84 of 500 in a CI run).
WATCHED_OUTPUTS = ((contract.ODOMETRY, "pub_odom"), (contract.STABILITY, "pub_stability"))


def readers_outside(nodes: list[Node], publisher: Any, topic: str) -> int:
    """Readers matched to ``publisher`` (of ``topic``) that are not ``nodes`` of this process:
    its count less the local readers (intra-process delivery) and the nodes' own DDS readers
    (those of ``--no-intra-process``, counted whether or not they matched yet)."""
    inside = sum(s.topic_name == topic for n in nodes for s in n.subscriptions)
    local = intra_process.active()
    if local is not None and topic in local.topics:
        inside += len(local.readers[topic])
    return publisher.get_subscription_count() - inside


def unwatched(nodes: list[Node], robot: Node, count: int) -> list[str]:
    """The watched outputs of ``robot`` with fewer than ``count`` readers outside ``nodes``."""
    return [topic for topic, attr in WATCHED_OUTPUTS
            if hasattr(robot, attr) and readers_outside(nodes, getattr(robot, attr), topic) < count]


def wait_for_monitors(names: list[str], count: int, timeout: float) -> Callable[[int, list[Node], Executor], None]:
    """The ``before`` hook of run_nodes for the nodes ``names``: hold the learner back until
    ``count`` readers outside the container matched each of the robot's watched outputs (or
    ``timeout`` s passed, with a warning)."""

    def before(k: int, nodes: list[Node], executor: Executor) -> None:
        robot = next((n for n in nodes if hasattr(n, "pub_odom")), None)
        if count <= 0 or names[k] != "learner" or robot is None:
            return
        deadline = time.monotonic() + timeout
        while unwatched(nodes, robot, count) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        missing = unwatched(nodes, robot, count)
        if missing:
            robot.get_logger().warning(f"{', '.join(missing)} lack {count} subscribers outside the container after "
                                       f"{timeout} s; starting the learner anyway")

    return before


def main(args: "list[str] | None" = None) -> int:
    """Console script ``pv_gait_container``."""
    argv = sys.argv[1:] if args is None else list(args)
    own = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    try:
        options = _parser().parse_args(own)
    except SystemExit as exc:
        return int(exc.code or 0)
    if len(set(options.nodes)) != len(options.nodes):
        print("error: a node can be in a container once", file=sys.stderr)
        return 2
    before = wait_for_monitors(options.nodes, options.wait_for_subscribers, options.wait_timeout)
    return run_nodes([component(n) for n in options.nodes], args, before=before, intra=options.intra_process)


if __name__ == "__main__":
    sys.exit(main())
