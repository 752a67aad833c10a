"""``pv-gait bringup``: the three nodes as separate processes, watched until done.

Stands in for a launch file (launch_ros is not available as a wheel): starts
``hexapod_sim``, ``feature_detector`` and ``learner`` as OS processes on one
ROS domain (localhost-only discovery by default), shows a progress bar with
the running average reward, stops after N steps or on Ctrl-C, shuts every
process down (SIGINT, then SIGTERM, then SIGKILL; children also die with
their parent), and prints a summary.

The watcher is an ordinary subscriber of the robot-side topics: it computes
the reward exactly as the learner does (contract + pv_gait.task), so the
summary needs nothing the robot would not publish.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from pv_gait.params import config_dir, load_params

#: Console-script module of each node.
NODE_MODULES = {
    "hexapod_sim": "hexapod_sim.sim_node",
    "hexapod_mujoco": "hexapod_sim.mujoco_node",
    "feature_detector": "pv_gait.ros.feature_detector_node",
    "learner": "pv_gait.ros.learner_node",
    "recorder": "pv_gait.ros.recorder_node",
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
        log = self.log_path.open("ab")
        self.proc = subprocess.Popen(self.argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)
        log.close()

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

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


def node_command(name: str, params_file: "Path | None", overrides: dict[str, object]) -> list[str]:
    """argv of one node: ``python -m <module> --ros-args [--params-file F] -p k:=v ...``."""
    argv = [sys.executable, "-m", NODE_MODULES[name], "--ros-args"]
    if params_file is not None:
        argv += ["--params-file", str(params_file)]
    for key, value in overrides.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        argv += ["-p", f"{key}:={text}"]
    return argv


def graph_processes(params_file: "Path | None", seed: int, algorithm: str, steps: int, mode: str,
                    env: dict[str, str], log_dir: Path, record: "Path | None" = None,
                    robot: str = "hexapod_sim", learner: "dict[str, object] | None" = None) -> list[NodeProcess]:
    """The node processes of one run (not started): the robot node (``hexapod_sim`` or
    ``hexapod_mujoco``), the feature detector, the learner (with the extra parameters
    ``learner``), and the recorder if ``record``."""
    # The simulator keeps its step counter and the learner its checkpoint in the
    # log directory, so that a node restarted by `watch` carries on.
    overrides: dict[str, dict[str, object]] = {
        robot: {"seed": seed, "max_steps": steps, "mode": mode, "state_file": str(log_dir / f"{robot}.state")},
        "feature_detector": {"seed": seed},
        "learner": {"seed": seed, "algorithm": algorithm, "checkpoint": str(log_dir / "learner.npz"), "resume": True,
                    **(learner or {})},
    }
    if record is not None:
        overrides["recorder"] = {"output": str(record)}
    return [NodeProcess(name, node_command(name, params_file, overrides[name]), env, log_dir / f"{name}.log")
            for name in (robot, "feature_detector", "learner", "recorder") if name in overrides]


def bag_part(processes: list[NodeProcess]) -> Path:
    """The bag directory the recorder process is writing now."""
    rec = next(p for p in processes if p.name == "recorder")
    return Path(next(a for a in rec.argv if a.startswith("output:=")).split(":=", 1)[1])


def stop_graph(processes: list[NodeProcess]) -> dict[str, "int | None"]:
    """Stop the learner first (nothing advances any more), the recorder last (it sees everything)."""
    order = {"learner": 0, "feature_detector": 2, "recorder": 3}  # the robot node: 1
    return {p.name: p.stop() for p in sorted(processes, key=lambda p: order.get(p.name, 1))}


def start_graph(processes: list[NodeProcess], spin_once: "Callable[[], None]", step0_seen: "Callable[[], bool]",
                timeout: float = 30.0) -> None:
    """Start the recorder (if any), the robot side and the feature detector, wait
    until ``step0_seen()`` (this process received step 0, which the robot
    re-publishes while nobody answers, and the recorder reported that it is
    recording), then start the learner. In lockstep nothing advances without
    the learner, so neither the watcher nor the recorder misses a step."""
    by_name = {p.name: p for p in processes}
    robot = next(p for p in processes if is_robot(p.name))
    for name in ("recorder", robot.name, "feature_detector"):
        if name in by_name:
            by_name[name].start()
    deadline = time.monotonic() + timeout
    while not step0_seen():
        spin_once()
        dead = [p.name for p in processes if p.proc is not None and not p.alive]
        if dead:
            raise RuntimeError(f"node(s) {', '.join(dead)} exited at start; see {robot.log_path.parent}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"step 0 of the robot was not received within {timeout} s (DDS discovery failed?)")
    by_name["learner"].start()


@dataclass
class RunLog:
    """Per-step reports and commands as the watcher saw them; rewards computed once per step."""

    odometry: dict[int, float] = field(default_factory=dict)
    vetoed: dict[int, bool] = field(default_factory=dict)
    episode_starts: set[int] = field(default_factory=set)
    actions: dict[int, int] = field(default_factory=dict)
    reward_by_step: dict[int, float] = field(default_factory=dict)
    recording: bool = False
    events: list[str] = field(default_factory=list)
    bag_parts: list[Path] = field(default_factory=list)
    _last_step: int = 0
    _last_settled: int = 0

    def add_odometry(self, step: int, x: float) -> None:
        if step in self.odometry:
            return  # a re-send (same value) or a stale message: the first report of a step stands
        self.odometry[step] = x
        self._last_step = max(self._last_step, step)
        self._settle(step)
        self._settle(step + 1)

    def add_stability(self, step: int, vetoed: bool, episode_start: bool = False) -> None:
        if step in self.vetoed:
            return
        self.vetoed[step] = vetoed
        if episode_start:
            self.episode_starts.add(step)
        self._settle(step)

    def _settle(self, k: int) -> None:
        """Reward of the command of step k - 1, once odometry k - 1, k and stability k are in."""
        from pv_gait.task import reward_from_odometry

        if k >= 1 and k not in self.reward_by_step and k - 1 in self.odometry and k in self.odometry and k in self.vetoed:
            self.reward_by_step[k] = reward_from_odometry(self.odometry[k - 1], self.odometry[k], self.vetoed[k])
            self._last_settled = max(self._last_settled, k)

    def rewards(self) -> np.ndarray:
        """Rewards in step order."""
        return np.array([self.reward_by_step[k] for k in sorted(self.reward_by_step)])

    def recent_mean(self, n: int) -> "float | None":
        """Mean reward of the last ``n`` settled steps."""
        if not self.reward_by_step:
            return None
        last = self._last_settled
        values = [self.reward_by_step[k] for k in range(max(1, last - n + 1), last + 1) if k in self.reward_by_step]
        return float(np.mean(values))

    @property
    def last_step(self) -> int:
        """The highest step reported (kept up to date: the watcher asks after every message)."""
        return self._last_step


def restart(proc: NodeProcess, log: "RunLog", max_restarts: int) -> None:
    """Restart a node that died (up to ``max_restarts`` times), noting it in the run log.

    The learner resumes from its checkpoint and the simulator continues its
    step numbering; a restarted recorder writes a new bag part, and the part it
    was writing is recovered at the end.
    """
    code = proc.proc.returncode if proc.proc is not None else None
    if proc.restarts >= max_restarts:
        raise RuntimeError(f"{proc.name} exited (status {code}) and was restarted {proc.restarts} times already; "
                           f"see {proc.log_path}")
    proc.restarts += 1
    if proc.name == "recorder":
        argv = list(proc.argv)
        k = next(i for i, a in enumerate(argv) if a.startswith("output:="))
        base = argv[k].split(":=", 1)[1].rsplit(".part", 1)[0]
        log.bag_parts.append(Path(argv[k].split(":=", 1)[1]))
        argv[k] = f"output:={base}.part{proc.restarts + 1}"
        proc.argv = argv
    log.events.append(f"step {log.last_step}: {proc.name} exited (status {code}), restart {proc.restarts}")
    proc.start()


class WatchHook(Protocol):
    """Something that runs inside the watcher: fault injection, memory sampling."""

    def attach(self, node: Any) -> None:
        """Called once with the watcher's rclpy node (to create publishers)."""

    def on_diagnostics(self, msg: Any) -> None:
        """Every /diagnostics message the watcher receives."""

    def tick(self, log: "RunLog", processes: list[NodeProcess]) -> None:
        """Called after every spin of the watcher's executor."""


