"""``pv-gait bench``: speed of the in-process control loop, measured, not guessed.

Runs every algorithm in the same process, interleaved over several repeats so
that the ratios compare runs made under the same machine load, and prints the
median steps/s of each with the spread.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.learners import ALGORITHMS, PRConfig
from pv_gait.core.runner import run
from pv_gait.core.steplog import StepLog
from pv_gait.core.task import TaskConfig
from pv_gait.ros.graph import GraphConfig, GraphRun, NodeProcess, WatchHook, ros_environment
from pv_gait.tools.report import cpu_description, made_on, markdown_table, source_tree


def bench_inprocess(steps: int, repeats: int, n_irrelevant: int = 0, warmup: int = 1000) -> dict[str, dict[str, float]]:
    """Median and range of steps/s of simulator + features + learner, per algorithm, each after
    an untimed run of ``warmup`` steps (seed ``repeats``): PR's kernels compile on their first call
    when numba's cache is cold (about 7 s, a fresh checkout or an edited kernel file), which
    would otherwise land in the first timed run. PR's warm-up starts its credit halfway, so that
    the calls of the credit phase (inside the timed runs from step 15,000 on) compile too, as
    scripts/speed_ab.py warms its learners."""
    rates: dict[str, list[float]] = {alg: [] for alg in ALGORITHMS}
    task = TaskConfig(n_irrelevant=n_irrelevant)
    for alg in ALGORITHMS if warmup else ():
        run(alg, repeats, warmup, task, pr_config=PRConfig(credit_after=warmup // 2))
    for repeat in range(repeats):
        for alg in ALGORITHMS:  # interleaved: each repeat sees every algorithm
            result = run(alg, repeat, steps, task)
            rates[alg].append(steps / result.seconds)
    return {alg: {"median": float(np.median(r)), "min": float(np.min(r)), "max": float(np.max(r)), "runs": len(r)}
            for alg, r in rates.items()}


def _quantiles(seconds: np.ndarray) -> dict[str, float]:
    return {"p50_ms": float(np.percentile(seconds, 50) * 1e3), "p99_ms": float(np.percentile(seconds, 99) * 1e3)}


def bench_pingpong(round_trips: int, env: dict[str, str], log_dir: Path) -> dict[str, float]:
    """Bare two-process rclpy round trips (UInt8MultiArray), the ceiling of any ROS loop here."""
    from pv_gait.tools.pingpong import ping

    echo = NodeProcess("pong", [sys.executable, "-m", "pv_gait.tools.pingpong"], env, log_dir / "pong.log")
    echo.start()
    try:
        rtts = ping(round_trips)
    finally:
        echo.stop()
    return {"round_trips_per_s": float(len(rtts) / rtts.sum()), **_quantiles(rtts)}


def peak_rss_mb(pid: int) -> float:
    """Peak resident set size (VmHWM) of a process in MiB."""
    for line in (Path("/proc") / str(pid) / "status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time a process has used so far (/proc/<pid>/stat), in seconds."""
    fields = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class CpuPerStep(WatchHook):
    """A watcher hook: the CPU each process of the graph (and the watcher itself) spends per
    step between step ``start`` and :meth:`stop`, in microseconds; shows which process is the
    bottleneck and whether the loop is CPU bound (their sum against cores x wall time)."""

    def __init__(self, start: int) -> None:
        self.start = start
        self.first: "tuple[int, float, dict[str, float]] | None" = None

    def _sample(self, graph: Any) -> dict[str, float]:
        cpu = {p.name: cpu_seconds(p.proc.pid) for p in graph.processes if p.alive}
        return {**cpu, "watcher": time.process_time()}

    def tick(self, graph: Any) -> None:
        """Take the first sample once step ``start`` is in."""
        if self.first is None and graph.log.last_step >= self.start:
            self.first = (graph.log.last_step, time.perf_counter(), self._sample(graph))

    def stop(self, graph: Any) -> dict[str, float]:
        """CPU us per step of each process since the first sample, plus "wall" (us per step)."""
        if self.first is None:
            raise RuntimeError(f"step {self.start} never came in")
        step, wall, before = self.first
        steps = max(1, graph.log.last_step - step)
        after = self._sample(graph)
        out = {k: round((after[k] - before[k]) / steps * 1e6) for k in after if k in before}
        return {**out, "wall": round((time.perf_counter() - wall) / steps * 1e6)}


