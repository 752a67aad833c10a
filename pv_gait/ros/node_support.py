"""What every pv_gait node shares: the main() pattern, parameters, input monitoring.

The main() pattern follows ros2/examples: init, spin, and on Ctrl-C / SIGTERM
(KeyboardInterrupt, ExternalShutdownException) destroy the node and shut the
context down. A node whose parameters are invalid exits with status 2 and one
clear line instead of a traceback.
"""

from __future__ import annotations

import os
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from pv_gait.core.seeding import spawn_rngs
from pv_gait.ros import contract

def rng_streams(seed: int) -> dict[str, np.random.Generator]:
    """The run's seeded random streams (``pv_gait.core.seeding``): a node draws from the stream
    of its part (robot, features, learner) exactly what the in-process run draws."""
    return spawn_rngs(seed)


def publisher(node: Node, topic: str):
    """A publisher of a contract topic, with the contract's type and QoS."""
    return node.create_publisher(contract.TOPIC_TYPES[topic], topic, contract.TOPIC_QOS[topic])


def subscription(node: Node, topic: str, callback: Callable[[Any], None], monitor: bool = False, raw: bool = False):
    """A subscription to a contract topic, with the contract's type and reader QoS
    (``monitor``: for watchers of a whole run, see contract.reader_qos; ``raw``: the
    callback gets the serialized bytes)."""
    return node.create_subscription(contract.TOPIC_TYPES[topic], topic, callback, contract.reader_qos(topic, monitor),
                                    raw=raw)


def declare(node: Node, name: str, default: Any, description: str,
            low: "float | int | None" = None, high: "float | int | None" = None,
            choices: "tuple[str, ...] | None" = None) -> Any:
    """Declare a parameter with a description and range; return its value.

    Out-of-range values (from --params-file or -p) are refused by rclpy itself
    because the range is part of the descriptor.
    """
    descriptor = ParameterDescriptor(description=description + (f" One of: {', '.join(choices)}." if choices else ""))
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    value = node.declare_parameter(name, default, descriptor).value
    if choices is not None and value not in choices:
        raise InvalidParameterValueException(name, value, f"must be one of {choices}")
    return value


class InputMonitor:
    """Counts rejected inputs by reason, warns (throttled) and publishes a diagnostic status.

    Nothing rejected is ever acted on; the node keeps running. The status is
    also published every ``period_s`` (1 Hz, as diagnostic_updater does), so
    a monitor always sees the current counts.
    """

    def __init__(self, node: Node, period_s: float = 1.0,
                 extra: "Callable[[], dict[str, object]] | None" = None) -> None:
        self.node = node
        self._extra = extra  # more key/values for the status (e.g. the learner's progress)
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self._pub = publisher(node, contract.DIAGNOSTICS)
        self._period = period_s
        self._last_report = 0.0
        node.create_timer(period_s, self.publish)

    def accept(self) -> None:
        """Count one valid input."""
        self.accepted += 1

    def reject(self, topic: str, reason: str) -> None:
        """Count, warn about and report one invalid input."""
        key = f"{topic}: {reason}"
        self.rejected[key] += 1
        now = time.monotonic()
        if now - self._last_report >= self._period:
            self._last_report = now
            self.node.get_logger().warning(f"rejected input on {key} ({sum(self.rejected.values())} rejected so far)")
            self.publish()

    def publish(self) -> None:
        """Publish the counts as a diagnostic status of this node."""
        status = DiagnosticStatus()
        status.name = f"{self.node.get_name()}: inputs"
        status.hardware_id = "pv_gait"
        total = sum(self.rejected.values())
        status.level = DiagnosticStatus.WARN if total else DiagnosticStatus.OK
        status.message = f"{total} rejected, {self.accepted} accepted"
        status.values = [KeyValue(key="rejected", value=str(total)), KeyValue(key="accepted", value=str(self.accepted))]
        if self._extra is not None:
            status.values += [KeyValue(key=k, value=str(v)) for k, v in self._extra().items()]
        status.values += [KeyValue(key=k, value=str(v)) for k, v in sorted(self.rejected.items())]
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [status]
        self._pub.publish(msg)


