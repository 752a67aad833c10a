"""What every pv_gait node shares: the main() pattern, parameters, input monitoring.

The main() pattern follows ros2/examples: init, spin, and on Ctrl-C / SIGTERM
(KeyboardInterrupt, ExternalShutdownException) destroy the node and shut the
context down. A node whose parameters are invalid exits with status 2 and one
clear line instead of a traceback.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pv_gait.ros import contract

N = TypeVar("N", bound=Node)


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

    Nothing rejected is ever acted on; the node keeps running.
    """

    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self.node = node
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, contract.DIAGNOSTICS_QOS)
        self._period = period_s
        self._last_report = 0.0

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
        status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.rejected.items())]
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [status]
        self._pub.publish(msg)


def run_node(factory: Callable[[], N], args: "list[str] | None" = None, on_exit: "Callable[[N], str] | None" = None) -> int:
    """init, build the node, spin until Ctrl-C / SIGTERM / shutdown, clean up. Returns an exit status.

    ``on_exit(node)`` returns a closing line, printed to stderr (the context
    may already be shut down by the signal, so the ROS logger is not used).
    """
    rclpy.init(args=args)
    node: "N | None" = None
    status = 0
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidParameterValueException, InvalidParameterTypeException, ParameterException, ValueError) as exc:
        print(f"error: invalid parameter: {exc}", file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            if on_exit is not None:
                print(f"[{node.get_name()}] {on_exit(node)}", file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return status
