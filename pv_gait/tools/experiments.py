"""The paper's experiments (Section 4.2): Figures 4, 5, 6, the memory comparison, and pr with irrelevant sensors.

``pv-gait experiment {fig4,fig5,fig6,sensors,memory,all}`` runs every (experiment,
algorithm, seed) in parallel processes, each deterministic per seed, and
writes curves.csv, one PNG per figure, summary.json and summary.md.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.arms import BIN, CROSSING_WINDOW, FINAL_FRACTION, Arm, ArmRun, final_means, run_arm, steps_to_90pct
from pv_gait.core.learners import PRConfig, PVConfig, make_learner
from pv_gait.core.stats import mean_ci95
from pv_gait.core.task import OPTIMAL_AVERAGE, TaskConfig
from pv_gait.tools.report import markdown_table, software_versions


def experiment_arms(name: str) -> list[Arm]:
    """The curves of each experiment."""
    k6 = TaskConfig(n_irrelevant=6)
    arms = {
        "fig4": [
            Arm("pv", "pv"),
            Arm("pr", "pr"),
            Arm("qlearning", "qlearning"),
            Arm("handcoded", "handcoded"),
            Arm("qlearning_10x", "qlearning", steps_factor=10),
        ],
        "fig5": [Arm("pv", "pv", task=k6), Arm("pr", "pr", task=k6), Arm("qlearning", "qlearning", task=k6)],
        "fig6": [Arm("pv", "pv"), Arm("pv_order1", "pv", pv=PVConfig(generate_views=False)),
                 Arm("pr", "pr"), Arm("pr_no_generation", "pr", pr=PRConfig(tau=0))],
        # Issue 13's robustness targets for pr: within 1.0 of K = 0 with K = 6 and 100 irrelevant features,
        # and with irrelevant features active at rates 0.1 and 0.9 (at K = 6, Figure 5's setting). In `all`,
        # pr_k0 and pr_k6 are Figure 4's and 5's pr runs (identical arms run once).
        "sensors": [Arm("pr_k0", "pr"), Arm("pr_k6", "pr", task=k6),
                    Arm("pr_k100", "pr", task=TaskConfig(n_irrelevant=100)),
                    Arm("pr_k6_rate0.1", "pr", task=TaskConfig(n_irrelevant=6, irrelevant_rate=0.1)),
                    Arm("pr_k6_rate0.9", "pr", task=TaskConfig(n_irrelevant=6, irrelevant_rate=0.9))],
    }
    if name not in arms:
        raise ValueError(f"unknown experiment {name!r}; choose from {sorted(arms)} or memory/all")
    return arms[name]


def memory_table() -> list[dict[str, Any]]:
    """Values stored by PV and Q-learning, with the paper's accounting, for K = 0 and 6."""
    rows = []
    for k in (0, 6):
        rng = np.random.default_rng(0)
        pv = make_learner("pv", k, rng).values_stored
        q = make_learner("qlearning", k, rng).values_stored
        rows.append({"n_irrelevant": k, "pv_values": pv, "qlearning_values": q, "ratio": pv / q})
    return rows


def summarise(runs: list[ArmRun], horizon: int) -> dict[str, dict[str, Any]]:
    """Per arm: final_mean, final_ci95, steps_to_90pct and the rest of summary.json."""
    out: dict[str, dict[str, Any]] = {}
    for label in dict.fromkeys(r.label for r in runs):
        group = sorted((r for r in runs if r.label == label), key=lambda r: r.seed)
        curves = np.stack([r.binned for r in group])
        mean, half = mean_ci95(final_means(curves))
        out[label] = {
            "steps": group[0].steps,
            "seeds": len(group),
            "final_mean": round(float(mean), 3),
            "final_ci95": None if np.isnan(half) else round(float(half), 3),
            "steps_to_90pct": steps_to_90pct(curves),
            "tripod_seeds": sum(r.tripod for r in group),
            "values_stored": group[0].values_stored,
            "vetoes_per_1000_steps": round(1000 * float(np.mean([r.vetoes / r.steps for r in group])), 2),
            "steps_per_second": round(float(np.median([r.steps / r.seconds for r in group]))),
        }
    return out


