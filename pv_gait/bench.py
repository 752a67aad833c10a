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

import numpy as np

from pv_gait.runner import ALGORITHMS, run
from pv_gait.task import TaskConfig


def bench_inprocess(steps: int, repeats: int, n_irrelevant: int = 0) -> dict[str, dict[str, float]]:
    """Median and range of steps/s of simulator + features + learner, per algorithm."""
    rates: dict[str, list[float]] = {alg: [] for alg in ALGORITHMS}
    task = TaskConfig(n_irrelevant=n_irrelevant)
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
    from pv_gait.bringup import NodeProcess
    from pv_gait.ros.pingpong import ping

    echo = NodeProcess("pong", [sys.executable, "-m", "pv_gait.ros.pingpong"], env, log_dir / "pong.log")
    echo.start()
    try:
        rtts = ping(round_trips)
    finally:
        echo.stop()
    return {"round_trips_per_s": float(len(rtts) / rtts.sum()), **_quantiles(rtts)}


def bench_ros_loop(steps: int, algorithm: str, env: dict[str, str], log_dir: Path, warmup: int = 200) -> dict[str, float]:
    """Lockstep loop through the three node processes: steps/s and per-step latency.

    A watcher in this process records when each step's odometry arrives; the
    per-step latency is the interval between consecutive steps (one full
    robot -> features -> learner -> robot cycle).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from pv_gait.bringup import graph_processes, start_graph
    from pv_gait.params import config_dir
    from pv_gait.ros import contract
    from pv_gait.ros.node_support import subscription

    processes = graph_processes(config_dir() / "paper.yaml", 0, algorithm, steps + warmup, "lockstep", env, log_dir)
    arrivals: dict[int, float] = {}
    rclpy.init()
    node = Node("pv_gait_bench_watch")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    subscription(node, contract.ODOMETRY, lambda m: arrivals.setdefault(contract.stamp_step(m.header.stamp), time.perf_counter()))
    deadline = time.monotonic() + 120 + steps / 50
    try:
        start_graph(processes, lambda: executor.spin_once(timeout_sec=0.05), lambda: 0 in arrivals)
        while len(arrivals) <= steps + warmup and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            if not all(p.alive for p in processes) and len(arrivals) <= steps + warmup:
                raise RuntimeError(f"a node exited during the benchmark; logs in {log_dir}")
    finally:
        for p in processes:
            p.stop()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    times = np.array([arrivals[k] for k in range(warmup, steps + warmup + 1) if k in arrivals])
    if times.size < steps // 2:
        raise RuntimeError(f"only {times.size} steps arrived; logs in {log_dir}")
    gaps = np.diff(times)
    return {"steps": int(gaps.size), "steps_per_s": float(gaps.size / (times[-1] - times[0])), **_quantiles(gaps)}


def cmd_bench(args: argparse.Namespace) -> int:
    """``pv-gait bench``."""
    results: dict = {"inprocess": bench_inprocess(args.steps, args.repeats), "steps": args.steps, "repeats": args.repeats}
    print(f"in-process loop (simulator + features + learner), {args.steps} steps x {args.repeats} repeats, interleaved:")
    for alg, r in results["inprocess"].items():
        print(f"  {alg:10s} median {r['median']:>9,.0f} steps/s  (min {r['min']:,.0f}, max {r['max']:,.0f})")
    ratio = results["inprocess"]["pv"]["median"] / results["inprocess"]["qlearning"]["median"]
    results["pv_over_qlearning"] = ratio
    print(f"  ratio PV / Q-learning: {ratio:.2f}")
    if args.ros_steps:
        from pv_gait.bringup import ros_environment

        env = ros_environment(args.domain_id)
        os.environ.update({k: v for k, v in env.items() if k.startswith("ROS_")})
        log_dir = Path(tempfile.mkdtemp(prefix="pv_gait_bench_"))
        results["ros_pingpong"] = bench_pingpong(args.ros_steps, env, log_dir)
        results["ros_loop"] = {alg: bench_ros_loop(args.ros_steps, alg, env, log_dir) for alg in ("pv", "handcoded")}
        pp = results["ros_pingpong"]
        print(f"ROS (3 node processes, lockstep, {args.ros_steps} steps; node logs in {log_dir}):")
        print(f"  bare 2-process rclpy ping-pong: {pp['round_trips_per_s']:,.0f} round trips/s, "
              f"p50 {pp['p50_ms']:.2f} ms, p99 {pp['p99_ms']:.2f} ms")
        for alg, r in results["ros_loop"].items():
            print(f"  loop with {alg:9s}: {r['steps_per_s']:,.0f} steps/s, p50 {r['p50_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms "
                  f"({r['steps_per_s'] / pp['round_trips_per_s']:.2f} of the ping-pong rate)")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``bench`` on the pv-gait command line."""
    from pv_gait.cli import _positive_int

    p = sub.add_parser("bench", help="measure steps/s of every algorithm in the same run")
    p.add_argument("--steps", type=_positive_int, default=20000, help="steps per run (default 20000)")
    p.add_argument("--repeats", type=_positive_int, default=5, help="runs per algorithm (default 5)")
    p.add_argument("--ros-steps", type=int, default=3000, help="steps of the ROS loop case (0: skip it; default 3000)")
    p.add_argument("--domain-id", type=int, choices=range(0, 102), metavar="0..101",
                   default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0), help="ROS_DOMAIN_ID of the ROS cases")
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.set_defaults(func=cmd_bench)
