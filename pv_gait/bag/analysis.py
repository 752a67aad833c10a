"""What a recorded run shows, from the bag alone: rewards, gait, learned transitions.

The messages are decoded with rclpy's deserializer and read with the
contract's parsers, and the reward is computed with the same function as the
learner (odometry difference, -50 when vetoed), so the numbers are the run's
own.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexapod_sim.model import LEGS
from pv_gait.bag.rosbag import BagError, read_messages
from pv_gait.gait import describe_pattern, dominant_pattern, is_tripod_gait
from pv_gait.task import reward_from_odometry


@dataclass
class RecordedRun:
    """Per-step content of a bag: step k -> what the robot reported and the command answering it."""

    odometry: dict[int, float] = field(default_factory=dict)
    vetoed: dict[int, bool] = field(default_factory=dict)
    episode_start: dict[int, bool] = field(default_factory=dict)
    in_air: dict[int, np.ndarray] = field(default_factory=dict)
    features: dict[int, np.ndarray] = field(default_factory=dict)
    feature_names: tuple[str, ...] = ()
    actions: dict[int, int] = field(default_factory=dict)
    rejected: int = 0

    @property
    def steps(self) -> int:
        """Number of executed control steps (the last step index observed)."""
        return max(self.odometry, default=0)

    def rewards(self) -> tuple[np.ndarray, np.ndarray]:
        """(step k, reward of the command of step k - 1) for every k with both reports."""
        ks = [k for k in sorted(self.odometry) if k >= 1 and k - 1 in self.odometry and k in self.vetoed]
        return np.array(ks, dtype=np.int64), np.array(
            [reward_from_odometry(self.odometry[k - 1], self.odometry[k], self.vetoed[k]) for k in ks])

    def transitions(self) -> list[tuple[np.ndarray, int, float, np.ndarray]]:
        """(features_k, action_k, reward, features_k+1) for every recorded transition,
        episode starts excluded (the learner would not learn them either)."""
        return [t[:4] for t in self.transitions_with_next_action()]

    def transitions_with_next_action(self) -> list[tuple[np.ndarray, int, float, np.ndarray, "int | None"]]:
        """As :meth:`transitions`, plus the action the recorded controller took at k+1
        (None if it was not recorded): what a policy-evaluation target bootstraps on."""
        out = []
        for k in sorted(self.actions):
            nxt = k + 1
            if (k in self.features and nxt in self.features and nxt in self.odometry and k in self.odometry
                    and nxt in self.vetoed and not self.episode_start.get(nxt, False)):
                r = reward_from_odometry(self.odometry[k], self.odometry[nxt], self.vetoed[nxt])
                out.append((self.features[k], self.actions[k], r, self.features[nxt], self.actions.get(nxt)))
        return out


def load_run(bag: "str | Path") -> RecordedRun:
    """Decode the contract topics of a bag into a RecordedRun (first message of a step wins)."""
    from rclpy.serialization import deserialize_message

    from pv_gait.ros import contract

    run = RecordedRun()
    topics = {contract.ODOMETRY, contract.STABILITY, contract.JOINT_STATES, contract.LEG_COMMANDS, contract.FEATURES}
    found = False
    for item in read_messages(bag, topics):
        found = True
        try:
            msg = deserialize_message(item.data, contract.TOPIC_TYPES[item.topic])
            if item.topic == contract.ODOMETRY:
                step, x = contract.parse_odometry(msg)
                run.odometry.setdefault(step, x)
            elif item.topic == contract.STABILITY:
                report = contract.parse_stability(msg)
                run.vetoed.setdefault(report.step, report.vetoed)
                run.episode_start.setdefault(report.step, report.episode_start)
            elif item.topic == contract.JOINT_STATES:
                legs = contract.parse_joint_states(msg)
                run.in_air.setdefault(legs.step, legs.in_air)
            elif item.topic == contract.LEG_COMMANDS:
                step, action = contract.parse_command(msg)
                run.actions.setdefault(step, action)
            else:
                if not run.feature_names:
                    run.feature_names = tuple(msg.name)
                step, values = contract.parse_features(msg, run.feature_names)
                run.features.setdefault(step, values)
        except (contract.ContractError, ValueError, TypeError, AttributeError):
            run.rejected += 1
    if not found:
        raise BagError(f"{bag} holds none of the pv_gait topics")
    return run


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


def plot_gait_diagram(run: RecordedRun, windows: list[tuple[int, int]], path: Path) -> None:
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


def analyze(bag: "str | Path", out: "str | Path", window: "int | None" = None, gait_window: int = 60) -> dict:
    """Write learning_curve.png/.csv, gait.png and summary.json/.md for a bag; return the summary."""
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
    last = run.steps
    windows = [(0, min(gait_window, last)), (max(0, last - gait_window), last)]
    plot_gait_diagram(run, windows, out / "gait.png")
    tail_steps = [k for k in sorted(run.actions) if k >= last - window]
    tail_actions = np.array([run.actions[k] for k in tail_steps], dtype=np.int64)
    tail_vetoed = np.array([run.vetoed.get(k + 1, False) for k in tail_steps])
    summary = {
        "bag": str(bag),
        "steps": last,
        "window": window,
        "average_reward_per_window": [round(float(m), 3) for m in window_means(rewards, window)],
        "final_average_reward": round(float(rewards[-window:].mean()), 3),
        "average_reward": round(float(rewards.mean()), 3),
        "vetoed": int(sum(run.vetoed.get(k, False) for k in range(1, last + 1))),
        "dominant_pattern": [[name, round(share, 3)] for name, share in dominant_pattern(tail_actions, tail_vetoed)],
        "tripod_gait": bool(is_tripod_gait(tail_actions, tail_vetoed)),
        "messages_rejected": run.rejected,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    lines = [f"# Run analysis: {bag}", "", f"- steps: {summary['steps']}",
             f"- final average reward (last {window} steps): {summary['final_average_reward']} (whole run {summary['average_reward']}; optimum 25)",
             f"- commands vetoed as unstable: {summary['vetoed']}",
             "- dominant leg sets over the last window: " + describe_pattern(summary["dominant_pattern"]),
             f"- tripod gait: {'yes' if summary['tripod_gait'] else 'no'}",
             f"- average reward per {window}-step window: " + " ".join(f"{m:.1f}" for m in summary["average_reward_per_window"]),
             "", "![learning curve](learning_curve.png)", "", "![gait diagram](gait.png)", ""]
    (out / "summary.md").write_text("\n".join(lines))
    return summary