def watch(args: argparse.Namespace, processes: list[NodeProcess], steps: int, env: dict[str, str],
          hook: "WatchHook | None" = None) -> RunLog:
    """Subscribe to the graph, start it, and follow it until ``steps`` steps are done (or a node dies)."""
    os.environ.update({k: v for k, v in env.items() if k.startswith("ROS_")})
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from tqdm import tqdm

    from pv_gait.ros import contract
    from pv_gait.ros.node_support import subscription
    from pv_gait.ros.recorder_node import RECORDER_STATUS

    log = RunLog()
    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)  # see stop_requested
    node = Node("pv_gait_bringup")

    def on_odom(msg) -> None:
        try:
            step, x = contract.parse_odometry(msg)
        except contract.ContractError:
            return
        log.add_odometry(step, x)

    def on_stability(msg) -> None:
        try:
            report = contract.parse_stability(msg)
        except contract.ContractError:
            return
        log.add_stability(report.step, report.vetoed, report.episode_start)

    def on_diagnostics(msg) -> None:
        if any(status.name == RECORDER_STATUS for status in msg.status):
            log.recording = True
        if hook is not None:
            hook.on_diagnostics(msg)

    def on_command(msg) -> None:
        try:
            step, action = contract.parse_command(msg)
        except contract.ContractError:
            return
        # The first command of a step stands. Whether a command is "ahead" of the robot cannot
        # be told from arrival order: one topic's reader can lag another's by 160 steps on a
        # loaded machine (measured in a recorded bag), and such a check dropped real commands.
        if step not in log.actions:
            log.actions[step] = action

    subscription(node, contract.ODOMETRY, on_odom, monitor=True)
    subscription(node, contract.STABILITY, on_stability, monitor=True)
    subscription(node, contract.LEG_COMMANDS, on_command, monitor=True)
    subscription(node, contract.DIAGNOSTICS, on_diagnostics, monitor=True)
    if hook is not None:
        hook.attach(node)
    recording = any(p.name == "recorder" for p in processes)
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    # Ctrl-C / SIGTERM only set a flag that the loop checks between two spins. With
    # rclpy's handlers the context was shut down at any moment, and a call into rclpy
    # that was under way then failed with a pybind11 conversion error instead of a clean
    # stop (seen once in CI).
    stop_requested: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop_requested.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}

    def spin() -> None:
        if stop_requested:
            raise KeyboardInterrupt
        executor.spin_once(timeout_sec=0.05)

    bar = tqdm(total=steps, unit="step", disable=args.quiet)
    last_change, last_seen = time.monotonic(), -1
    try:
        start_graph(processes, spin, lambda: 0 in log.odometry and 0 in log.vetoed and (log.recording or not recording))
        while log.last_step < steps or log.last_step not in log.vetoed:  # the last step's report too
            spin()
            done = log.last_step
            if done != last_seen:
                last_seen, last_change = done, time.monotonic()
                if done - bar.n >= 100 or done >= steps:
                    recent = log.recent_mean(1000)
                    bar.update(done - bar.n)
                    bar.set_postfix(avg_reward="-" if recent is None else f"{recent:6.2f}")
            if hook is not None:
                hook.tick(log, processes)
            for proc in processes:
                if not proc.alive:
                    restart(proc, log, args.max_restarts)
            if time.monotonic() - last_change > args.stall_timeout:
                raise RuntimeError(f"no progress for {args.stall_timeout} s at step {log.last_step}")
    except (KeyboardInterrupt, ExternalShutdownException):
        print("\ninterrupted", file=sys.stderr)
    finally:
        bar.close()
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return log


