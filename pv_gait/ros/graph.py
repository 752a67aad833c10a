"""The graph run: the node processes of one run, started, supervised, restarted and stopped.

Stands in for a launch file (launch_ros is not available as a wheel):
:class:`GraphRun` starts the robot node (``hexapod_sim`` or ``hexapod_mujoco``),
the feature detector, the learner and optionally the recorder as OS processes on
one ROS domain (localhost-only discovery by default), follows the run through an
ordinary subscriber of the robot-side topics into the live
:class:`~pv_gait.core.steplog.StepLog`, restarts a node that dies (up to
``max_restarts``), and stops every process on leaving the ``with`` block
(SIGINT, then SIGTERM, then SIGKILL; children also die with their parent)::

    with GraphRun(GraphConfig(steps=2000, log_dir=Path("logs"))) as graph:
        log = graph.follow()
    print(graph.codes)

Bringup, the benchmark, the fault campaign, the soak and the physics study all
run the graph through it.
"""

from __future__ import annotations

import ctypes
import fcntl
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pv_gait.core.params import config_dir
from pv_gait.core.steplog import StepLog

#: Console-script module of each node.
NODE_MODULES = {
    "hexapod_sim": "hexapod_sim.sim_node",
    "hexapod_mujoco": "hexapod_sim.mujoco_node",
    "feature_detector": "pv_gait.ros.feature_detector_node",
    "learner": "pv_gait.ros.learner_node",
    "recorder": "pv_gait.ros.recorder_node",
    "container": "pv_gait.ros.container",
}


#: The robot-side node of each ``--robot`` choice: either implements the robot side of the contract.
ROBOT_NODES = {"kinematic": "hexapod_sim", "mujoco": "hexapod_mujoco"}


def is_robot(name: str) -> bool:
    """True for a robot-side node (simulator or bridge)."""
    return name in ROBOT_NODES.values()


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """Ask Linux to SIGTERM this child when the bringup process dies (no orphans)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def ros_environment(domain_id: "int | None", localhost_only: bool = True) -> dict[str, str]:
    """The environment of the node processes: inherited, plus domain and discovery range."""
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    if localhost_only:
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "ROS_LOG_DIR" not in env:
        home = Path(env.get("HOME", "/nonexistent"))
        if not os.access(home, os.W_OK):
            env["ROS_LOG_DIR"] = str(Path.cwd() / ".ros" / "log")
    return env


@dataclass
class NodeProcess:
    """One node as an OS process."""

    name: str
    argv: list[str]
    env: dict[str, str]
    log_path: Path
    proc: "subprocess.Popen[bytes] | None" = None
    restarts: int = 0

    def start(self) -> None:
        clean_shm_zombies()  # a killed predecessor's ports would be taken over as they are
        log = self.log_path.open("ab")
        self.proc = subprocess.Popen(self.argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)
        log.close()

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    @property
    def returncode(self) -> "int | None":
        """Exit status once the process ended (None: running, or never started)."""
        return None if self.proc is None else self.proc.returncode

    def log_tail(self, lines: int = 3) -> list[str]:
        """The last ``lines`` non-empty lines of the node's log (none if it has no log yet)."""
        try:
            with self.log_path.open("rb") as log:
                log.seek(max(0, log.seek(0, os.SEEK_END) - 4096))
                text = log.read().decode(errors="replace")
        except OSError:
            return []
        return [line for line in text.splitlines() if line.strip()][-lines:]

    def stop(self, timeout: float = 5.0) -> "int | None":
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit status."""
        if self.proc is None:
            return None
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if self.proc.poll() is not None:
                break
            self.proc.send_signal(sig)
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        return self.proc.poll()


#: The parts of the step log that the watcher fills (its subscriptions).
WATCHED_PARTS = ("odometry", "vetoed", "actions")


def stall_report(timeout: float, log: StepLog, processes: list[NodeProcess]) -> str:
    """What a stalled run says: the newest step the watcher has of each topic (which side went
    quiet), and each node's state and last log lines (what it was doing)."""
    lines = [f"no progress for {timeout} s at step {log.last_step}; the watcher's newest step of each part: "
             + ", ".join(f"{part} {'none' if step is None else step}"
                       for part, step in log.newest(WATCHED_PARTS).items())]
    for proc in processes:
        state = "running" if proc.alive else f"exited (status {proc.returncode})"
        lines.append(f"  {proc.name}: {state}, {proc.restarts} restarts, log {proc.log_path}")
        lines += [f"    | {line}" for line in proc.log_tail()]
    return "\n".join(lines)


