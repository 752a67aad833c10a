"""``pv-gait experiment physics``: learning to walk the MuJoCo hexapod through ROS, and transfer.

Every run is the real node graph (robot node, feature detector, learner,
recorder as separate processes, lockstep), analysed from its bag alone:

1. from scratch, per seed: the kinematic simulator and the physics bridge,
   side by side (final average reward, the learned gait from the bag);
2. transfer: the learner's checkpoint from the best kinematic run is loaded
   into a learner on the physics robot, first acting greedily without
   learning, then learning on from it.

Writes physics.json, physics.md and each run's analysis (learning curve,
gait diagram) into the output directory.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path
from typing import Any

from pv_gait import bringup
from pv_gait.bag.analysis import analyze
from pv_gait.gait import describe_pattern
from pv_gait.params import config_dir


def graph_run(name: str, robot: str, seed: int, steps: int, out: Path, domain_id: int,
              learner: "dict[str, object] | None" = None, algorithm: str = "pv") -> dict[str, Any]:
    """One recorded lockstep run of the node graph; its bag analysis (summary) plus wall-clock seconds
    and the bag's path. ``learner``: extra parameters of the learner node."""
    run_dir = out / name
    log_dir = run_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    bag = run_dir / "bag"
    if bag.exists():
        shutil.rmtree(bag)
    env = bringup.ros_environment(domain_id)
    processes = bringup.graph_processes(config_dir() / "paper.yaml", seed, algorithm, steps, "lockstep", env, log_dir,
                                        bag, robot=robot, learner=learner)
    args = argparse.Namespace(quiet=True, max_restarts=0, stall_timeout=60.0)
    start = time.perf_counter()
    try:
        bringup.watch(args, processes, steps, env)
    finally:
        codes = bringup.stop_graph(processes)
    seconds = time.perf_counter() - start
    bad = {k: v for k, v in codes.items() if v not in (0, None)}
    if bad:
        raise RuntimeError(f"{name}: nodes exited with {bad}; logs in {log_dir}")
    summary = analyze(bag, run_dir / "analysis")
    if robot == "hexapod_mujoco":
        summary["snapshot"] = last_step_snapshot(bag, run_dir / "analysis" / "snapshot.png")
    summary.update({"name": name, "robot": robot, "seed": seed, "seconds": round(seconds, 1),
                    "steps_per_s": round(steps / seconds, 1), "checkpoint": str(log_dir / "learner.npz"),
                    "bag": str(bag)})
    return summary


def last_step_snapshot(bag: Path, path: Path) -> str:
    """A rendering of the physics robot in the joint angles of the bag's last step (its path),
    or why offscreen rendering is not available."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from hexapod_sim.mujoco_render import snapshot
    from pv_gait.bag.rosbag import read_messages
    from pv_gait.ros import contract

    last = None
    for m in read_messages(bag, {contract.JOINT_STATES}):
        last = m
    if last is None:
        return "no joint states in the bag"
    legs = contract.parse_joint_states(deserialize_message(last.data, JointState))
    problem = snapshot(legs.alpha, legs.lift, path)
    return str(path) if problem is None else f"not rendered: {problem}"


def run_physics(seeds: int, steps: int, transfer_steps: int, out: Path, domain_id: int) -> dict[str, Any]:
    """The from-scratch comparison over ``seeds`` seeds and the transfer from seed 0."""
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for seed in range(seeds):
        for robot in ("hexapod_sim", "hexapod_mujoco"):
            runs.append(graph_run(f"{robot}_seed{seed}", robot, seed, steps, out, domain_id))
            print(f"  {robot} seed {seed}: final {runs[-1]['final_average_reward']}, tripod {runs[-1]['tripod_gait']}, "
                  f"{runs[-1]['dominant_pattern']}", flush=True)
    # The best kinematic run's learner (by its final average) is the one transferred.
    best = max((r for r in runs if r["robot"] == "hexapod_sim"), key=lambda r: r["final_average_reward"])
    source = Path(best["checkpoint"])
    transfer = []
    for name, learn in (("transfer_frozen", False), ("transfer_learning", True)):
        checkpoint = out / name / "learner.npz"
        checkpoint.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, checkpoint)
        transfer.append(graph_run(name, "hexapod_mujoco", 100, transfer_steps, out, domain_id,
                                  learner={"checkpoint": str(checkpoint), "resume": True, "learn": learn}))
        print(f"  {name}: final {transfer[-1]['final_average_reward']}, whole run {transfer[-1]['average_reward']}", flush=True)
    report = {"seeds": seeds, "steps": steps, "transfer_steps": transfer_steps, "runs": runs, "transfer": transfer,
              "transfer_source": best["name"]}
    (out / "physics.json").write_text(json.dumps(report, indent=1) + "\n")
    (out / "physics.md").write_text(markdown(report))
    return report


def markdown(report: dict[str, Any]) -> str:
    """physics.md."""
    lines = ["# Learning to walk the physics hexapod through ROS", "",
             f"`pv-gait experiment physics`: {report['seeds']} seeds x {report['steps']:,} lockstep steps per robot, "
             "PV with the paper's parameters, the unchanged feature detector and learner nodes; each figure from the "
             "run's bag (final = the last window of the bag analysis).", "",
             "| robot | seed | final average | whole run | vetoed | dominant leg sets (last window) | tripod | steps/s |",
             "|---|---:|---:|---:|---:|---|---|---:|"]
    for r in report["runs"]:
        pattern = describe_pattern(r["dominant_pattern"])
        lines.append(f"| {r['robot']} | {r['seed']} | {r['final_average_reward']:.2f} | {r['average_reward']:.2f} | "
                     f"{r['vetoed']} | {pattern} | {'yes' if r['tripod_gait'] else 'no'} | {r['steps_per_s']:.0f} |")
    lines += ["", f"Transfer: the checkpoint of `{report['transfer_source']}` (the best kinematic run) on the physics "
              f"robot, {report['transfer_steps']:,} steps each (new postures from seed 100):", "",
              "| run | final average | whole run | vetoed | dominant leg sets | tripod |", "|---|---:|---:|---:|---|---|"]
    for r in report["transfer"]:
        pattern = describe_pattern(r["dominant_pattern"])
        lines.append(f"| {r['name']} | {r['final_average_reward']:.2f} | {r['average_reward']:.2f} | {r['vetoed']} | "
                     f"{pattern} | {'yes' if r['tripod_gait'] else 'no'} |")
    lines += ["", "Gait diagrams: `<run>/analysis/gait.png` beside this file.", ""]
    return "\n".join(lines)