def bench_ros_loop(steps: int, algorithm: str, domain_id: "int | None", log_dir: Path, record: bool = False,
                   warmup: int = 200, robot: str = "hexapod_sim", composed: bool = False,
                   intra_process: bool = True) -> dict[str, Any]:
    """Lockstep loop through the three node processes (and the recorder if ``record``):
    steps/s, per-step latency, the peak RSS of every node process and the CPU per step of
    every process (:class:`CpuPerStep`).

    A watcher in this process records when each step's odometry arrives; the
    per-step latency is the interval between consecutive steps (one full
    robot -> features -> learner -> robot cycle).
    """
    config = GraphConfig(steps=steps + warmup, log_dir=log_dir, algorithm=algorithm, robot=robot,
                         domain_id=domain_id,
                         record=log_dir / "bag" if record else None, max_restarts=0, stall_timeout=60.0,
                         composed=composed, intra_process=intra_process)
    cpu = CpuPerStep(warmup)
    with GraphRun(config, hook=cpu) as graph:
        graph.follow()
        cpu_us = cpu.stop(graph)
        rss = {p.name: round(peak_rss_mb(p.proc.pid), 1) for p in graph.processes if p.alive}
    arrivals = graph.arrivals
    times = np.array([arrivals[k] for k in range(warmup, steps + warmup + 1) if k in arrivals])
    if times.size < steps // 2:
        raise RuntimeError(f"only {times.size} steps arrived; logs in {log_dir}")
    gaps = np.diff(times)
    out = {"steps": int(gaps.size), "steps_per_s": float(gaps.size / (times[-1] - times[0])), **_quantiles(gaps),
           "peak_rss_mb": rss, "cpu_us_per_step": cpu_us, "recording": record, "robot": robot,
           "composed": composed, **({"intra_process": intra_process} if composed else {})}
    if robot == "hexapod_mujoco":  # the yardstick of issue 16's target: the physics' own rate on this run's work
        # median of three replays right after the run: the yardstick is measured as the ping-pong is, next to its case
        alone = float(np.median([physics_of_the_run(graph.log, config.seed, warmup, warmup + steps) for _ in range(3)]))
        vetoed = [graph.log.vetoed[k + 1] for k in range(warmup, warmup + steps)]
        out.update(physics_alone_steps_per_s=alone, ratio_to_physics=out["steps_per_s"] / alone,
                   vetoed_share=float(np.mean(vetoed)))
    return out


def physics_of_the_run(log: StepLog, seed: int, start: int, stop: int) -> float:
    """Control steps/s of the MuJoCo hexapod alone (in process, no ROS) executing commands
    ``start`` to ``stop - 1`` of a graph run that ``log`` recorded: the same robot seed, the
    recorded command of every step from the first, the posture renewed where the run started an
    episode. Every step's veto must equal the run's (the check that this is the run's work: the
    postures, and so the vetoes, follow from the seed and the commands); RuntimeError otherwise.

    The commands of a learner's run are not random ones: a vetoed command holds the pose (one
    call into the physics), an executed one is a timed motion (33 calls, one per control
    period), so the rate of random commands says little of a loop whose learner walks."""
    from hexapod_sim.mujoco_model import MujocoHexapod
    from pv_gait.core.seeding import spawn_rngs

    missing = [k for k in range(stop) if k not in log.actions or k + 1 not in log.vetoed]
    if missing:
        raise RuntimeError(f"the run's log lacks the command or the stability report of {len(missing)} of steps "
                           f"0-{stop - 1} (the first: step {missing[0]}); it cannot be replayed")
    robot = MujocoHexapod(spawn_rngs(seed)["robot"])  # the robot node's stream (rng_streams)
    began = time.perf_counter()
    for k in range(stop):
        if k == start:
            began = time.perf_counter()
        result = robot.step(log.actions[k])
        if result.vetoed != log.vetoed[k + 1]:
            raise RuntimeError(f"replayed command {log.actions[k]} of step {k} was {'' if result.vetoed else 'not '}"
                               "vetoed, in the run it was the other way: not the run's work (another seed, "
                               "physics parameters or reset protocol?)")
        if log.episode_start.get(k + 1) and not result.fell:  # a fall renews the posture itself
            robot.reset()
    return (stop - start) / (time.perf_counter() - began)


