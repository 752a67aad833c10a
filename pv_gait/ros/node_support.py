"""What every pv_gait node shares: the main() pattern, parameters, input monitoring.

The main() pattern follows ros2/examples: init, spin, and on Ctrl-C / SIGTERM
(KeyboardInterrupt, ExternalShutdownException) destroy the node and shut the
context down. A node whose parameters are invalid exits with status 2 and one
clear line instead of a traceback.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from pv_gait.core.seeding import spawn_rngs
from pv_gait.ros import contract, intra_process

def rng_streams(seed: int) -> dict[str, np.random.Generator]:
    """The run's seeded random streams (``pv_gait.core.seeding``): a node draws from the stream
    of its part (robot, features, learner) exactly what the in-process run draws."""
    return spawn_rngs(seed)


def publisher(node: Node, topic: str):
    """A publisher of a contract topic, with the contract's type and QoS (in a container with
    intra-process delivery, it also hands each message to the container's readers of the topic)."""
    pub = node.create_publisher(contract.TOPIC_TYPES[topic], topic, contract.TOPIC_QOS[topic])
    local = intra_process.active()
    return intra_process.LocalPublisher(pub, topic, local) if local is not None and topic in local.topics else pub


def subscription(node: Node, topic: str, callback: Callable[[Any], None], monitor: bool = False, raw: bool = False,
                 losses: "InputMonitor | None" = None):
    """A subscription to a contract topic, with the contract's type and reader QoS
    (``monitor``: for watchers of a whole run, see contract.reader_qos; ``raw``: the
    callback gets the serialized bytes). ``losses``: count on that monitor the messages
    the reader's history dropped before the node took them (gaps in the publisher's
    sequence numbers: a burst larger than the reader depth). In a container with intra-process
    delivery, a node's reader of a topic the container publishes is local (nothing is lost there)."""
    local = intra_process.active()
    if local is not None and topic in local.topics and not (monitor or raw):
        local.subscribe(topic, callback)
        return intra_process.LocalSubscription(topic)
    qos = contract.reader_qos(topic, monitor)
    if losses is None:
        return node.create_subscription(contract.TOPIC_TYPES[topic], topic, callback, qos, raw=raw)

    def counted(msg: Any, info: dict) -> None:
        losses.sequence(topic, info.get("publication_sequence_number"))
        callback(msg)

    return node.create_subscription(contract.TOPIC_TYPES[topic], topic, counted, qos, raw=raw)


@dataclass(frozen=True)
class Param:
    """One node parameter: the single source of its declaration (descriptor with description
    and range), of ``<node> --help`` and of the table in docs/interfaces.md."""

    name: str
    default: Any
    description: str
    low: "float | int | None" = None
    high: "float | int | None" = None
    choices: "tuple[str, ...] | None" = None

    @property
    def type_name(self) -> str:
        """The ROS parameter type: bool, integer, double or string."""
        return {bool: "bool", int: "integer", float: "double", str: "string"}[type(self.default)]

    @property
    def range_text(self) -> str:
        """Admissible values: the choices, or [low, high], or empty."""
        if self.choices:
            return " / ".join(self.choices)
        return f"[{self.low}, {self.high}]" if self.low is not None and self.high is not None else ""

    @property
    def default_text(self) -> str:
        """The default as one writes it in a parameter file."""
        if isinstance(self.default, bool):
            return str(self.default).lower()
        return repr(self.default) if isinstance(self.default, str) else str(self.default)


def declare_all(node: Node, params: "tuple[Param, ...] | list[Param]") -> dict[str, Any]:
    """Declare every parameter of ``params`` on ``node``; their values by name."""
    return {p.name: declare(node, p.name, p.default, p.description, p.low, p.high, p.choices) for p in params}


