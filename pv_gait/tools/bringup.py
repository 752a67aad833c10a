"""``pv-gait bringup``: the three nodes as separate processes, watched until done.

Runs the graph through :class:`pv_gait.ros.graph.GraphRun` (the stand-in for a
launch file), shows a progress bar with the running average reward, stops after
N steps or on Ctrl-C, and prints the step log's summary.

The watcher is an ordinary subscriber of the robot-side topics: it computes
the reward exactly as the learner does (contract + pv_gait.core.task), so the
summary needs nothing the robot would not publish.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pv_gait.core.params import config_dir, load_params
from pv_gait.ros.graph import ROBOT_NODES, GraphConfig, GraphRun
from pv_gait.tools.args import graph_run_options, graph_steps, nonnegative_int, positive_int


def cmd_bringup(args: argparse.Namespace) -> int:
    """``pv-gait bringup``."""
    params_file = Path(args.params_file) if args.params_file else config_dir() / "paper.yaml"
    params = load_params(params_file)  # validated here: a bad file fails before any process starts
    algorithm = args.algorithm or params.algorithm
    seed = params.seed if args.seed is None else args.seed
    stamp = time.strftime("%Y%m%d-%H%M%S")
    log_dir = Path(args.log_dir or Path(".ros") / "bringup" / stamp)
    if not args.no_record and Path(args.runs_dir).exists() and not Path(args.runs_dir).is_dir():
        raise ValueError(f"--runs-dir {args.runs_dir} is not a directory")
    config = GraphConfig(steps=args.steps, log_dir=log_dir, seed=seed, algorithm=algorithm, params_file=params_file,
                         mode=args.mode, robot=ROBOT_NODES[args.robot], domain_id=args.domain_id,
                         record=None if args.no_record else Path(args.runs_dir) / stamp, max_restarts=args.max_restarts,
                         stall_timeout=args.stall_timeout, heal_after=args.heal_after or None, progress=not args.quiet,
                         composed=args.composed)
    graph = GraphRun(config)
    layout = "one container process" if args.composed else "one process per node"
    print(f"pv-gait bringup: {algorithm}, seed {seed}, {args.steps} steps, {args.mode} mode, {config.robot} "
          f"({layout}), "
          f"ROS_DOMAIN_ID={graph.env.get('ROS_DOMAIN_ID', '0')}, node logs in {log_dir}")
    status, followed = 0, False
    try:
        with graph:
            graph.follow()
            followed = True
    except RuntimeError as exc:
        print(f"pv-gait bringup: error: {exc}", file=sys.stderr)
        status = 1
    if followed:
        summary = graph.log.summary(args.window)
        for line in summary.lines() if summary is not None else ["no complete step was observed"]:
            print(line)
    print("node exit codes: " + ", ".join(f"{k} {v}" for k, v in graph.codes.items()))
    if followed:
        print("faults: " + ("; ".join(graph.events) if graph.events else "none"))
    for line, readable in graph.bags():
        if not followed and _remove_if_empty(readable):
            print(f"bag: {readable} held no step of the robot; removed (the run failed before its first step)")
        else:
            print(line)
    return status or (1 if graph.failed_nodes else 0)


def _remove_if_empty(bag: "Path | None") -> bool:
    """Remove a bag (and the interrupted part it was recovered from) that holds no step of the
    robot (no odometry: at most the nodes' /diagnostics of a start that failed)."""
    import shutil

    from pv_gait.ros import contract
    from pv_gait.ros.bag.rosbag import BagError, bag_info

    if bag is None:
        return False
    try:
        counts = {t["topic_metadata"]["name"]: int(t["message_count"])
                  for t in bag_info(bag).get("topics_with_message_count", [])}
    except (BagError, KeyError, TypeError, ValueError):
        return False
    if counts.get(contract.ODOMETRY, 0) > 0:
        return False
    for directory in {bag, bag.with_name(bag.name.removesuffix("_recovered"))}:
        shutil.rmtree(directory, ignore_errors=True)
    return True


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``bringup`` on the pv-gait command line."""
    from pv_gait.core.learners import ALGORITHMS

    p = sub.add_parser("bringup", parents=[graph_run_options("bringup", stall_timeout=30.0)],
                       help="run the three nodes as separate processes and watch them learn")
    p.add_argument("--steps", type=graph_steps, default=20000, help="control steps (default 20000)")
    p.add_argument("--algorithm", choices=ALGORITHMS, help="learner (default: from the parameter file)")
    p.add_argument("--params-file", help="ROS 2 parameter file for all nodes (default: config/paper.yaml)")
    p.add_argument("--seed", type=nonnegative_int, help="seed of every node (default: from the parameter file)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="robot stepping (default lockstep)")
    p.add_argument("--robot", choices=tuple(ROBOT_NODES), default="kinematic",
                   help="robot side: the kinematic simulator (hexapod_sim) or the MuJoCo physics bridge (hexapod_mujoco)")
    p.add_argument("--window", type=positive_int, default=1000, help="steps of the final average (default 1000)")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument("--composed", action="store_true",
                   help="run robot, feature detector and learner in one container process (pv_gait.ros.container): "
                        "the same topics, delivered between the three in process (pv_gait.ros.intra_process): about 3 times "
                        "the lockstep rate (docs/benchmarks.md); a crash then restarts all three")
    p.set_defaults(func=cmd_bringup)