def bench_mujoco(steps: int, repeats: int) -> dict[str, Any]:
    """Lockstep physics control steps/s of the MuJoCo hexapod alone (no ROS): the tripod
    gait (every step executed) and random commands (vetoed ones hold the pose for a step)."""
    from hexapod_sim.model import TRIPOD_A, TRIPOD_B
    from hexapod_sim.mujoco_model import MujocoHexapod

    rates: dict[str, list[float]] = {"tripod gait": [], "random commands": []}
    physics = 0
    for repeat in range(repeats):
        rng = np.random.default_rng(repeat)
        for case in rates:
            robot = MujocoHexapod(np.random.default_rng(repeat))
            actions = ([(TRIPOD_A, 0, TRIPOD_B, 0)[k % 4] for k in range(steps)] if case == "tripod gait"
                       else [int(a) for a in rng.integers(64, size=steps)])
            before = robot.physics_steps
            t = time.perf_counter()
            for a in actions:
                robot.step(a)
            rates[case].append(steps / (time.perf_counter() - t))
            if case == "tripod gait":  # every step executed: the physics of one control step
                physics = (robot.physics_steps - before) // steps
    out: dict[str, Any] = {case: {"median": float(np.median(r)), "min": float(np.min(r)), "max": float(np.max(r))}
                           for case, r in rates.items()}
    out["physics_steps_per_control_step"] = int(physics)
    out["physics_seconds_per_control_step"] = robot.config.step_time
    return out


def bench_pv_phases(steps: int, seed: int = 0) -> dict[str, float]:
    """Microseconds per step of each phase of the in-process PV loop (features, action
    selection, statistics update, view management, simulator), from one run."""
    import pv_gait.core.learners.partial_views as pvm
    from hexapod_sim.model import HexapodModel
    from pv_gait.core.features import FeatureDetector

    spent = {"features": 0.0, "action selection": 0.0, "statistics update": 0.0, "view management": 0.0, "simulator": 0.0}
    originals = []

    def timed(owner: type, name: str, phase: str) -> None:
        original = getattr(owner, name)
        originals.append((owner, name, original))

        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return original(*a, **k)
            finally:
                spent[phase] += time.perf_counter() - t

        setattr(owner, name, wrapper)

    timed(FeatureDetector, "detect", "features")
    timed(pvm.PartialViewLearner, "act", "action selection")
    timed(pvm.PartialViewLearner, "_update_statistics", "statistics update")
    timed(pvm.PartialViewLearner, "_manage_views", "view management")
    timed(HexapodModel, "step", "simulator")
    try:
        result = run("pv", seed, steps)
    finally:
        for owner, name, original in originals:
            setattr(owner, name, original)
    out = {phase: round(t / steps * 1e6, 1) for phase, t in spent.items()}
    out["total (loop)"] = round(result.seconds / steps * 1e6, 1)
    return out


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    versions = {}
    for package in ("numpy", "numba", "ros-jazzy-rclpy", "mcap"):
        try:
            versions[package] = version(package)
        except PackageNotFoundError:
            versions[package] = "not installed"
    return {**cpu_description(), "cores": os.cpu_count(), "python": platform.python_version(), **versions, **source_tree()}


def memory_values() -> dict[str, int]:
    """Values stored with the paper's accounting."""
    from pv_gait.tools.experiments import memory_table

    out = {}
    for row in memory_table():
        out[f"PV (K={row['n_irrelevant']})"] = row["pv_values"]
        out[f"Q-learning table (K={row['n_irrelevant']})"] = row["qlearning_values"]
    return out


