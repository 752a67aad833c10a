"""``pv-gait analyze``: what a recorded run shows, from the bag alone: learning curve, gait, summary.

The bag is read into the run's step log (:func:`pv_gait.ros.bag.reading.load_run`),
whose rewards are the learner's own and whose summary is the one of every run.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from hexapod_sim.model import LEGS
from pv_gait.core.gait import describe_pattern
from pv_gait.core.steplog import StepLog
from pv_gait.ros.bag.reading import leg_states, load_run
from pv_gait.ros.bag.rosbag import BagError

# -- analysis outputs ----------------------------------------------------------------------

def window_means(values: np.ndarray, window: int) -> np.ndarray:
    """Means over consecutive windows (the last one may be shorter)."""
    return np.array([values[i : i + window].mean() for i in range(0, len(values), window)])


def plot_learning_curve(steps: np.ndarray, rewards: np.ndarray, window: int, path: Path) -> None:
    """Average reward per window vs step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    means = window_means(rewards, window)
    x = [steps[min(i + window, len(steps)) - 1] for i in range(0, len(steps), window)]
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    ax.plot(x, means, marker="o", markersize=3)
    ax.axhline(25, color="grey", linestyle="--", linewidth=0.8, label="optimum (25)")
    ax.set_xlabel("step")
    ax.set_ylabel(f"average reward per {window} steps")
    ax.set_title("Learning curve (from the bag)", fontsize=10)
    ax.set_ylim(-50, 30)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_gait_diagram(run: StepLog, windows: list[tuple[int, int]], path: Path) -> None:
    """Legs on the vertical axis, steps on the horizontal; a bar wherever a leg is in the air."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(windows), 1, figsize=(9, 2.2 * len(windows)), dpi=110, squeeze=False)
    for ax, (lo, hi) in zip(axes[:, 0], windows):
        for row, leg in enumerate(LEGS):
            spans = [(k, 1) for k in range(lo, hi) if k in run.in_air and run.in_air[k][row]]
            color = "tab:blue" if leg in ("L1", "R2", "L3") else "tab:orange"
            ax.broken_barh(spans, (row - 0.4, 0.8), color=color)
        ax.set_yticks(range(len(LEGS)), LEGS)
        ax.invert_yaxis()
        ax.set_xlim(lo, hi)
        ax.set_xlabel("step")
        ax.set_title(f"swing phases (leg in the air), steps {lo}-{hi}; blue: tripod (L1,R2,L3), orange: (R1,L2,R3)", fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def render_animation(run: StepLog, legs: dict, steps: list[int], path: Path, fps: float = 5.0) -> int:
    """A top view of the robot walking through ``steps`` (GIF via matplotlib's Pillow writer),
    drawn from the measured leg states ``legs`` and the odometry of ``run`` with the viewer's
    geometry (hexapod_sim.scene): body, legs, feet (filled: supporting, hollow: in the air),
    support polygon and centre of mass (green inside the support, red outside), the view
    following the body. Returns the number of frames."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    from hexapod_sim.scene import scene

    frames = [k for k in steps if k in legs and k in run.odometry]
    if not frames:
        raise BagError("no step of the animation has both joint states and odometry in the bag")
    fig, ax = plt.subplots(figsize=(5.0, 3.4), dpi=90)

    def draw(k: int) -> None:
        ax.clear()
        view = scene(legs[k].alpha, legs[k].foot_force, run.odometry[k])
        x0 = view.body[0]
        if len(view.support) >= 3:
            ax.add_patch(plt.Polygon(view.support, closed=True, alpha=0.25, color="tab:blue", zorder=0))
        ax.add_patch(plt.Rectangle((x0 - 0.085, -0.02), 0.17, 0.04, fill=False, edgecolor="0.35", linewidth=1.5,
                                   zorder=1))
        for j, name in enumerate(LEGS):
            color = "tab:green" if view.on_ground[j] else "tab:orange"
            ax.plot(*zip(view.hips[j][:2], view.feet[j][:2]), color=color, linewidth=2, zorder=2)
            ax.plot(*view.feet[j][:2], "o", markersize=8, color=color, zorder=3,
                    markerfacecolor=color if view.on_ground[j] else "white")
            ax.annotate(name, view.feet[j][:2], textcoords="offset points",
                        xytext=(0, 7 if view.feet[j][1] > 0 else -12), ha="center", fontsize=6)
        ax.plot(x0, 0.0, "X", markersize=9, color="tab:green" if view.com_inside else "tab:red", zorder=4)
        vetoed = " - vetoed" if run.vetoed.get(k) else ""
        ax.set_title(f"step {k}: {run.odometry[k]:.3f} m{vetoed}", fontsize=8)
        ax.set_xlim(x0 - 0.13, x0 + 0.13)
        ax.set_ylim(-0.07, 0.07)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m, odom)", fontsize=7)
        ax.tick_params(labelsize=6)

    animation = FuncAnimation(fig, draw, frames=frames, repeat=False)
    animation.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return len(frames)


def analyze(bag: "str | Path", out: "str | Path", window: "int | None" = None, gait_window: int = 60,
            animation_steps: int = 40) -> dict:
    """Write learning_curve.png/.csv, gait.png, gait.gif (the last ``animation_steps`` steps,
    0: none) and summary.json/.md for a bag; return the summary."""
    run = load_run(bag)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    steps, rewards = run.rewards()
    if rewards.size == 0:
        raise BagError(f"{bag} has no complete step to analyse")
    window = window or max(10, min(1000, rewards.size // 20))
    with (out / "learning_curve.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["window_end_step", "average_reward", "steps_in_window"])
        for i in range(0, rewards.size, window):
            chunk = rewards[i : i + window]
            writer.writerow([int(steps[i + chunk.size - 1]), f"{chunk.mean():.4f}", chunk.size])
    plot_learning_curve(steps, rewards, window, out / "learning_curve.png")
    last = run.last_step
    windows = [(0, min(gait_window, last)), (max(0, last - gait_window), last)]
    plot_gait_diagram(run, windows, out / "gait.png")
    frames = 0
    if animation_steps:
        first = max(0, last - animation_steps + 1)
        frames = render_animation(run, leg_states(bag, first, last), list(range(first, last + 1)), out / "gait.gif")
    result = run.summary(window)
    summary = {
        "bag": str(bag),
        "steps": last,
        "window": window,
        "average_reward_per_window": [round(float(m), 3) for m in window_means(rewards, window)],
        "final_average_reward": round(result.final_average, 3),
        "average_reward": round(result.average, 3),
        "vetoed": result.vetoes,
        "dominant_pattern": [[name, round(share, 3)] for name, share in result.pattern],
        "tripod_gait": result.tripod,
        "messages_rejected": run.rejected,
        "animation_frames": frames,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    lines = [f"# Run analysis: {bag}", "", f"- steps: {summary['steps']}",
             f"- final average reward (last {window} steps): {summary['final_average_reward']} (whole run {summary['average_reward']}; optimum 25)",
             f"- commands vetoed as unstable: {summary['vetoed']}",
             "- dominant leg sets over the last window: " + describe_pattern(summary["dominant_pattern"]),
             f"- tripod gait: {'yes' if summary['tripod_gait'] else 'no'}",
             f"- average reward per {window}-step window: " + " ".join(f"{m:.1f}" for m in summary["average_reward_per_window"]),
             "", "![learning curve](learning_curve.png)", "", "![gait diagram](gait.png)", ""]
    if frames:
        lines += [f"![the last {frames} steps](gait.gif)", ""]
    (out / "summary.md").write_text("\n".join(lines))
    return summary
