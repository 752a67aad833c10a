"""``pv-gait experiment scaling``: how learning, cost and memory grow with irrelevant sensors.

The paper's claim is that partial views escape the curse of dimensionality.
Two sweeps, every run deterministic per seed and run in parallel processes:

- K irrelevant random features in {0, 6, 24, 100, 500} for PV, with
  mu = 100 + (24 + K) views (the paper's 124 at K = 0: order-1 views are
  never removed, so mu must grow with the number of features to leave room
  for generated views), and for Q-learning where K <= 24 (its full table,
  2^(12+K) x 64 values, is reported for every K);
- the view cap mu in {24 (generation off), 64, 124, 256, 512} at K = 0.

Writes scaling.json, scaling.md, reward_vs_k.png, cost_vs_k.png, reward_vs_mu.png.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.arms import Arm, final_means, run_arm, steps_to_90pct
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.learners import PVConfig
from pv_gait.core.stats import mean_ci95
from pv_gait.core.task import TaskConfig
from pv_gait.tools.report import markdown_table, software_versions

K_VALUES = (0, 6, 24, 100, 500)
MU_VALUES = (24, 64, 124, 256, 512)
Q_MAX_K = 24


def scaling_arms() -> list[tuple[str, Any, Arm]]:
    """(sweep, x value, arm) of both sweeps."""
    arms: list[tuple[str, Any, Arm]] = []
    for k in K_VALUES:
        task = TaskConfig(n_irrelevant=k)
        arms.append(("K", k, Arm(f"pv_K{k}", "pv", task=task, pv=PVConfig(mu=100 + N_LEG_FEATURES + k))))
        if k <= Q_MAX_K:
            arms.append(("K", k, Arm(f"qlearning_K{k}", "qlearning", task=task)))
    for mu in MU_VALUES:
        pv = PVConfig(generate_views=False) if mu == N_LEG_FEATURES else PVConfig(mu=mu)
        arms.append(("mu", mu, Arm(f"pv_mu{mu}", "pv", pv=pv)))
    return arms


def _summary(runs: list, steps: int) -> dict[str, Any]:
    curves = np.stack([r.binned for r in runs])
    mean, half = mean_ci95(final_means(curves))
    rates = [r.steps / r.seconds for r in runs]
    return {"final_mean": round(float(mean), 3), "final_ci95": None if np.isnan(half) else round(float(half), 3),
            "steps_to_90pct": steps_to_90pct(curves),
            "steps_per_second": round(float(np.median(rates))), "us_per_step": round(1e6 / float(np.median(rates)), 1),
            "values_stored": runs[0].values_stored, "seeds": len(runs)}


def run_scaling(seeds: int, steps: int, jobs: int, out: Path, progress: bool = True) -> dict[str, Any]:
    """Run both sweeps and write the outputs into ``out``."""
    from tqdm import tqdm

    out.mkdir(parents=True, exist_ok=True)
    arms = scaling_arms()
    unique = {arm.label: arm for _, _, arm in arms}
    # K = 0 with mu 124 is the same arm in both sweeps.
    shared = {"pv_mu124": "pv_K0"}
    jobs_list = [(label, seed) for label in unique if label not in shared for seed in range(seeds)]
    results: dict[str, list] = {label: [] for label in unique}
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_arm, (unique[label], seed, steps)): label for label, seed in
                   sorted(jobs_list, key=lambda j: -unique[j[0]].task.n_irrelevant)}
        for future in tqdm(as_completed(futures), total=len(futures), unit="run", disable=not progress):
            results[futures[future]].append(future.result())
    for alias, source in shared.items():
        results[alias] = results[source]
    summary: dict[str, Any] = {"seeds": seeds, "steps": steps, "K": {}, "mu": {}, "versions": software_versions(),
                               "wall_clock_seconds": round(time.perf_counter() - started, 1)}
    for sweep, x, arm in arms:
        entry = _summary(results[arm.label], steps)
        summary[sweep].setdefault(str(x), {})[arm.algorithm] = entry
    for k in K_VALUES:
        summary["K"][str(k)]["qlearning_table_values"] = 2 ** (12 + k) * 64
    (out / "scaling.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "scaling.md").write_text(_markdown(summary))
    _plots(summary, out)
    return summary


def _markdown(s: dict[str, Any]) -> str:
    lines = ["# Scaling study", "", f"{s['seeds']} seeds, {s['steps']} steps per run; final = last 10%, mean +- 95% CI; "
             "us/step and steps/s are medians over the seeds (simulator + features + learner, one core).", "",
             "## Irrelevant features K (PV with mu = 124 + K)", ""]
    rows = []
    for k, row in s["K"].items():
        pv, q = row["pv"], row.get("qlearning")
        rows.append((k, N_LEG_FEATURES + int(k), f"{pv['final_mean']:.2f} +- {pv['final_ci95']}", pv["steps_to_90pct"],
                     pv["us_per_step"], f"{pv['values_stored']:,}",
                     "-" if q is None else f"{q['final_mean']:.2f} +- {q['final_ci95']}", f"{row['qlearning_table_values']:.3g}"))
    lines += markdown_table(("K", "features", "PV final", "PV steps to 90%", "PV us/step", "PV values", "Q final",
                             "Q full table values"), rows, "rrrrrrrr")
    lines += ["", "## View cap mu (K = 0; mu = 24: generation off)", ""]
    lines += markdown_table(("mu", "final", "steps to 90%", "us/step", "values"),
                            [(mu, f"{row['pv']['final_mean']:.2f} +- {row['pv']['final_ci95']}", row["pv"]["steps_to_90pct"],
                              row["pv"]["us_per_step"], f"{row['pv']['values_stored']:,}") for mu, row in s["mu"].items()],
                            "rrrrr")
    lines += ["", "![reward vs K](reward_vs_k.png) ![cost vs K](cost_vs_k.png) ![reward vs mu](reward_vs_mu.png)", ""]
    return "\n".join(lines)


def _plots(s: dict[str, Any], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks = [int(k) for k in s["K"]]
    for name, key, ylabel in (("reward_vs_k.png", "final_mean", "final average reward"),
                              ("cost_vs_k.png", "us_per_step", "microseconds per step")):
        fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
        for alg in ("pv", "qlearning"):
            xs = [k for k in ks if alg in s["K"][str(k)]]
            ys = [s["K"][str(k)][alg][key] for k in xs]
            err = [s["K"][str(k)][alg]["final_ci95"] or 0 for k in xs] if key == "final_mean" else None
            ax.errorbar(xs, ys, yerr=err, marker="o", capsize=3, label=alg)
        ax.set_xscale("symlog", linthresh=5)
        ax.set_xlabel("irrelevant features K")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / name)
        plt.close(fig)
    mus = [int(m) for m in s["mu"]]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    ax.errorbar(mus, [s["mu"][str(m)]["pv"]["final_mean"] for m in mus],
                yerr=[s["mu"][str(m)]["pv"]["final_ci95"] or 0 for m in mus], marker="o", capsize=3)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("view cap mu")
    ax.set_ylabel("final average reward")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "reward_vs_mu.png")
    plt.close(fig)