def markdown(r: dict[str, Any]) -> str:
    """docs/benchmarks.md from the results."""
    m = r["machine"]
    lines = ["# Benchmarks", "", "Generated by `pv-gait bench` (`make bench`) from `bench/results.json`.", "",
             f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, numpy {m['numpy']}, "
             f"numba {m['numba']}, "
             f"ros-jazzy-rclpy {m['ros-jazzy-rclpy']}, mcap {m['mcap']}. {made_on(m)}", "",
             f"## In-process loop (simulator + features + learner), {r['steps']} steps x {r['repeats']} interleaved repeats", "",
             f"Each algorithm first ran {r.get('warmup_steps', 0)} untimed steps (PR's kernels compile on their first call).", "",
             ]
    lines += markdown_table(("algorithm", "median steps/s", "min", "max"),
                            [(alg, *(f"{v[q]:,.0f}" for q in ("median", "min", "max"))) for alg, v in r["inprocess"].items()], "lrrr")
    lines += ["", f"PV / Q-learning: {r['pv_over_qlearning']:.2f} (target: PV >= 10,000 steps/s and >= 0.5 of Q-learning).", ""]
    if "pr" in r["inprocess"]:
        lines += [f"PR: {r['inprocess']['pr']['median']:,.0f} steps/s, {r['inprocess']['pr']['median'] / r['inprocess']['pv']['median']:.2f} "
                  "of PV (issue 13's target: >= 5,000 steps/s).", ""]
    lines += ["## PV per-step cost by phase (us)", ""]
    lines += markdown_table(("phase", "us/step"), r["pv_phases_us"].items(), "lr")
    lines += ["", "## Memory (values stored, the paper's accounting)", ""]
    lines += markdown_table(("learner", "values"), [(k, f"{v:,}") for k, v in r["memory_values"].items()], "lr")
    if "mujoco" in r:
        mj = r["mujoco"]
        lines += ["", f"## MuJoCo hexapod, lockstep physics without ROS ({mj['physics_steps_per_control_step']} physics steps, "
                  f"{mj['physics_seconds_per_control_step']:.2f} s of physics per executed control step)", "",
                  ]
        lines += markdown_table(("commands", "median control steps/s", "min", "max"),
                                [(case, *(f"{mj[case][q]:,.0f}" for q in ("median", "min", "max")))
                                 for case in ("tripod gait", "random commands")], "lrrr")
        lines += ["", "Target: at least 200 control steps/s."]
    if "ros_loop" in r:
        pp = r["ros_pingpong"]
        lean = r.get("ros_pingpong_lean")
        lines += ["", "## ROS lockstep loop", "",
                  f"Bare 2-process rclpy ping-pong (rclpy's executor on both sides), measured right before every "
                  f"case: median {pp['round_trips_per_s']:,.0f} round trips/s"
                  + (f" (min {min(pp['all_round_trips_per_s']):,.0f}, max {max(pp['all_round_trips_per_s']):,.0f})"
                     if "all_round_trips_per_s" in pp else "")
                  + f", p50 {pp['p50_ms']:.2f} ms, p99 {pp['p99_ms']:.2f} ms"
                  + (f"; with the echo on the lean executor {lean['round_trips_per_s']:,.0f}." if lean else ".")
                  + " Each case's ratio is to the ping-pong measured right before it.", "",
                  "Every case runs with markers on at 10 Hz. *composed*: robot, feature detector and learner in one "
                  "container process (pv_gait.ros.container), delivering between its nodes in process "
                  "(pv_gait.ros.intra_process; *_dds*: through DDS); otherwise one process each. *executor*: the nodes' "
                  "executor (pv_gait.ros.lean_executor, or rclpy's SingleThreadedExecutor).", "",
                  ]
        lines += markdown_table(
            ("case", "executor", "steps/s", "p50 ms", "p99 ms", "ping-pong before", "/ ping-pong",
             "peak RSS per process (MiB)", "CPU us per step (wall: us per step)"),
            [(case, v.get("executor", "rclpy"), f"{v['steps_per_s']:,.0f}", f"{v['p50_ms']:.2f}", f"{v['p99_ms']:.2f}",
              f"{v.get('pingpong_round_trips_per_s', pp['round_trips_per_s']):,.0f}",
              f"{v.get('ratio_to_pingpong', v['steps_per_s'] / pp['round_trips_per_s']):.2f}",
              ", ".join(f"{k} {x}" for k, x in v["peak_rss_mb"].items()),
              ", ".join(f"{k} {x:,}" for k, x in v.get("cpu_us_per_step", {}).items()))
             for case, v in r["ros_loop"].items()], "llrrrrrll")
        for case, v in r["ros_loop"].items():
            if "ratio_to_physics" in v:
                lines += ["", f"{case}: {v['steps_per_s']:,.0f} steps/s against {v['physics_alone_steps_per_s']:,.0f} "
                          "for the same commands on the physics alone (the run's commands replayed in process from "
                          f"the same seed, every veto equal; {v['vetoed_share']:.0%} of them vetoed): "
                          f"**{v['ratio_to_physics']:.2f}** (issue 16's target: >= 0.8 of the physics' own "
                          "in-process rate)."]
    return "\n".join(lines) + "\n"