#: Every parameter name that some pv_gait node declares. A parameter file's ``/**``
#: section sets parameters of every node, so a node ignores the names of the others;
#: a name no node declares is a typo, refused at start (test_cli_and_params keeps this
#: set equal to the union of the nodes' parameters).
KNOWN_PARAMETERS = frozenset({
    "seed", "mode", "control_rate", "resend_timeout", "reset_every", "max_steps", "state_file", "state_every",
    "marker_rate", "marker_frame", "friction", "stability_margin", "swing_time", "veto",
    "n_irrelevant", "irrelevant_rate",
    "algorithm", "gamma", "beta", "eta", "delta", "tau", "mu", "lam", "generate_views", "q_alpha", "q_epsilon",
    "handcoded_exploration", "checkpoint", "checkpoint_every", "resume", "learn", "warm_start_bag",
    "wait_for_readers",
    "output", "chunk_size",
})
#: Parameters of rclpy itself that any node accepts.
ROS_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


def check_writable_file(path: str, what: str) -> Path:
    """``path`` as a file the node may create or overwrite: its directory exists and is
    writable, and it is not a directory. ValueError naming ``what`` otherwise (checked at
    start, before anything is written; nothing is created on the way)."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ValueError(f"{what} {path} is a directory, not a file")
    if not parent.is_dir():
        raise ValueError(f"{what} {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{what} {path}: not writable")
    return p


def check_new_directory(path: str, what: str) -> Path:
    """``path`` as a directory the node will create (or an empty one): its parent exists and
    is writable. ValueError naming ``what`` otherwise."""
    p = Path(path)
    if p.exists() and (not p.is_dir() or any(p.iterdir())):
        raise ValueError(f"{what} {path} exists and is not an empty directory")
    if not p.exists():
        check_writable_file(path, what)
    elif not os.access(p, os.W_OK):
        raise ValueError(f"{what} {path}: not writable")
    return p


def unknown_parameters(node: Node) -> list[str]:
    """Names given to ``node`` (parameter files, -p) that neither it nor any pv_gait node declares."""
    given = set(node._parameter_overrides)  # rclpy's merged overrides of this node (files, then -p)
    return sorted(n for n in given - set(node._parameters) - KNOWN_PARAMETERS - ROS_PARAMETERS
                  if not n.startswith("qos_overrides."))


def declare(node: Node, name: str, default: Any, description: str,
            low: "float | int | None" = None, high: "float | int | None" = None,
            choices: "tuple[str, ...] | None" = None) -> Any:
    """Declare a parameter with a description and range; return its value.

    Out-of-range values (from --params-file or -p) are refused by rclpy itself
    because the range is part of the descriptor. An integer given for a double
    parameter (``-p control_rate:=10``) is taken as that number, as YAML and
    people write it.
    """
    given = node._parameter_overrides.get(name)
    if isinstance(default, float) and given is not None and given.type_ == Parameter.Type.INTEGER:
        node._parameter_overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))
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


#: Why a node refuses a message that does satisfy the contract: it is not for the current step.
STEP_CATEGORIES = ("stale step", "future step", "missed deadline")


class InputMonitor:
    """Counts rejected inputs by topic and category, warns (throttled) and publishes a
    diagnostic status.

    Nothing rejected is ever acted on; the node keeps running. The categories are a fixed
    set (contract.REJECTION_CATEGORIES and STEP_CATEGORIES), each with its count and the
    last offending message, so the status has a bounded size however many different bad
    values arrive (a bridge stamping with the wall clock makes every stamp different). It
    is also published every ``period_s`` (1 Hz, as diagnostic_updater does), so a monitor
    always sees the current counts.
    """

    #: Characters kept of the last offending message of a category.
    DETAIL = 160

    def __init__(self, node: Node, period_s: float = 1.0,
                 extra: "Callable[[], dict[str, object]] | None" = None) -> None:
        self.node = node
        self._extra = extra  # more key/values for the status (e.g. the learner's progress)
        self.rejected: Counter[str] = Counter()  # "topic: category" -> count
        self.last: dict[str, str] = {}  # "topic: category" -> the last rejection's message
        self.lost: Counter[str] = Counter()  # topic -> messages dropped by a full reader history
        self._sequence: dict[str, int] = {}  # topic -> the last publication sequence number taken
        self.accepted = 0
        self._pub = publisher(node, contract.DIAGNOSTICS)
        self._period = period_s
        self._last_report = 0.0
        node.create_timer(period_s, self.publish)

    def accept(self) -> None:
        """Count one valid input."""
        self.accepted += 1

    def sequence(self, topic: str, number: "int | None") -> None:
        """The publication sequence number of a message taken from ``topic``: a gap means the
        reader's history (depth contract.STEP_QOS.depth) was full and dropped the oldest
        messages of a burst; they are counted. The message info names no publisher, so a gap
        counts only while the topic has a single publisher (with several, their numbers
        interleave and nothing is counted: a lower bound, and the learner warns about them)."""
        if number is None:
            return
        last = self._sequence.get(topic)
        self._sequence[topic] = number
        if last is None or number <= last + 1 or self.node.count_publishers(topic) != 1:
            return
        gap = number - last - 1
        self.lost[topic] += gap
        self.node.get_logger().warning(f"{gap} messages of {topic} lost: the reader's history "
                                       f"({contract.STEP_QOS.depth}) overflowed in a burst "
                                       f"({sum(self.lost.values())} lost so far)")

    def expect(self, topics: list[str], every: float = 5.0, quiet: "Callable[[], bool] | None" = None) -> None:
        """Log, every ``every`` s in which no input was accepted, what the node waits for: the
        topics, how many publishers of each it has matched, the domain and discovery range
        (a graph that stalls on a domain or discovery mismatch says so). ``quiet()`` true:
        nothing is expected now (e.g. the robot after max_steps)."""
        seen = [self.accepted]

        def check() -> None:
            if self.accepted != seen[0] or (quiet is not None and quiet()):
                seen[0] = self.accepted
                return
            counts = {t: self.node.count_publishers(t) for t in topics}
            matched = ", ".join(f"{t} ({n} publisher(s))" for t, n in counts.items())
            scope = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET (default)")
            hint = ""
            if not any(counts.values()):
                hint = ("; no publisher found: is the other side running, on this domain?"
                        + (" On another host it cannot be found with the LOCALHOST range: use SUBNET, or "
                           "ROS_STATIC_PEERS=<its address> (docs/deployment.md)" if scope == "LOCALHOST" else ""))
            self.node.get_logger().warning(
                f"waiting: no input for {every:g} s from {matched}; "
                f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}, "
                f"ROS_AUTOMATIC_DISCOVERY_RANGE={scope}"
                + (f", ROS_STATIC_PEERS={os.environ['ROS_STATIC_PEERS']}" if os.environ.get("ROS_STATIC_PEERS") else "")
                + hint)

        self.node.create_timer(every, check)

    def reject(self, topic: str, reason: "contract.ContractError | str") -> None:
        """Count, warn about and report one invalid input: a ContractError (its category), or
        one of STEP_CATEGORIES."""
        if isinstance(reason, contract.ContractError):
            category, detail = reason.category, str(reason)
        elif reason in STEP_CATEGORIES:
            category, detail = reason, reason
        else:
            raise ValueError(f"not a rejection category: {reason!r}")
        key = f"{topic}: {category}"
        self.rejected[key] += 1
        self.last[key] = detail[: self.DETAIL]
        now = time.monotonic()
        if now - self._last_report >= self._period:
            self._last_report = now
            self.node.get_logger().warning(f"rejected input on {key}: {self.last[key]} "
                                           f"({sum(self.rejected.values())} rejected so far)")
            self.publish()

    def publish(self) -> None:
        """Publish the counts as a diagnostic status of this node."""
        status = DiagnosticStatus()
        status.name = f"{self.node.get_name()}: inputs"
        status.hardware_id = "pv_gait"
        total = sum(self.rejected.values())
        status.level = DiagnosticStatus.WARN if total or self.lost else DiagnosticStatus.OK
        status.message = f"{total} rejected, {self.accepted} accepted" + (
            f", {sum(self.lost.values())} lost in bursts" if self.lost else "")
        status.values = [KeyValue(key="rejected", value=str(total)), KeyValue(key="accepted", value=str(self.accepted))]
        if self._extra is not None:
            status.values += [KeyValue(key=k, value=str(v)) for k, v in self._extra().items()]
        for key, count in sorted(self.rejected.items()):
            status.values += [KeyValue(key=key, value=str(count)), KeyValue(key=f"{key} (last)", value=self.last[key])]
        status.values += [KeyValue(key=f"{topic}: lost", value=str(n)) for topic, n in sorted(self.lost.items())]
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [status]
        self._pub.publish(msg)


def warn_once(node: Node, key: str, text: str) -> None:
    """Log ``text`` as a warning the first time ``key`` comes up on ``node``; the warnings
    given are kept in ``node.warnings`` (key -> text) for tests and closing reports."""
    given = node.__dict__.setdefault("warnings", {})
    if key not in given:
        given[key] = text
        node.get_logger().warning(text)


#: Seconds a node may take to stop once its spin ended (closing report, node and executor
#: teardown); then SIGALRM ends the process. As launch escalates to SIGKILL, but from inside:
#: a node whose bringup died (SIGKILL, PR_SET_PDEATHSIG) has nobody left to escalate, and once
#: in CI (2026-12-20) a node was still alive 15 s after such a death.
SHUTDOWN_LIMIT = 10

#: Environment variable choosing the executor of the pv_gait nodes: ``lean`` or ``rclpy``.
EXECUTOR_ENV = "PV_GAIT_EXECUTOR"
EXECUTORS = ("lean", "rclpy")


def executor_kind(kind: "str | None" = None, local: "intra_process.IntraProcess | None" = None) -> str:
    """``kind``, or $PV_GAIT_EXECUTOR, or ``lean``; ValueError for anything else, and for rclpy's
    executor with intra-process delivery ``local`` (only the lean executor runs its queue)."""
    kind = kind or os.environ.get(EXECUTOR_ENV) or "lean"
    if kind not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={kind!r}: must be one of {', '.join(EXECUTORS)}")
    if local is not None and kind != "lean":
        raise ValueError(f"intra-process delivery needs the lean executor ({EXECUTOR_ENV}=lean)")
    return kind


def make_executor(context=None, kind: "str | None" = None,
                  local: "intra_process.IntraProcess | None" = None) -> Executor:
    """The executor of the pv_gait nodes: ``lean`` (default, pv_gait.ros.lean_executor) or
    ``rclpy`` (rclpy's SingleThreadedExecutor); ``kind`` None reads $PV_GAIT_EXECUTOR.

    (rclpy.experimental.EventsExecutor of these Jazzy wheels was tried: the
    lockstep graph made no progress and the nodes ignored SIGINT, so it is
    not offered.)

    ``local``: the container's intra-process delivery, which the lean executor runs after each
    callback (rclpy's executor cannot: ValueError).
    """
    if executor_kind(kind, local) == "rclpy":
        return SingleThreadedExecutor(context=context)
    from pv_gait.ros.lean_executor import LeanExecutor

    return LeanExecutor(context=context, local=local)


def parameters_table(params: "tuple[Param, ...] | list[Param]") -> str:
    """The parameters as an aligned text table: name, type, default, range, description."""
    rows = [(p.name, p.type_name, p.default_text, p.range_text, p.description) for p in params]
    widths = [max(len(r[k]) for r in rows + [("name", "type", "default", "range", "")]) for k in range(4)]
    header = ("name", "type", "default", "range")
    lines = ["  " + "  ".join(h.ljust(w) for h, w in zip(header, widths)) + "  description"]
    lines += ["  " + "  ".join(v.ljust(w) for v, w in zip(r[:4], widths)) + "  " + r[4] for r in rows]
    return "\n".join(lines)


def node_help(factory: Callable[..., Node]) -> str:
    """Usage text of a node executable: its module docstring and every parameter it declares
    (``factory.parameters()``, the same list its constructor declares)."""
    doc = (sys.modules[factory.__module__].__doc__ or "").strip()
    name = getattr(factory, "NODE_NAME", None) or factory.__module__.rsplit(".", 1)[-1].removesuffix("_node")
    params = factory.parameters() if hasattr(factory, "parameters") else ()
    table = f"Parameters (-p NAME:=VALUE, or a --params-file section):\n{parameters_table(params)}" if params else ""
    return (f"usage: {name} [--ros-args [--params-file FILE] [-p NAME:=VALUE ...]]\n\n{doc}\n\n{table}\n\n"
            "Parameter files for the paper's experiments: config/paper.yaml, config/irrelevant_features.yaml.")


def print_help(text: str) -> None:
    """Print ``text`` to stdout; a reader that stops early (``| head -1``) is no error."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        # Python would report the broken pipe again when it flushes stdout at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def params_file_problem(argv: list[str]) -> "str | None":
    """What is wrong with the --params-file arguments of ``argv`` (rcl would abort with a
    traceback on them), or None."""
    import yaml

    ros = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    files = [ros[k + 1] if k + 1 < len(ros) else None for k, a in enumerate(ros) if a == "--params-file"]
    for path in files:
        if path is None:
            return "--params-file needs a file name"
        try:
            data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            return f"--params-file {path}: {exc.strerror}"
        except yaml.YAMLError as exc:
            return f"--params-file {path}: not valid YAML ({str(exc).splitlines()[0]})"
        if not isinstance(data, dict) or not all(
                isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict) for v in data.values()):
            return (f"--params-file {path}: not a ROS 2 parameter file (expected node sections, e.g. "
                    "'/**: {ros__parameters: {seed: 3}}')")
    return None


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
        print_help(node_help(factory))
        return 0
    return run_nodes([factory], args, executor)


def context_shutting_down(wait: float = 1.0) -> bool:
    """True if rclpy's default context is shut down now or within ``wait`` seconds."""
    deadline = time.monotonic() + wait
    while rclpy.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def run_nodes(factories: "list[Callable[[], Node]]", args: "list[str] | None" = None, executor: "str | None" = None,
              before: "Callable[[int, list[Node], Executor], None] | None" = None, intra: bool = False) -> int:
    """run_node for several nodes in one process and one executor (the composition of
    pv_gait.ros.container). ``before(k, nodes, executor)`` runs before the k-th node is
    built (the container waits there for the monitors to match); the nodes stop in
    reverse order. ``intra``: the loop topics the nodes publish are delivered between them
    in process (pv_gait.ros.intra_process), and still published to DDS for the others."""
    local = intra_process.IntraProcess(intra_process.step_outputs(factories)) if intra else None
    try:
        kind = executor_kind(executor, local)  # checked before rclpy.init, to refuse with one line
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    problem = params_file_problem(sys.argv[1:] if args is None else list(args))
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args)
    except Exception as exc:  # rcl's own argument errors (RCLError): one line, not a traceback
        print(f"error: the ROS arguments were refused: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    spinner = make_executor(kind=kind, local=local)
    status = 0
    intra_process.activate(local)
    try:
        for k, factory in enumerate(factories):
            if before is not None:
                before(k, nodes, spinner)
            nodes.append(factory())
            unknown = unknown_parameters(nodes[-1])
            if unknown:
                raise ValueError(f"unknown parameter(s) {', '.join(unknown)} for {nodes[-1].get_name()} "
                                 f"(no pv_gait node declares them; see {nodes[-1].get_name()} --help)")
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
    except Exception:
        # A signal shuts the context down while a callback runs: its take or publish then fails
        # (RCLError, "context is invalid", or a pybind conversion error out of take_message, seen in
        # CI on 2026-12-18 after SIGINT). That is the stop that was asked for, not a crash. rclpy
        # shuts the context down from its signal handling, which may finish just after the failed
        # call: wait for it briefly before calling the failure a crash.
        if not context_shutting_down():
            raise
    finally:
        signal.alarm(SHUTDOWN_LIMIT)  # default action: the process ends, whatever holds it
        for node in reversed(nodes):
            report = getattr(node, "closing_report", None)
            if report is not None:
                print(f"[{node.get_name()}] {report()}", file=sys.stderr, flush=True)
            spinner.remove_node(node)
            node.destroy_node()
        spinner.shutdown()
        if local is not None:
            print(f"[intra-process] {local.delivered} messages delivered in process on "
                  f"{', '.join(sorted(local.topics)) or 'no topic'}", file=sys.stderr, flush=True)
        intra_process.activate(None)
        rclpy.try_shutdown()
        signal.alarm(0)
    return status