def node_command(name: str, params_file: "Path | None", overrides: dict[str, object],
                 own_args: "list[str] | None" = None) -> list[str]:
    """argv of one node: ``python -m <module> [own args] --ros-args [--params-file F] -p k:=v ...``
    (a key ``node:name`` is rcl's rule for one node of a container)."""
    argv = [sys.executable, "-m", NODE_MODULES[name], *(own_args or []), "--ros-args"]
    if params_file is not None:
        argv += ["--params-file", str(params_file)]
    for key, value in overrides.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        argv += ["-p", f"{key}:={text}"]
    return argv


def graph_processes(params_file: "Path | None", seed: int, algorithm: str, steps: int, mode: str,
                    env: dict[str, str], log_dir: Path, record: "Path | None" = None,
                    robot: str = "hexapod_sim", learner: "dict[str, object] | None" = None,
                    composed: bool = False, intra_process: bool = True) -> list[NodeProcess]:
    """The node processes of one run (not started): the robot node (``hexapod_sim`` or
    ``hexapod_mujoco``), the feature detector, the learner (with the extra parameters
    ``learner``), and the recorder if ``record``. ``composed``: the first three run in
    one ``container`` process (pv_gait.ros.container), which builds the learner once
    the watcher (and the recorder) matched the robot's odometry, and delivers between
    them in process unless ``intra_process`` is False."""
    # The simulator keeps its step counter and the learner its checkpoint in the
    # log directory, so that a node restarted by `watch` carries on.
    overrides: dict[str, dict[str, object]] = {
        robot: {"seed": seed, "max_steps": steps, "mode": mode, "state_file": str(log_dir / f"{robot}.state")},
        "feature_detector": {"seed": seed},
        # Its commands' readers: the robot, the watcher and the recorder (a late one would miss the start).
        "learner": {"seed": seed, "algorithm": algorithm, "checkpoint": str(log_dir / "learner.npz"), "resume": True,
                    "wait_for_readers": 2 + (record is not None), **(learner or {})},
    }
    if record is not None:
        overrides["recorder"] = {"output": str(record)}
    if composed:
        loop = (robot, "feature_detector", "learner")
        own = [*loop, "--wait-for-subscribers", str(1 + (record is not None))]  # the watcher, the recorder
        if not intra_process:
            own.append("--no-intra-process")
        container = NodeProcess("container", node_command("container", params_file, {
            f"{node}:{key}": value for node in loop for key, value in overrides[node].items()}, own),
            env, log_dir / "container.log")
        return ([NodeProcess("recorder", node_command("recorder", params_file, overrides["recorder"]), env,
                             log_dir / "recorder.log")] if record is not None else []) + [container]
    return [NodeProcess(name, node_command(name, params_file, overrides[name]), env, log_dir / f"{name}.log")
            for name in (robot, "feature_detector", "learner", "recorder") if name in overrides]


def bag_part(processes: list[NodeProcess]) -> Path:
    """The bag directory the recorder process is writing now."""
    rec = next(p for p in processes if p.name == "recorder")
    return Path(next(a for a in rec.argv if a.startswith("output:=")).split(":=", 1)[1])


#: Where Fast DDS keeps its shared-memory segments and ports.
SHM_DIR = Path("/dev/shm")