#: Environment variable choosing the executor of the pv_gait nodes: ``lean`` or ``rclpy``.
EXECUTOR_ENV = "PV_GAIT_EXECUTOR"
EXECUTORS = ("lean", "rclpy")


def executor_kind(kind: "str | None" = None) -> str:
    """``kind``, or $PV_GAIT_EXECUTOR, or ``lean``; ValueError for anything else."""
    kind = kind or os.environ.get(EXECUTOR_ENV) or "lean"
    if kind not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={kind!r}: must be one of {', '.join(EXECUTORS)}")
    return kind


def make_executor(context=None, kind: "str | None" = None) -> Executor:
    """The executor of the pv_gait nodes: ``lean`` (default, pv_gait.ros.lean_executor) or
    ``rclpy`` (rclpy's SingleThreadedExecutor); ``kind`` None reads $PV_GAIT_EXECUTOR.

    (rclpy.experimental.EventsExecutor of these Jazzy wheels was tried: the
    lockstep graph made no progress and the nodes ignored SIGINT, so it is
    not offered.)
    """
    if executor_kind(kind) == "rclpy":
        return SingleThreadedExecutor(context=context)
    from pv_gait.ros.lean_executor import LeanExecutor

    return LeanExecutor(context=context)


def node_help(factory: Callable[..., Node]) -> str:
    """Usage text of a node executable: its module docstring and how to pass parameters."""
    doc = (sys.modules[factory.__module__].__doc__ or "").strip()
    name = getattr(factory, "NODE_NAME", None) or factory.__module__.rsplit(".", 1)[-1].removesuffix("_node")
    return (f"usage: {name} [--ros-args [--params-file FILE] [-p NAME:=VALUE ...]]\n\n{doc}\n\n"
            "Parameters (names, ranges, defaults): docs/interfaces.md, or the parameter descriptors of the\n"
            "running node. Parameter files for the paper's experiments: config/paper.yaml, config/irrelevant_features.yaml.")


def run_node(factory: Callable[[], Node], args: "list[str] | None" = None, executor: "str | None" = None) -> int:
    """init, build the node, spin until Ctrl-C / SIGTERM / shutdown, clean up. Returns an exit status.

    A node with a ``closing_report()`` method finishes its work there (the learner saves
    its checkpoint, the recorder finalises its bag) and returns a closing line, printed
    to stderr (the context may already be shut down by the signal, so the ROS logger is
    not used). ``executor``: the kind of make_executor (None: $PV_GAIT_EXECUTOR, else lean).
    """
    argv = sys.argv[1:] if args is None else list(args)
    own = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    if "-h" in own or "--help" in own:
        print(node_help(factory))
        return 0
    return run_nodes([factory], args, executor)


def run_nodes(factories: "list[Callable[[], Node]]", args: "list[str] | None" = None, executor: "str | None" = None,
              before: "Callable[[int, list[Node], Executor], None] | None" = None) -> int:
    """run_node for several nodes in one process and one executor (the composition of
    pv_gait.ros.container). ``before(k, nodes, executor)`` runs before the k-th node is
    built (the container waits there for the monitors to match); the nodes stop in
    reverse order."""
    try:
        kind = executor_kind(executor)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=args)
    nodes: list[Node] = []
    spinner = make_executor(kind=kind)
    status = 0
    try:
        for k, factory in enumerate(factories):
            if before is not None:
                before(k, nodes, spinner)
            nodes.append(factory())
            spinner.add_node(nodes[-1])
        spinner.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidParameterValueException, InvalidParameterTypeException, ParameterException) as exc:
        print(f"error: invalid parameter: {exc}", file=sys.stderr)
        status = 2
    except ValueError as exc:  # bad parameter combinations, refused checkpoints
        print(f"error: {exc}", file=sys.stderr)
        status = 2
    finally:
        for node in reversed(nodes):
            report = getattr(node, "closing_report", None)
            if report is not None:
                print(f"[{node.get_name()}] {report()}", file=sys.stderr, flush=True)
            spinner.remove_node(node)
            node.destroy_node()
        spinner.shutdown()
        rclpy.try_shutdown()
    return status
