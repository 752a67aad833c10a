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

import json
import shutil
import time
from pathlib import Path
from typing import Any

from pv_gait.core.gait import describe_pattern
from pv_gait.ros.graph import GraphConfig, GraphRun
from pv_gait.tools.analyze import analyze
from pv_gait.tools.report import markdown_table


def graph_run(name: str, robot: str, seed: int, steps: int, out: Path, domain_id: int,
              learner: "dict[str, object] | None" = None, algorithm: str = "pv") -> dict[str, Any]:
    """One recorded lockstep run of the node graph; its bag analysis (summary) plus wall-clock seconds
    and the bag's path. ``learner``: extra parameters of the learner node."""
    run_dir = out / name
    bag = run_dir / "bag"
    if bag.exists():
        shutil.rmtree(bag)
    config = GraphConfig(steps=steps, log_dir=run_dir / "logs", seed=seed, algorithm=algorithm, robot=robot,
                         domain_id=domain_id, record=bag, learner=learner or {}, max_restarts=0, stall_timeout=60.0)
    start = time.perf_counter()
    with GraphRun(config) as graph:
        graph.follow()
    seconds = time.perf_counter() - start
    if graph.failed_nodes:
        raise RuntimeError(f"{name}: nodes exited with {graph.failed_nodes}; logs in {config.log_dir}")
    summary = analyze(bag, run_dir / "analysis")
    if robot == "hexapod_mujoco":
        summary["snapshot"] = last_step_snapshot(bag, run_dir / "analysis" / "snapshot.png")
    summary.update({"name": name, "robot": robot, "seed": seed, "seconds": round(seconds, 1),
                    "steps_per_s": round(steps / seconds, 1), "checkpoint": str(config.log_dir / "learner.npz"),
                    "bag": str(bag)})
    return summary


def last_step_snapshot(bag: Path, path: Path) -> str:
    """A rendering of the physics robot in the joint angles of the bag's last step (its path),
    or why offscreen rendering is not available."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from hexapod_sim.mujoco_render import snapshot
    from pv_gait.ros import contract
    from pv_gait.ros.bag.rosbag import read_messages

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
             "run's bag (final = the last window of the bag analysis).", ""]
    lines += markdown_table(
        ("robot", "seed", "final average", "whole run", "vetoed", "dominant leg sets (last window)", "tripod", "steps/s"),
        [(r["robot"], r["seed"], f"{r['final_average_reward']:.2f}", f"{r['average_reward']:.2f}", r["vetoed"],
          describe_pattern(r["dominant_pattern"]), "yes" if r["tripod_gait"] else "no", f"{r['steps_per_s']:.0f}")
         for r in report["runs"]], "lrrrrllr")
    lines += ["", f"Transfer: the checkpoint of `{report['transfer_source']}` (the best kinematic run) on the physics "
              f"robot, {report['transfer_steps']:,} steps each (new postures from seed 100):", ""]
    lines += markdown_table(
        ("run", "final average", "whole run", "vetoed", "dominant leg sets", "tripod"),
        [(r["name"], f"{r['final_average_reward']:.2f}", f"{r['average_reward']:.2f}", r["vetoed"],
          describe_pattern(r["dominant_pattern"]), "yes" if r["tripod_gait"] else "no") for r in report["transfer"]],
        "lrrrll")
    lines += ["", "Gait diagrams: `<run>/analysis/gait.png` beside this file.", ""]
    return "\n".join(lines)