def clean_shm_zombies(shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove the Fast DDS shared-memory files of processes that died, as ``fastdds shm clean``
    does; returns the names removed. Every segment and port ``fastrtps_<x>`` has a lock file
    ``fastrtps_<x>_el`` that its live owner holds (flock): one without it, or whose lock can be
    taken, is a zombie (files younger than 2 s are left: they may be being created).

    A node killed with SIGKILL leaves its files behind. Its shared-memory port numbers
    (7000 + k for every participant, whatever its ROS_DOMAIN_ID) are then taken over by the
    next participant that starts, on top of the dead one's state, while its peers still send
    to it. The graph run cleans before it starts or restarts a node. It was a suspect of the
    graph freezes; cleaning did not lower their rate (docs/reliability.md)."""
    removed: list[str] = []
    now = time.time()
    for segment in sorted(shm_dir.glob("fastrtps_*")):
        if segment.name.endswith(("_el", "_sl")):
            continue
        lock = shm_dir / f"{segment.name}_el"
        try:
            if now - max(segment.stat().st_mtime, lock.stat().st_mtime if lock.exists() else 0.0) < 2.0:
                continue
            fd = os.open(lock, os.O_RDWR) if lock.exists() else None
        except OSError:
            continue
        try:
            if fd is not None:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # held by a live owner: raises
        except OSError:
            os.close(fd)
            continue
        for name in (segment.name, f"sem.{segment.name}_mutex", f"{segment.name}_sl", lock.name):  # the lock last
            try:
                (shm_dir / name).unlink()
                removed.append(name)
            except FileNotFoundError:
                pass
        if fd is not None:
            os.close(fd)
    return removed


def stop_graph(processes: list[NodeProcess]) -> dict[str, "int | None"]:
    """Stop the learner first (nothing advances any more), the recorder last (it sees everything)."""
    order = {"learner": 0, "feature_detector": 2, "recorder": 3}  # the robot node: 1
    return {p.name: p.stop() for p in sorted(processes, key=lambda p: order.get(p.name, 1))}


#: Where each node comes in the start: the recorder first (it sees everything), the robot side (the
#: robot node, or a container with the loop's nodes) next, then the feature detector, the learner last.
START_ORDER = {"recorder": 0, "feature_detector": 2, "learner": 3}  # any other node, the robot side: 1


def in_start_order(processes: list[NodeProcess]) -> list[NodeProcess]:
    """``processes`` in the order of :data:`START_ORDER`."""
    return sorted(processes, key=lambda p: START_ORDER.get(p.name, 1))


class StartTimeout(RuntimeError):
    """The robot's first step (or the recorder's report) did not reach the watcher in time."""


def start_graph(processes: list[NodeProcess], spin_once: "Callable[[], None]", step0_seen: "Callable[[], bool]",
                timeout: float = 30.0) -> None:
    """Start the recorder (if any), the robot side and the feature detector, wait
    until ``step0_seen()`` (this process received the robot's first step -- 0, or
    where a robot restored from its state file continues -- which the robot
    re-publishes while nobody answers, and the recorder reported that it is
    recording), then start the learner. In lockstep nothing advances without
    the learner, so neither the watcher nor the recorder misses a step."""
    by_name = {p.name: p for p in processes}
    robot = next(p for p in processes if is_robot(p.name) or p.name == "container")
    first = [p for p in in_start_order(processes) if p.name != "learner"]
    for proc in first:
        proc.start()
    deadline = time.monotonic() + timeout
    while not step0_seen():
        spin_once()
        dead = [p.name for p in first if not p.alive]  # the learner may be a stopped one, to start next
        if dead:
            raise RuntimeError(f"node(s) {', '.join(dead)} exited at start; see {robot.log_path.parent}")
        if time.monotonic() > deadline:
            raise StartTimeout(f"step 0 of the robot was not received within {timeout} s (DDS discovery failed?)")
    if "learner" in by_name:  # a container starts its learner itself
        by_name["learner"].start()


def finish_bag_parts(parts: list[Path]) -> list[tuple[str, "Path | None"]]:
    """For each bag part of a run: a report line and the readable bag (recovered if it was interrupted)."""
    from pv_gait.ros.bag.rosbag import BagError, recover

    out: list[tuple[str, "Path | None"]] = []
    for part in dict.fromkeys(parts):
        if (part / "metadata.yaml").exists():
            out.append((f"bag: {part} (finalised)", part))
        elif part.exists():
            try:
                report = recover(part)
                out.append((f"bag: {part} (interrupted; recovered into {report.output}: "
                            f"{sum(report.messages.values())} messages, {report.bytes_total - report.bytes_used} bytes lost)",
                            report.output))
            except (BagError, OSError) as exc:
                out.append((f"bag: {part} (interrupted, not recoverable: {exc})", None))
    return out


class WatchHook:
    """Something that runs inside the watcher: fault injection, memory sampling. Each method does
    nothing here; a hook overrides those it needs."""

    def attach(self, node: Any) -> None:
        """Called once with the watcher's rclpy node (to create publishers)."""

    def on_diagnostics(self, msg: Any) -> None:
        """Every /diagnostics message the watcher receives."""

    def tick(self, graph: "GraphRun") -> None:
        """Called after every spin of the watcher's executor."""

    def starting(self, graph: "GraphRun") -> None:
        """Called after every spin while the graph starts (before the learner runs)."""


