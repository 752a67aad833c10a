"""Argument types and option groups shared by the ``pv-gait`` commands.

Each type turns a bad value into argparse's one-line error (exit 2); the option
groups are argparse parent parsers, so a command that runs the node graph gets
the same options with the same meaning as every other such command.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable


def int_at_least(low: int, what: str, high: "int | None" = None) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (and <= ``high``), ``what`` naming it in the error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"expected {what}, got {value}")
        return value

    parse.__name__ = what.replace(" ", "_")
    return parse


#: An integer >= 1.
positive_int = int_at_least(1, "a positive integer")
#: An integer >= 0.
nonnegative_int = int_at_least(0, "a non-negative integer")
#: Steps of a run through the node graph: the robot node's max_steps range (1..10^12).
graph_steps = int_at_least(1, "a number of steps in 1..10^12", 10**12)


def positive_finite(name: str, noun: str, zero: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number > 0 (>= 0 with ``zero``; not nan, not inf); ``name`` and
    ``noun`` word the errors ("expected <name>, got ..." and "expected a positive, finite <noun>, got ...")."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {name}, got {text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
            sign = "non-negative" if zero else "positive"
            raise argparse.ArgumentTypeError(f"expected a {sign}, finite {noun}, got {text!r}")
        return value

    return parse


def unit_interval(text: str) -> float:
    """An argparse type: a probability, a number in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {text!r}")
    return value


#: A finite number > 0.
positive_number = positive_finite("a positive number", "number")
#: A finite number of seconds > 0.
positive_seconds = positive_finite("a number of seconds", "number of seconds")
#: A finite number of seconds >= 0.
nonnegative_seconds = positive_finite("a number of seconds", "number of seconds", zero=True)


def add_domain_id_argument(parser: argparse.ArgumentParser, what: str = "") -> None:
    """``--domain-id 0..101``, defaulting to $ROS_DOMAIN_ID (or 0)."""
    parser.add_argument("--domain-id", type=int, choices=range(0, 102), metavar="0..101",
                        default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0),
                        help=f"ROS_DOMAIN_ID{what} (default: $ROS_DOMAIN_ID or 0)")


def graph_run_options(command: str, stall_timeout: float, what: str = "") -> argparse.ArgumentParser:
    """The options of a command that runs the node graph (a parent parser): domain, stall
    timeout, restarts, log and bag directories, progress bar. ``what`` qualifies the help
    texts (e.g. " (with --ros)")."""
    p = argparse.ArgumentParser(add_help=False)
    add_domain_id_argument(p, what)
    p.add_argument("--stall-timeout", type=positive_seconds, default=stall_timeout,
                   help="give up after this many seconds without progress (default %(default)s)")
    p.add_argument("--heal-after", type=nonnegative_seconds, default=15.0,
                   help="stop and start every node and the watcher after this many seconds without progress while "
                        "every node is alive, and when the start hears no first step within 30 s, at most 3 times "
                        "in all (a frozen graph, docs/reliability.md); 0: never "
                        "(default %(default)s)")
    p.add_argument("--max-restarts", type=nonnegative_int, default=3, help="restarts allowed per node (default %(default)s)")
    p.add_argument("--log-dir", help=f"directory of the node logs (default .ros/{command}/<time>)")
    p.add_argument("--runs-dir", default="runs", help=f"where recorded bags go{what} (default runs/)")
    p.add_argument("--quiet", action="store_true", help=f"no progress bar{what}")
    return p