def summarise(log: RunLog, window: int) -> list[str]:
    """Lines of the final summary."""
    from pv_gait.gait import describe_pattern, dominant_pattern

    rewards = log.rewards()
    if rewards.size == 0:
        return ["no complete step was observed"]
    window = min(window, rewards.size)
    steps = sorted(log.actions)[-window:]
    vetoed = [log.vetoed.get(k + 1, False) for k in steps]
    pattern = dominant_pattern(np.array([log.actions[k] for k in steps]), np.array(vetoed))
    return [f"steps: {log.last_step}",
            f"average reward over the last {window} steps: {rewards[-window:].mean():.2f} (whole run {rewards.mean():.2f}; optimum 25)",
            f"commands vetoed as unstable: {sum(log.vetoed.values())}",
            "gait over the last window (legs stepping together): " + (describe_pattern(pattern) or "none")]


def finish_bag_parts(parts: list[Path]) -> list[tuple[str, "Path | None"]]:
    """For each bag part of a run: a report line and the readable bag (recovered if it was interrupted)."""
    from pv_gait.bag.rosbag import BagError, recover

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


def cmd_bringup(args: argparse.Namespace) -> int:
    """``pv-gait bringup``."""
    params_file = Path(args.params_file) if args.params_file else config_dir() / "paper.yaml"
    params = load_params(params_file)  # validated here: a bad file fails before any process starts
    algorithm = args.algorithm or params.algorithm
    seed = params.seed if args.seed is None else args.seed
    env = ros_environment(args.domain_id)
    log_dir = Path(args.log_dir or Path(".ros") / "bringup" / time.strftime("%Y%m%d-%H%M%S"))
    if not args.no_record and Path(args.runs_dir).exists() and not Path(args.runs_dir).is_dir():
        raise ValueError(f"--runs-dir {args.runs_dir} is not a directory")
    log_dir.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    bag = None if args.no_record else Path(args.runs_dir) / stamp
    processes = graph_processes(params_file, seed, algorithm, args.steps, args.mode, env, log_dir, bag,
                                robot=ROBOT_NODES[args.robot])
    print(f"pv-gait bringup: {algorithm}, seed {seed}, {args.steps} steps, {args.mode} mode, {ROBOT_NODES[args.robot]}, "
          f"ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}, node logs in {log_dir}")
    status = 0
    try:
        log = watch(args, processes, args.steps, env)
    except RuntimeError as exc:
        print(f"pv-gait bringup: error: {exc}", file=sys.stderr)
        log, status = None, 1
    finally:
        codes = stop_graph(processes)
    bad = {name: code for name, code in codes.items() if code not in (0, None, -signal.SIGINT)}
    if log is not None:
        for line in summarise(log, args.window):
            print(line)
    print("node exit codes: " + ", ".join(f"{k} {v}" for k, v in codes.items()))
    if log is not None:
        print("faults: " + ("; ".join(log.events) if log.events else "none"))
    if bag is not None:
        for line, _ in finish_bag_parts((log.bag_parts if log is not None else []) + [bag_part(processes)]):
            print(line)
    if bad:
        status = status or 1
    return status


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``bringup`` on the pv-gait command line."""
    from pv_gait.cli import _nonnegative_int, _positive_int, add_domain_id_argument
    from pv_gait.runner import ALGORITHMS

    p = sub.add_parser("bringup", help="run the three nodes as separate processes and watch them learn")
    p.add_argument("--steps", type=_positive_int, default=20000, help="control steps (default 20000)")
    p.add_argument("--algorithm", choices=ALGORITHMS, help="learner (default: from the parameter file)")
    p.add_argument("--params-file", help="ROS 2 parameter file for all nodes (default: config/paper.yaml)")
    p.add_argument("--seed", type=_nonnegative_int, help="seed of every node (default: from the parameter file)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="robot stepping (default lockstep)")
    p.add_argument("--robot", choices=tuple(ROBOT_NODES), default="kinematic",
                   help="robot side: the kinematic simulator (hexapod_sim) or the MuJoCo physics bridge (hexapod_mujoco)")
    add_domain_id_argument(p)
    p.add_argument("--window", type=_positive_int, default=1000, help="steps of the final average (default 1000)")
    p.add_argument("--stall-timeout", type=float, default=30.0, help="give up after this many seconds without progress")
    p.add_argument("--max-restarts", type=_nonnegative_int, default=3, help="restarts allowed per node (default 3)")
    p.add_argument("--log-dir", help="directory of the node logs (default .ros/bringup/<time>)")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument("--runs-dir", default="runs", help="where recorded bags go (default runs/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_bringup)