def write_curves(runs: list[ArmRun], path: Path, window: int, kept: "list[list[str]] | None" = None) -> None:
    """curves.csv: per experiment, arm and window, mean and 95% CI across seeds (after the ``kept``
    rows of other experiments)."""
    per = window // BIN
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["experiment", "algorithm", "step", "mean", "ci95_low", "ci95_high", "n_seeds"])
        writer.writerows(kept or [])
        keys = dict.fromkeys((r.experiment, r.label) for r in runs)
        for experiment, label in keys:
            curves = np.stack([r.binned for r in runs if r.experiment == experiment and r.label == label])
            usable = curves.shape[1] - curves.shape[1] % per
            windows = curves[:, :usable].reshape(curves.shape[0], -1, per).mean(axis=2)
            mean, half = mean_ci95(windows)
            for k in range(windows.shape[1]):
                h = 0.0 if np.isnan(half[k]) else half[k]
                writer.writerow([experiment, label, (k + 1) * window, f"{mean[k]:.4f}",
                                 f"{mean[k] - h:.4f}", f"{mean[k] + h:.4f}", curves.shape[0]])


TITLES = {
    "fig4": "Figure 4: partial views vs Q-learning vs hand-coded gait",
    "fig5": "Figure 5: with 6 irrelevant random features",
    "fig6": "Figure 6: with and without partial view generation",
    "sensors": "pr with irrelevant features: K = 0, 6, 100; rates 0.1, 0.5, 0.9",
}