#: The ROS configurations measured: name -> keywords of bench_ros_loop (plus ``executor``,
#: the PV_GAIT_EXECUTOR of the node processes). Every one runs with markers on at 10 Hz.
ROS_CASES: dict[str, dict[str, Any]] = {
    "pv": {"algorithm": "pv"},
    "pv_rclpy_executor": {"algorithm": "pv", "executor": "rclpy"},
    "pv_composed": {"algorithm": "pv", "composed": True},
    "pv_composed_dds": {"algorithm": "pv", "composed": True, "intra_process": False},
    "handcoded": {"algorithm": "handcoded"},
    "handcoded_composed": {"algorithm": "handcoded", "composed": True},
    "pv_recording": {"algorithm": "pv", "record": True},
    "pv_composed_recording": {"algorithm": "pv", "composed": True, "record": True},
    "pv_mujoco": {"algorithm": "pv", "robot": "hexapod_mujoco"},
    "pv_mujoco_composed": {"algorithm": "pv", "robot": "hexapod_mujoco", "composed": True},
}


def bench_ros(steps: int, domain_id: int) -> dict[str, Any]:
    """Every ROS_CASES loop, each right after a ping-pong of its own (rclpy's executor on both
    sides: the yardstick), so that every ``ratio_to_pingpong`` compares two measurements taken
    under the same load of this shared machine; plus one ping-pong with the lean executor."""
    from pv_gait.ros.node_support import EXECUTOR_ENV

    env = ros_environment(domain_id)
    os.environ.update({k: v for k, v in env.items() if k.startswith("ROS_")})
    log_dir = Path(tempfile.mkdtemp(prefix="pv_gait_bench_"))
    print(f"ROS ({steps} lockstep steps per case, each after {steps} ping-pong round trips; logs in {log_dir}):")
    loops: dict[str, Any] = {}
    pingpongs: list[dict[str, float]] = []
    previous = os.environ.get(EXECUTOR_ENV)
    for case, options in ROS_CASES.items():
        options = dict(options)
        executor = options.pop("executor", "lean")
        pingpongs.append(bench_pingpong(steps, {k: v for k, v in env.items() if k != EXECUTOR_ENV}, log_dir))
        os.environ[EXECUTOR_ENV] = executor  # inherited by the node processes
        try:
            r = bench_ros_loop(steps, domain_id=domain_id, log_dir=log_dir / case, **options)
        finally:
            if previous is None:
                del os.environ[EXECUTOR_ENV]
            else:
                os.environ[EXECUTOR_ENV] = previous
        pp = pingpongs[-1]["round_trips_per_s"]
        r.update(executor=executor, pingpong_round_trips_per_s=pp, ratio_to_pingpong=r["steps_per_s"] / pp)
        loops[case] = r
        print(f"  {case:22s} {r['steps_per_s']:7,.0f} steps/s, p50 {r['p50_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms; "
              f"ping-pong before it {pp:,.0f}/s: ratio {r['ratio_to_pingpong']:.2f}; peak RSS "
              + ", ".join(f"{k} {v} MiB" for k, v in r["peak_rss_mb"].items()))
        print("    CPU us per step: " + ", ".join(f"{k} {v:,}" for k, v in r["cpu_us_per_step"].items()))
        if "ratio_to_physics" in r:
            print(f"    the same commands on the physics alone (replayed in process): "
                  f"{r['physics_alone_steps_per_s']:,.0f} steps/s: ratio {r['ratio_to_physics']:.2f} "
                  f"({r['vetoed_share']:.0%} of the commands vetoed)")
    rates = [p["round_trips_per_s"] for p in pingpongs]
    median = {key: float(np.median([p[key] for p in pingpongs])) for key in pingpongs[0]}
    lean = bench_pingpong(steps, {**env, EXECUTOR_ENV: "lean"}, log_dir)
    print(f"  bare 2-process rclpy ping-pong: median {median['round_trips_per_s']:,.0f} round trips/s over the "
          f"{len(rates)} measurements (min {min(rates):,.0f}, max {max(rates):,.0f}), p50 {median['p50_ms']:.2f} ms, "
          f"p99 {median['p99_ms']:.2f} ms; echo on the lean executor {lean['round_trips_per_s']:,.0f}")
    return {"ros_pingpong": {**median, "all_round_trips_per_s": rates}, "ros_pingpong_lean": lean, "ros_loop": loops}