@dataclass
class GraphConfig:
    """One run of the node graph."""

    steps: int
    """Control steps to run; the robot node stops stepping after them."""
    log_dir: Path
    """Directory of the node logs, the robot's step-counter state and the learner's checkpoint."""
    seed: int = 0
    """Seed of every node."""
    algorithm: str = "pv"
    """Learner of the learner node."""
    params_file: "Path | None" = None
    """ROS 2 parameter file of every node (None: config/paper.yaml)."""
    mode: str = "lockstep"
    """Robot stepping: lockstep (one step per command) or realtime."""
    robot: str = "hexapod_sim"
    """The robot-side node: hexapod_sim (kinematic) or hexapod_mujoco (physics)."""
    domain_id: "int | None" = None
    """ROS_DOMAIN_ID of the nodes and the watcher (None: inherited)."""
    record: "Path | None" = None
    """Bag directory of a recorder process; None: no recorder."""
    learner: dict[str, object] = field(default_factory=dict)
    """Extra parameters of the learner node (``-p name:=value``)."""
    max_restarts: int = 3
    """Restarts allowed per node; one more death ends the run with RuntimeError."""
    stall_timeout: float = 30.0
    """Seconds without a new step after which the run fails."""
    heal_after: "float | None" = 15.0
    """Seconds without a new step, every node alive, after which every node and the watcher are
    stopped cleanly and started again (:meth:`GraphRun.heal`; docs/reliability.md, "frozen
    graph"); None: never. ``stall_timeout`` counts from the last heal on."""
    max_heals: int = 3
    """Heals allowed in one run; a stall after them fails the run."""
    start_timeout: float = 30.0
    """Seconds the start waits for the robot's first step (and the recorder's report); then the
    start is healed like a frozen run (if ``heal_after`` is not None and heals are left: every
    started node and the watcher stopped and the start begun again), else StartTimeout."""
    progress: bool = False
    """Show a progress bar with the running average reward."""
    composed: bool = False
    """Run robot, feature detector and learner in one container process (pv_gait.ros.container)."""
    intra_process: bool = True
    """In a container: deliver between its nodes in process (pv_gait.ros.intra_process); False:
    through DDS."""

    def __post_init__(self) -> None:
        if self.robot not in ROBOT_NODES.values():
            raise ValueError(f"robot must be one of {sorted(ROBOT_NODES.values())}, got {self.robot!r}")
        if self.steps < 1 or self.max_restarts < 0 or not self.stall_timeout > 0 or not self.start_timeout > 0:
            raise ValueError("steps must be >= 1, max_restarts >= 0, stall_timeout > 0 and start_timeout > 0")
        if (self.heal_after is not None and not self.heal_after > 0) or self.max_heals < 0:
            raise ValueError("heal_after must be > 0 (or None) and max_heals >= 0")