def _plot_arms(ax, runs: list[ArmRun], labels: list[str], length: int, window: int) -> None:
    per = window // BIN
    for label in labels:
        curves = np.stack([r.binned for r in runs if r.label == label])
        usable = min(curves.shape[1], length // BIN)
        usable -= usable % per
        windows = curves[:, :usable].reshape(curves.shape[0], -1, per).mean(axis=2)
        mean, half = mean_ci95(windows)
        x = (np.arange(windows.shape[1]) + 1) * window
        line, = ax.plot(x, mean, label=label.replace("_", " "))
        if not np.all(np.isnan(half)):
            ax.fill_between(x, mean - half, mean + half, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.axhline(OPTIMAL_AVERAGE, color="grey", linestyle="--", linewidth=0.8, label="optimum (25)")
    ax.set_xlabel("steps")
    ax.set_ylim(-50, 30)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)


def plot_experiment(name: str, runs: list[ArmRun], horizon: int, path: Path, window: int) -> None:
    """One PNG in the style of the paper's plots: average reward per window vs steps, mean and 95% CI.

    Arms run longer than the horizon (Q-learning x10) get a panel of their own.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(r.label for r in runs))
    long_labels = [lb for lb in labels if next(r for r in runs if r.label == lb).steps > horizon]
    short_labels = [lb for lb in labels if lb not in long_labels]
    panels = 2 if long_labels else 1
    fig, axes = plt.subplots(1, panels, figsize=(7 * panels, 4.2), dpi=110, squeeze=False)
    _plot_arms(axes[0, 0], runs, short_labels, horizon, window)
    axes[0, 0].set_ylabel(f"average reward per {window} steps")
    axes[0, 0].set_title(TITLES.get(name, name), fontsize=10)
    if long_labels:
        length = max(r.steps for r in runs)
        _plot_arms(axes[0, 1], runs, long_labels, length, max(window, (length // 50) // BIN * BIN))
        axes[0, 1].set_title(f"Q-learning over {length // horizon}x the horizon", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _markdown(summary: dict[str, Any]) -> str:
    lines = ["# Experiment summary", "",
             f"Seeds: {summary['seeds']}; horizon: {summary['steps']} steps; final = last "
             f"{int(FINAL_FRACTION * 100)}% of each run; steps_to_90pct = first step at which the "
             f"{CROSSING_WINDOW}-step moving average of the mean curve reaches 22.5.", ""]
    for name, arms in summary["experiments"].items():
        lines += [f"## {name}", ""]
        lines += markdown_table(
            ("algorithm", "steps", "final_mean", "final_ci95", "steps_to_90pct", "tripod seeds", "values_stored",
             "vetoes/1000", "steps/s"),
            [(label, s["steps"], f"{s['final_mean']:.2f}", s["final_ci95"], s["steps_to_90pct"],
              f"{s['tripod_seeds']}/{s['seeds']}", f"{s['values_stored']:,}", s["vetoes_per_1000_steps"],
              f"{s['steps_per_second']:,}") for label, s in arms.items()], "lrrrrrrrr")
        lines.append("")
        if name == "sensors" and "pr_k0" in arms:
            base = arms["pr_k0"]["final_mean"]
            lines += [f"Final mean against pr_k0 ({base:.2f}; the target: within 1.0): "
                      + ", ".join(f"{label} {s['final_mean'] - base:+.2f}"
                                  for label, s in arms.items() if label != "pr_k0"), ""]
    if summary.get("memory"):
        lines += ["## memory", ""]
        lines += markdown_table(("K", "PV values", "Q-learning values", "ratio"),
                                [(row["n_irrelevant"], f"{row['pv_values']:,}", f"{row['qlearning_values']:,}", f"{row['ratio']:.4%}")
                                 for row in summary["memory"]], "rrrr")
        lines.append("")
    return "\n".join(lines)


def kept_results(out: Path, names: list[str], seeds: int, steps: int) -> tuple[dict[str, Any], list[list[str]]]:
    """(summary.json, curves.csv rows) of the experiments in ``out`` that are not in ``names``: what
    ``--update`` keeps. ValueError naming the file when it is missing, unreadable or made with other
    seeds or steps (its figures would not be comparable with the new ones)."""
    path = out / "summary.json"
    try:
        summary = json.loads(path.read_text())
        with (out / "curves.csv").open(newline="") as fh:
            rows = list(csv.reader(fh))[1:]
    except (OSError, ValueError) as exc:
        raise ValueError(f"--update needs the summary.json and curves.csv of an earlier run in {out}: {exc}") from None
    if not (isinstance(summary, dict) and isinstance(summary.get("experiments"), dict)
            and isinstance(summary.get("parameters"), dict)):
        raise ValueError(f"--update: {path} has no experiments and parameters")
    made_with = (summary.get("seeds"), summary.get("steps"))
    if made_with != (seeds, steps):
        raise ValueError(f"--update: {path} was made with {made_with[0]} seeds and {made_with[1]} steps, "
                         f"not {seeds} and {steps}")
    summary.setdefault("runs", [{"experiments": list(summary["experiments"]),
                                 "wall_clock_seconds": summary.get("wall_clock_seconds")}])
    for name in names:
        summary["experiments"].pop(name, None)
        summary["parameters"].pop(name, None)
    return summary, [row for row in rows if row and row[0] not in names]


def run_experiments(names: list[str], seeds: int, steps: int, jobs: int, out: Path, progress: bool = True,
                    update: bool = False) -> dict[str, Any]:
    """Run the named experiments and write every output file into ``out``; with ``update``, the other
    experiments of the summary.json and curves.csv already in ``out`` are kept (and their figures)."""
    from tqdm import tqdm

    if steps < 10 * BIN:
        raise ValueError(f"--steps must be at least {10 * BIN}")
    kept, kept_rows = kept_results(out, names, seeds, steps) if update else ({}, [])
    out.mkdir(parents=True, exist_ok=True)
    figures = [n for n in names if n != "memory"]
    wanted = [(name, arm, seed) for name in figures for arm in experiment_arms(name) for seed in range(seeds)]
    # Identical arms in several figures (PV with defaults is in 4 and 6) run once.
    unique = list(dict.fromkeys((arm.algorithm, arm.task, arm.pv, arm.q, arm.pr, arm.steps_factor, seed)
                                for _, arm, seed in wanted))
    # Longest first, so the pool is not left waiting for one long run at the end.
    unique.sort(key=lambda k: -k[5])
    done: dict[tuple, ArmRun] = {}
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_arm, (Arm("", *key[:6]), key[6], steps)): key for key in unique}
        for future in tqdm(as_completed(futures), total=len(futures), unit="run", disable=not progress):
            done[futures[future]] = future.result()
    runs = [replace(done[(arm.algorithm, arm.task, arm.pv, arm.q, arm.pr, arm.steps_factor, seed)], experiment=name,
                    label=arm.label)
            for name, arm, seed in wanted]
    window = max(BIN, (steps // 50) // BIN * BIN)
    seconds = round(time.perf_counter() - started, 1)
    summary: dict[str, Any] = {"seeds": seeds, "steps": steps, "experiments": dict(kept.get("experiments", {})),
                               "memory": kept.get("memory"), "parameters": dict(kept.get("parameters", {})),
                               "versions": software_versions(), "wall_clock_seconds": seconds}
    if update:  # which experiments each run made, and its wall clock
        summary["runs"] = [*kept["runs"], {"experiments": names, "wall_clock_seconds": seconds}]
    if runs or kept_rows:
        write_curves(runs, out / "curves.csv", window, kept_rows)
    for name in figures:
        mine = [r for r in runs if r.experiment == name]
        summary["experiments"][name] = summarise(mine, steps)
        summary["parameters"][name] = {arm.label: {"algorithm": arm.algorithm, "task": asdict(arm.task),
                                                   **({"pv": asdict(arm.pv)} if arm.algorithm == "pv" else {}),
                                                   **({"q": asdict(arm.q)} if arm.algorithm == "qlearning" else {}),
                                                   **({"pr": asdict(arm.pr)} if arm.algorithm == "pr" else {}),
                                                   "steps": steps * arm.steps_factor}
                                       for arm in experiment_arms(name)}
        plot_experiment(name, mine, steps, out / f"{name}.png", window)
    if "memory" in names:
        summary["memory"] = memory_table()
    for key in ("experiments", "parameters"):  # the figures' order, whichever run made them
        summary[key] = {n: summary[key][n] for n in sorted(summary[key], key=_experiment_order)}
    summary["seed_list"] = list(range(seeds))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "summary.md").write_text(_markdown(summary))
    return summary


EXPERIMENTS = ("fig4", "fig5", "fig6", "sensors", "memory")
DEFAULT_STEPS = 50000


def _experiment_order(name: str) -> int:
    return EXPERIMENTS.index(name) if name in EXPERIMENTS else len(EXPERIMENTS)


def cmd_experiment(args: argparse.Namespace) -> int:
    """``pv-gait experiment``."""
    if args.more and args.name not in EXPERIMENTS:
        raise ValueError(f"{args.name} runs alone; only experiments among {', '.join(EXPERIMENTS)} go together")
    if args.name == "physics":
        from pv_gait.tools.physics import run_physics

        out = Path(args.out)
        run_physics(args.seeds, args.steps, args.transfer_steps, out, args.domain_id)
        print((out / "physics.md").read_text())
        print(f"wrote {out}/ (physics.json, physics.md, per-run analyses)")
        return 0
    if args.name == "warmstart":
        from pv_gait.tools.warmstart import run_warmstart

        out = Path(args.out)
        run_warmstart(args.bag, args.seeds, args.steps, out, args.domain_id)
        print((out / "warmstart.md").read_text())
        return 0
    if args.name == "scaling":
        from pv_gait.tools.scaling import run_scaling

        out = Path(args.out)
        summary = run_scaling(args.seeds, args.steps, args.jobs, out, progress=not args.quiet)
        print((out / "scaling.md").read_text())
        print(f"wrote {out}/ (scaling.json, scaling.md, reward_vs_k.png, cost_vs_k.png, reward_vs_mu.png) "
              f"in {summary['wall_clock_seconds']} s")
        return 0
    names = list(EXPERIMENTS) if args.name == "all" else list(dict.fromkeys([args.name, *args.more]))
    unknown = [n for n in args.more if n not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"only experiments among {', '.join(EXPERIMENTS)} go together, not {', '.join(unknown)}")
    summary = run_experiments(names, args.seeds, args.steps, args.jobs, Path(args.out), progress=not args.quiet,
                              update=args.update)
    print((Path(args.out) / "summary.md").read_text())
    print(f"wrote {args.out}/ (curves.csv, summary.json, summary.md"
          + "".join(f", {n}.png" for n in names if n != "memory") + f") in {summary['wall_clock_seconds']} s")
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``experiment`` on the pv-gait command line."""
    from pv_gait.tools.args import add_domain_id_argument, positive_int

    p = sub.add_parser("experiment", help="reproduce the paper's figures 4, 5, 6 and the memory comparison")
    p.add_argument("name", choices=(*EXPERIMENTS, "all", "scaling", "physics", "warmstart"),
                   help="sensors: pr with K = 0, 6, 100 irrelevant features and rates 0.1/0.9 at K = 6; "
                        "physics: PV through ROS on the MuJoCo hexapod vs the kinematic one, and transfer; "
                        "warmstart: PV warmed up on a recorded bag vs from scratch")
    p.add_argument("more", nargs="*", metavar="experiment",
                   help="further experiments of fig4, fig5, fig6, sensors, memory to run in the same pool")
    p.add_argument("--update", action="store_true",
                   help="keep the other experiments of the summary.json and curves.csv in --out (same seeds and "
                        "steps): re-run some figures of an earlier run")
    p.add_argument("--seeds", type=positive_int, default=20, help="seeds per algorithm (default 20)")
    p.add_argument("--steps", type=positive_int, default=DEFAULT_STEPS, help=f"horizon in steps (default {DEFAULT_STEPS})")
    p.add_argument("--jobs", type=positive_int, default=2, help="parallel processes (default 2)")
    p.add_argument("--out", default="results", help="output directory (default results/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--bag", help="warmstart: the bag to warm up on (default: record one with the hand-coded gait)")
    p.add_argument("--transfer-steps", type=positive_int, default=5000, help="physics: steps of each transfer run")
    add_domain_id_argument(p, " (physics, warmstart)")
    p.set_defaults(func=cmd_experiment)