def cmd_bench(args: argparse.Namespace) -> int:
    """``pv-gait bench``."""
    results: dict = {"machine": machine(), "inprocess": bench_inprocess(args.steps, args.repeats, warmup=args.warmup_steps),
                     "steps": args.steps, "repeats": args.repeats, "warmup_steps": args.warmup_steps}
    print(f"in-process loop (simulator + features + learner), {args.steps} steps x {args.repeats} repeats, interleaved, "
          f"each algorithm after an untimed run of {args.warmup_steps} steps:")
    for alg, r in results["inprocess"].items():
        print(f"  {alg:10s} median {r['median']:>9,.0f} steps/s  (min {r['min']:,.0f}, max {r['max']:,.0f})")
    ratio = results["inprocess"]["pv"]["median"] / results["inprocess"]["qlearning"]["median"]
    results["pv_over_qlearning"] = ratio
    print(f"  ratio PV / Q-learning: {ratio:.2f}")
    results["pv_phases_us"] = bench_pv_phases(args.steps)
    print("PV per-step cost by phase (us): " + ", ".join(f"{k} {v}" for k, v in results["pv_phases_us"].items()))
    results["memory_values"] = memory_values()
    print("values stored: " + ", ".join(f"{k} {v:,}" for k, v in results["memory_values"].items()))
    mj = results["mujoco"] = bench_mujoco(args.mujoco_steps, args.repeats)
    print(f"MuJoCo hexapod, lockstep physics (no ROS), {args.mujoco_steps} steps x {args.repeats}: "
          f"tripod gait {mj['tripod gait']['median']:,.0f} control steps/s, random commands "
          f"{mj['random commands']['median']:,.0f} ({mj['physics_steps_per_control_step']} physics steps of "
          f"{mj['physics_seconds_per_control_step']:.2f} s per executed control step)")
    if args.ros_steps:
        results.update(bench_ros(args.ros_steps, args.domain_id))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    if args.markdown:
        Path(args.markdown).write_text(markdown(results))
        print(f"wrote {args.markdown}")
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``bench`` on the pv-gait command line."""
    from pv_gait.tools.args import add_domain_id_argument, nonnegative_int, positive_int

    p = sub.add_parser("bench", help="measure steps/s of every algorithm in the same run")
    p.add_argument("--steps", type=positive_int, default=20000, help="steps per run (default 20000)")
    p.add_argument("--repeats", type=positive_int, default=5, help="runs per algorithm (default 5)")
    p.add_argument("--warmup-steps", type=nonnegative_int, default=1000,
                   help="untimed steps per algorithm before the timed runs, which compile PR's kernels (default 1000)")
    p.add_argument("--mujoco-steps", type=positive_int, default=400, help="MuJoCo control steps per run (default 400)")
    p.add_argument("--ros-steps", type=nonnegative_int, default=3000, help="steps of the ROS loop case (0: skip it; default 3000)")
    add_domain_id_argument(p, " of the ROS cases")
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.add_argument("--markdown", help="also write a markdown report (docs/benchmarks.md)")
    p.set_defaults(func=cmd_bench)