class GraphRun:
    """The node processes of one run and a watcher that follows them into a :class:`StepLog`.

    Entering starts the graph (recorder, robot and feature detector first; the learner once
    the watcher has seen step 0, so in lockstep nobody misses a step); :meth:`follow` runs it
    until ``config.steps`` are done, restarting dead nodes; leaving stops every process and
    shuts the watcher down. ``codes`` holds the exit status of each node afterwards.
    """

    #: Seconds follow() waits at the end for the command of the last executed step.
    COMMAND_GRACE = 2.0

    def __init__(self, config: GraphConfig, hook: "WatchHook | None" = None) -> None:
        self.config = config
        self.hook = hook
        self.env = ros_environment(config.domain_id)
        params_file = config.params_file if config.params_file is not None else config_dir() / "paper.yaml"
        config.log_dir.mkdir(parents=True, exist_ok=True)
        if config.record is not None:  # the recorder creates the bag directory itself, not its parents
            config.record.parent.mkdir(parents=True, exist_ok=True)
        self.processes = graph_processes(params_file, config.seed, config.algorithm, config.steps, config.mode, self.env,
                                         config.log_dir, config.record, robot=config.robot, learner=config.learner,
                                         composed=config.composed, intra_process=config.intra_process)
        self.log = StepLog()
        #: perf_counter() at which the watcher received each step's first odometry (the benchmark's clock).
        self.arrivals: dict[int, float] = {}
        #: The robot's run followed by the watcher (its first report's run id).
        self.run: "str | None" = None
        self.recording = False
        self.events: list[str] = []
        #: The watcher's step at each heal of a frozen graph.
        self.heals: list[int] = []
        #: (the watcher's step when the recorder stopped, the bag part it was started again on),
        #: for every restart of the recorder (after its death or in a heal).
        self.recorder_starts: list[tuple[int, Path]] = []
        self.bag_parts: list[Path] = []
        self.codes: dict[str, "int | None"] = {}
        self._stop_requested: list[int] = []
        self._previous_handlers: dict[int, Any] = {}
        self._executor: Any = None
        self._node: Any = None

    # -- watcher --------------------------------------------------------------------------------
    def _open_watcher(self) -> None:
        os.environ.update({k: v for k, v in self.env.items() if k.startswith("ROS_")})
        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        from pv_gait.ros import contract
        from pv_gait.ros.node_support import make_executor, subscription
        from pv_gait.ros.recorder_node import RECORDER_STATUS

        log = self.log
        rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)  # see _spin
        node = Node("pv_gait_bringup")

        # The watcher follows the robot's run as the learner does (docs/interfaces.md, "Run
        # identity"): a step's odometry is logged once the run's report of that step came, so
        # a replay or a second robot on the domain never enters the log.
        pending: dict[int, tuple[float, float]] = {}  # step -> (odometry, arrival) awaiting its report

        def on_odom(msg: Any) -> None:
            try:
                step, x = contract.parse_odometry(msg)
            except contract.ContractError:
                return
            if step in log.vetoed:  # reported already (the report came first): the odometry is the run's
                self.arrivals.setdefault(step, time.perf_counter())
                log.add_odometry(step, x)
                return
            pending.setdefault(step, (x, time.perf_counter()))
            if len(pending) > 1000:
                pending.pop(min(pending))

        def on_stability(msg: Any) -> None:
            try:
                report = contract.parse_stability(msg)
            except contract.ContractError:
                return
            if contract.run_verdict(self.run, report.run, math.inf, 0.0) == "foreign":
                return  # an older run: a replay
            self.run = report.run  # the first report's run, or a robot that started afresh
            log.add_stability(report.step, report.vetoed, report.episode_start)
            if report.step in pending:
                x, arrival = pending.pop(report.step)
                self.arrivals.setdefault(report.step, arrival)
                log.add_odometry(report.step, x)

        def on_command(msg: Any) -> None:
            try:
                step, action = contract.parse_command(msg)
            except contract.ContractError:
                return
            if contract.command_run(msg) not in ("", self.run):
                return
            log.add_command(step, action)

        def on_diagnostics(msg: Any) -> None:
            if any(status.name == RECORDER_STATUS for status in msg.status):
                self.recording = True
            if self.hook is not None:
                self.hook.on_diagnostics(msg)

        subscription(node, contract.ODOMETRY, on_odom, monitor=True)
        subscription(node, contract.STABILITY, on_stability, monitor=True)
        subscription(node, contract.LEG_COMMANDS, on_command, monitor=True)
        subscription(node, contract.DIAGNOSTICS, on_diagnostics, monitor=True)
        if self.hook is not None:
            self.hook.attach(node)
        self._node, self._executor = node, make_executor()
        self._executor.add_node(node)
        # Ctrl-C / SIGTERM only set a flag that the loop checks between two spins. With
        # rclpy's handlers the context was shut down at any moment, and a call into rclpy
        # that was under way then failed with a pybind11 conversion error instead of a clean
        # stop (seen once in CI).
        self._previous_handlers = {sig: signal.signal(sig, lambda signum, _frame: self._stop_requested.append(signum))
                                   for sig in (signal.SIGINT, signal.SIGTERM)}

    def _close_watcher(self) -> None:
        import rclpy

        if self._executor is not None:
            self._executor.remove_node(self._node)
            self._executor.shutdown()
            self._node.destroy_node()
            self._executor = self._node = None
        rclpy.try_shutdown()
        for sig, handler in self._previous_handlers.items():
            signal.signal(sig, handler)
        self._previous_handlers = {}

    def spin_once(self, timeout: float = 0.05) -> None:
        """Handle what arrived (at most ``timeout`` s); KeyboardInterrupt once Ctrl-C/SIGTERM came."""
        if self._stop_requested:
            raise KeyboardInterrupt
        self._executor.spin_once(timeout_sec=timeout)

    # -- the run --------------------------------------------------------------------------------
    def __enter__(self) -> "GraphRun":
        self._open_watcher()
        try:
            while True:
                try:
                    start_graph(self.processes, self._spin_starting, self._robot_up, self.config.start_timeout)
                    return self
                except StartTimeout as exc:  # a graph frozen from its start (docs/reliability.md)
                    if self.config.heal_after is None or len(self.heals) >= self.config.max_heals:
                        raise
                    self._stop_for_heal(f"start: {exc}")
                    self._open_watcher()
        except BaseException:
            self.__exit__(None, None, None)
            raise

    def _spin_starting(self) -> None:
        self.spin_once()
        if self.hook is not None:
            self.hook.starting(self)

    def __exit__(self, *exc: Any) -> None:
        try:
            self._close_watcher()
        finally:
            self.codes = stop_graph(self.processes)

    def follow(self) -> StepLog:
        """Follow the graph until ``config.steps`` steps (and the last step's report) are in,
        restarting nodes that died; returns the live step log. Ctrl-C/SIGTERM end it early
        ("interrupted" on stderr); a stall or a node beyond its restarts raises RuntimeError."""
        from tqdm import tqdm

        log, steps, timeout = self.log, self.config.steps, self.config.stall_timeout
        bar = tqdm(total=steps, unit="step", disable=not self.config.progress)
        last_change, last_seen = time.monotonic(), -1
        try:
            while log.last_step < steps or log.last_step not in log.vetoed:  # the last step's report too
                self.spin_once()
                done = log.last_step
                if done != last_seen:
                    last_seen, last_change = done, time.monotonic()
                    if done - bar.n >= 100 or done >= steps:
                        recent = log.recent_mean(1000)
                        bar.update(done - bar.n)
                        bar.set_postfix(avg_reward="-" if recent is None else f"{recent:6.2f}")
                if self.hook is not None:
                    self.hook.tick(self)
                for proc in self.processes:
                    if not proc.alive:
                        self.restart(proc)
                quiet = time.monotonic() - last_change
                if self._may_heal(quiet):
                    self.heal(quiet)
                    last_change = time.monotonic()
                elif quiet > timeout:
                    raise RuntimeError(stall_report(timeout, log, self.processes))
            # The commands reach the watcher on a reader of their own (transient local: all of
            # them, however late it matched the learner); give the last ones a moment to come in.
            deadline = time.monotonic() + self.COMMAND_GRACE
            while steps - 1 not in log.actions and time.monotonic() < deadline:
                self.spin_once()
        except KeyboardInterrupt:
            print("\ninterrupted", file=sys.stderr)
        finally:
            bar.close()
        return log

    def wait(self, seconds: float) -> None:
        """Keep the watcher spinning for ``seconds`` (the graph answers its last messages)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.spin_once()

    def restart(self, proc: NodeProcess) -> None:
        """Restart a node that died (up to ``max_restarts`` times), noting it in ``events``.

        The learner resumes from its checkpoint and the simulator continues its step
        numbering; a restarted recorder writes a new bag part, and the part it was
        writing is recovered at the end.
        """
        code = proc.returncode
        if proc.restarts >= self.config.max_restarts:
            raise RuntimeError(f"{proc.name} exited (status {code}) and was restarted {proc.restarts} times already; "
                               f"see {proc.log_path}")
        proc.restarts += 1
        if proc.name == "recorder":
            self._next_bag_part(proc)
        self.events.append(f"step {self.log.last_step}: {proc.name} exited (status {code}), restart {proc.restarts}")
        proc.start()

    def _next_bag_part(self, recorder: NodeProcess) -> None:
        """Point the recorder at a new bag part (``<bag>.part<n>``); the one it wrote is kept for
        the end. ``recorder_starts`` notes the watcher's step when the old part ended."""
        argv = list(recorder.argv)
        k = next(i for i, a in enumerate(argv) if a.startswith("output:="))
        base = argv[k].split(":=", 1)[1].rsplit(".part", 1)[0]
        self.bag_parts.append(Path(argv[k].split(":=", 1)[1]))
        argv[k] = f"output:={base}.part{len(self.bag_parts) + 1}"
        recorder.argv = argv
        self.recorder_starts.append((self.log.last_step, bag_part([recorder])))

    def _robot_up(self) -> bool:
        """The watcher has a step reported in full (odometry and stability), and the recorder, if
        any, reported that it records: the learner may start (:func:`start_graph`)."""
        return bool(self.log.odometry.keys() & self.log.vetoed.keys()) and (self.recording or self.config.record is None)

    def _may_heal(self, quiet: float) -> bool:
        heal_after = self.config.heal_after
        return (heal_after is not None and quiet > heal_after and len(self.heals) < self.config.max_heals
                and all(p.alive for p in self.processes))

    def heal(self, quiet: float) -> None:
        """Renew every DDS participant of the run: every node alive and no step for ``quiet``
        seconds is a frozen graph (readers that stopped receiving, docs/reliability.md; the
        deaf ones were the loop's, the watcher's and the recorder's, also towards writers that
        were new). Every node is stopped cleanly (the learner saves its checkpoint, the recorder
        finalises its part) and started again, the robot continuing its numbering from its state
        file and the recorder on a new part; the watcher gets a new participant. The new readers are
        handed what they missed from the writers' transient-local history."""
        self._stop_for_heal(f"step {self.log.last_step}: no step for {quiet:.0f} s with every node alive")
        # Not start_graph: it would wait for the new watcher to hear the robot, and a watcher deaf
        # again would fail the run there; started at once, a graph that is still frozen is healed
        # again (seen: a heal through start_graph timed out where the next heal could have helped).
        for proc in in_start_order(self.processes):
            proc.start()
        self._open_watcher()

    def _stop_for_heal(self, reason: str) -> None:
        """A heal's first half: note it (``heals``, ``events``), stop the watcher and every node,
        and point the recorder at a new bag part."""
        self.heals.append(self.log.last_step)
        self.events.append(f"{reason}; stopping and starting {', '.join(p.name for p in self.processes)} and the "
                           f"watcher (heal {len(self.heals)})")
        print(f"\n{self.events[-1]}", file=sys.stderr, flush=True)
        self._close_watcher()
        stop_graph(self.processes)
        for proc in self.processes:
            if proc.name == "recorder":
                self._next_bag_part(proc)

    def process(self, name: str) -> NodeProcess:
        """The process of node ``name``."""
        return next(p for p in self.processes if p.name == name)

    def bags(self) -> list[tuple[str, "Path | None"]]:
        """Every bag part of the run with a report line, interrupted parts recovered (after the run)."""
        if self.config.record is None:
            return []
        return finish_bag_parts(self.part_paths)

    @property
    def part_paths(self) -> list[Path]:
        """The bag parts of the run in order, the one being written last (a recorded run only)."""
        return self.bag_parts + [bag_part(self.processes)]

    @property
    def failed_nodes(self) -> dict[str, "int | None"]:
        """Nodes that did not exit cleanly (0, a SIGINT stop, or never started)."""
        return {name: code for name, code in self.codes.items() if code not in (0, None, -signal.SIGINT)}
