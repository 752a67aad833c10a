"""``pv-gait compare``: partial views against Q-learning, DQN, PPO and XCS on one environment.

Every learner gets the same environment (``pv_gait/HexapodGait-v0``, 200-step
episodes), the same seeds and the same step budget. Reported per learner and
K: the online average reward (exploration included, the paper's metric) over
the last 10% of the run, the greedy evaluation reward of the final policy,
steps to 90% of the optimum, wall-clock seconds and memory.

The fair protocol (``make compare``) takes every learner's setting from a
``pv-gait tune`` report (``--tuning``: the same Optuna search budget per learner,
on seeds 100-119, disjoint from the reported 0..n-1) and, with ``--tuned-only``,
runs the peers only with it. Without ``--tuning`` each peer's setting is picked
among a few candidates (``pv_gait.tools.peers.CANDIDATES``) on the tuning seeds,
and the peers also run with their library defaults.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from collections.abc import Callable, Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.arms import BIN, CROSSING_WINDOW, FINAL_FRACTION, bin_rewards, final_means, steps_to_90pct
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.loop_guard import LoopGuard
from pv_gait.core.runner import make_env, run
from pv_gait.core.stats import mean_ci95
from pv_gait.core.task import OPTIMAL_AVERAGE, TaskConfig
from pv_gait.tools.report import made_on, markdown_table, software_versions

#: The project's own learners (run through pv_gait.core.runner).
OWN = ("pv", "qlearning", "pr")
#: Greedy evaluation: this many steps on a posture stream no learning run used.
EVAL_STEPS = 2000
EVAL_SEED_OFFSET = 1_000_000
#: Seeds of the tuning runs: disjoint from the reported seeds 0..n-1.
TUNE_SEED_BASE = 100


@dataclass(frozen=True)
class Job:
    """One learning run."""

    learner: str
    setting: str
    """``default``, ``tuned`` or ``candidate<i>`` (tuning)."""
    params: tuple[tuple[str, Any], ...]
    seed: int
    k: int
    steps: int


@dataclass
class Outcome:
    """What one run measured."""

    job: Job
    binned: np.ndarray
    seconds: float
    memory: dict[str, int]
    greedy: float
    """Greedy evaluation reward, with the loop guard (nan when not evaluated)."""
    rewards: np.ndarray
    """Online reward of every step."""
    plain_greedy: float = float("nan")
    """The same without the loop guard (its ablation)."""


def evaluate(policy: Callable[[np.ndarray, Collection[int]], int], task: TaskConfig, seed: int,
             steps: int = EVAL_STEPS, loop_guard: bool = True, keep_no_ops: bool = True) -> float:
    """Average reward of ``policy(obs, exclude) -> action`` (the best action not in ``exclude``) over
    ``steps`` steps of ``task``, without learning; with ``loop_guard`` (the deployable policy) a
    :class:`~pv_gait.core.loop_guard.LoopGuard` names the actions to exclude, else none are. The guard
    watches the robot's posture, the 24 leg features: irrelevant features are drawn anew at every step,
    and keyed on them the guard would never see the robot come back (docs/algorithm.md, "The
    deployable policy"). ``keep_no_ops``: the guard's option of that name."""
    env = make_env(task)
    obs, _ = env.reset(seed=EVAL_SEED_OFFSET + seed)
    guard = LoopGuard(int(env.action_space.n), watched=N_LEG_FEATURES, keep_no_ops=keep_no_ops) if loop_guard else None
    total = 0.0
    for _ in range(steps):
        action = policy(obs, guard.exclude(obs) if guard is not None else ())
        next_obs, r, _, truncated, _ = env.step(action)
        total += r
        if guard is not None:
            guard.record(obs, action, r)
        if truncated:
            next_obs, _ = env.reset()
            if guard is not None:
                guard.reset()
        obs = next_obs
    return total / steps


def evaluate_learner(learner: Any, task: TaskConfig, seed: int, loop_guard: bool = True,
                     keep_no_ops: bool = True) -> float:
    """:func:`evaluate` of ``learner``'s greedy policy (learning off, no exploration)."""
    return evaluate(lambda obs, exclude: learner.greedy(obs.view(bool), exclude), task, seed, loop_guard=loop_guard,
                    keep_no_ops=keep_no_ops)


def run_job(job: Job, evaluate_greedy: bool = True) -> Outcome:
    """Run one job (in a worker process); ``evaluate_greedy=False`` skips the greedy evaluation."""
    task = TaskConfig(n_irrelevant=job.k)
    if job.learner in OWN:
        result = run(job.learner, job.seed, job.steps, task, **own_configs(job.learner, dict(job.params)))
        scores = [evaluate_learner(result.learner, task, job.seed, guard) if evaluate_greedy else float("nan")
                  for guard in (True, False)]
        return Outcome(job, bin_rewards(result.rewards), result.seconds, {"values": result.values_stored}, scores[0],
                       result.rewards, scores[1])
    from pv_gait.tools.peers import run_peer

    peer = run_peer(job.learner, dict(job.params), job.seed, job.k, job.steps)
    scores = [evaluate(peer.policy, task, job.seed, loop_guard=guard) if evaluate_greedy else float("nan")
              for guard in (True, False)]
    return Outcome(job, bin_rewards(peer.rewards), peer.seconds, peer.memory, scores[0], peer.rewards, scores[1])


def own_configs(learner: str, params: dict[str, Any]) -> dict[str, Any]:
    """The runner's config keyword for one of the project's learners with ``params``."""
    if not params:
        return {}
    if learner == "pr":
        from pv_gait.core.learners.partial_rules import PRConfig

        return {"pr_config": PRConfig(**params)}
    raise ValueError(f"{learner} takes no tuned parameters here")


def _same_as_defaults(learner: str, params: dict[str, Any]) -> bool:
    """True if ``params`` configure ``learner`` exactly as its defaults do."""
    configs = own_configs(learner, params)
    return all(config == type(config)() for config in configs.values())


def _pool_map(jobs: list[Job], workers: int, progress: bool) -> list[Outcome]:
    from tqdm import tqdm

    if workers == 1:
        return [run_job(j) for j in tqdm(jobs, unit="run", disable=not progress)]
    out = []
    # Longest runs first so the pool does not wait on one straggler at the end.
    order = sorted(jobs, key=lambda j: {"xcs": 0, "ppo": 1, "dqn": 2}.get(j.learner, 3))
    # A fresh process per run: torch and xcsf each bring an OpenMP runtime, and
    # the two in one process crashed xcsf here (stack overflow in a worker).
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, max_tasks_per_child=1) as pool:
        futures = [pool.submit(run_job, j) for j in order]
        for f in tqdm(as_completed(futures), total=len(futures), unit="run", disable=not progress):
            out.append(f.result())
    return out


def tune(peers: list[str], steps: int, seeds: int, workers: int, progress: bool) -> dict[str, Any]:
    """Pick each peer's best candidate by online final reward on the tuning seeds (K = 0)."""
    from pv_gait.tools.peers import CANDIDATES

    jobs = [Job(p, f"candidate{i}", tuple(sorted(c.items())), TUNE_SEED_BASE + s, 0, steps)
            for p in peers for i, c in enumerate([{}] + CANDIDATES[p]) for s in range(seeds)]
    outcomes = _pool_map(jobs, workers, progress)
    report: dict[str, Any] = {}
    for p in peers:
        scores = []
        for i, c in enumerate([{}] + CANDIDATES[p]):
            finals = [final_means(o.binned) for o in outcomes if o.job.learner == p and o.job.setting == f"candidate{i}"]
            scores.append({"params": c, "online_final_mean": round(float(np.mean(finals)), 3)})
        best = max(range(len(scores)), key=lambda i: scores[i]["online_final_mean"])
        report[p] = {"tried": scores, "chosen": scores[best]["params"],
                     "seeds": [TUNE_SEED_BASE + s for s in range(seeds)], "n_irrelevant": 0, "steps": steps}
    return report


def summarise(outcomes: list[Outcome]) -> list[dict[str, Any]]:
    """One row per (K, learner, setting)."""
    rows = []
    keys = dict.fromkeys((o.job.k, o.job.learner, o.job.setting) for o in outcomes)
    for k, learner, setting in keys:
        group = sorted((o for o in outcomes if (o.job.k, o.job.learner, o.job.setting) == (k, learner, setting)),
                       key=lambda o: o.job.seed)
        curves = np.stack([o.binned for o in group])
        online, online_ci = mean_ci95(final_means(curves))
        greedy, greedy_ci = mean_ci95(np.array([o.greedy for o in group]))
        plain, plain_ci = mean_ci95(np.array([o.plain_greedy for o in group]))
        rows.append({
            "n_irrelevant": k, "learner": learner, "setting": setting, "seeds": len(group),
            "steps": group[0].job.steps, "params": dict(group[0].job.params),
            "online_final_mean": round(float(online), 3), "online_final_ci95": round(float(online_ci), 3),
            "greedy_mean": round(float(greedy), 3), "greedy_ci95": round(float(greedy_ci), 3),
            "plain_greedy_mean": round(float(plain), 3), "plain_greedy_ci95": round(float(plain_ci), 3),
            "steps_to_90pct": steps_to_90pct(curves),
            "seconds_median": round(float(np.median([o.seconds for o in group])), 2),
            "memory": {key: int(np.median([o.memory[key] for o in group])) for key in group[0].memory},
            "curve_mean": [round(float(v), 3) for v in curves.mean(axis=0)],
            "curve_ci95": [round(float(v), 3) for v in mean_ci95(curves)[1]],
        })
    return rows


def plot(rows: list[dict[str, Any]], k: int, path: Path) -> None:
    """Learning curves (mean and 95% CI across seeds) of every learner for one K."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    per = CROSSING_WINDOW // BIN
    for row in (r for r in rows if r["n_irrelevant"] == k):
        mean, half = np.array(row["curve_mean"]), np.array(row["curve_ci95"])
        usable = mean.size - mean.size % per
        mean, half = mean[:usable].reshape(-1, per).mean(axis=1), half[:usable].reshape(-1, per).mean(axis=1)
        x = (np.arange(mean.size) + 1) * CROSSING_WINDOW
        style = "-" if row["setting"] != "default" else ":"
        line, = ax.plot(x, mean, style, label=f"{row['learner']} ({row['setting']})")
        ax.fill_between(x, mean - half, mean + half, color=line.get_color(), alpha=0.15, linewidth=0)
    ax.axhline(OPTIMAL_AVERAGE, color="grey", linestyle="--", linewidth=0.8, label="optimum (25)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"online average reward per {CROSSING_WINDOW} steps")
    ax.set_title(f"HexapodGait-v0, K = {k} irrelevant features ({rows[0]['seeds']} seeds, 95% CI)", fontsize=10)
    ax.set_ylim(-55, 30)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _plain_greedy_text(row: dict[str, Any]) -> str:
    """The greedy policy without the loop guard; reports made before it existed have none."""
    if "plain_greedy_mean" not in row:
        return "-"
    return f"{row['plain_greedy_mean']:.2f} +- {row['plain_greedy_ci95']:.2f}"


def _memory_text(memory: dict[str, int]) -> str:
    text = f"{memory['values']:,}"
    if "replay_values" in memory:
        text += f" (+{memory['replay_values']:,} replay)"
    if "classifiers" in memory:
        text += f" ({memory['classifiers']:,} classifiers)"
    return text


def _search_markdown(searched: dict[str, dict[str, Any]]) -> list[str]:
    """The settings section of a comparison run from a ``pv-gait tune`` report."""
    first = next(iter(searched.values()))
    lines = ["## Settings", "",
             f"`tuned` = the best configuration of each learner's `pv-gait tune` search: Optuna TPE, the same "
             f"budget for every learner ({first['trials']} configurations, each run on seeds {first['seeds']} for "
             f"{first['steps']:,} steps at K = 0, scored by the online final average), disjoint from the reported "
             f"seeds; trial 0 of each search is a hand-written baseline. `paper` = PV and Q-learning with the "
             f"paper's parameters (config/paper.yaml) and pr with its PRConfig defaults (chosen by ablations on "
             f"seeds 100-119, docs/algorithm.md). The search report: docs/results/compare/tuning.json.", ""]
    lines += markdown_table(
        ("learner", "configurations", "trial 0 (baseline)", "best", "chosen"),
        [(name, f"{len(t['tried'])}" + ("" if t.get("complete", True) else " (incomplete)"),
          f"{t['tried'][0]['online_final_mean']:.2f}", f"{t['best_online_final_mean']:.2f}",
          f"`{json.dumps(t['chosen'])}`") for name, t in searched.items()], "lrrrl")
    lines += ["", "Search spaces:", ""]
    lines += [f"- **{name}**: {t['ranges']}" for name, t in searched.items() if t.get("ranges")]
    return lines + [""]


def markdown(report: dict[str, Any], plots: str = "results/compare") -> str:
    """docs/compare.md; ``plots`` is the PNG directory relative to the markdown file."""
    lines = ["# Partial views against the learners people would pick instead", "",
             f"`pv-gait compare` on this machine: {report['seeds']} seeds (0..{report['seeds'] - 1}), "
             f"{report['steps']:,} environment steps each, `pv_gait/HexapodGait-v0` with 200-step episodes. "
             f"Online = average reward over the last {int(FINAL_FRACTION * 100)}% of the run, exploration "
             f"included (the paper's metric); greedy = the final policy without exploration over "
             f"{EVAL_STEPS:,} steps of fresh postures, with the loop guard (pv_gait.core.loop_guard: no command "
             f"repeated where it gained nothing), and plain = without it; steps to 90% = first step at which the "
             f"{CROSSING_WINDOW}-step moving average of the mean curve reaches 22.5; seconds = median wall clock "
             f"of one run (one core each, two runs in parallel); memory = values stored (table entries, network "
             f"parameters, or classifiers x (features + 4)). +- is the 95% CI across seeds. DQN and PPO compute "
             f"on a pinned CPU path ({_cpu_path_text()}; docs/algorithm.md, \"Baselines\"), so that a run does "
             f"not depend on the vector width of the CPU it ran on.", "", made_on(report.get("versions", {})), ""]
    for k in report["ks"]:
        lines += [f"## K = {k} irrelevant features", "", f"![curves]({plots}/compare_k{k}.png)", ""]
        lines += markdown_table(
            ("learner", "setting", "online final", "greedy", "plain greedy", "steps to 90%", "seconds", "us / step",
             "memory"),
            [(r["learner"], r["setting"], f"{r['online_final_mean']:.2f} +- {r['online_final_ci95']:.2f}",
              f"{r['greedy_mean']:.2f} +- {r['greedy_ci95']:.2f}", _plain_greedy_text(r), r["steps_to_90pct"],
              f"{r['seconds_median']:.1f}", f"{r['seconds_median'] / r['steps'] * 1e6:,.0f}",
              _memory_text(r["memory"])) for r in report["rows"] if r["n_irrelevant"] == k], "llrrrrrrr")
        lines.append("")
    searched = {name: t for name, t in (report.get("tuning") or {}).items() if "trials" in t}
    if searched:
        lines += _search_markdown(searched)
    elif report.get("tuning"):
        lines += ["## Settings", "", "`default` = the library's defaults (XCS: ternary conditions, integer actions, "
                  "constant predictions, the library's p_explore 0.9). `tuned` = the best of the candidates below by "
                  f"online final reward on seeds {report['tuning'][next(iter(report['tuning']))]['seeds']} "
                  "(K = 0, same budget), disjoint from the reported seeds. PV and Q-learning use the paper's "
                  "parameters (config/paper.yaml), untuned; pr its PRConfig defaults (not yet tuned).", ""]
        lines += markdown_table(
            ("peer", "candidate", "online final on tuning seeds", "chosen"),
            [(peer, f"`{json.dumps(cand['params']) if cand['params'] else 'defaults'}`", f"{cand['online_final_mean']:.2f}",
              "yes" if cand["params"] == t["chosen"] else "") for peer, t in report["tuning"].items() for cand in t["tried"]],
            "llrl")
        lines.append("")
    lines += [f"Wall clock of the whole comparison: {report['wall_clock_seconds']:,.0f} s.", ""]
    return "\n".join(lines)


def run_compare(seeds: int, steps: int, ks: list[int], peers: list[str], tune_seeds: int, workers: int,
                out_json: Path, out_md: Path, plots: Path, progress: bool = True, own: "list[str] | None" = None,
                tuning_report: "dict[str, Any] | None" = None, peer_defaults: bool = True) -> dict[str, Any]:
    """Tune the peers (or take ``tuning_report``, a ``pv-gait tune`` report), run every learner, write
    the JSON, the markdown and one PNG per K. ``peer_defaults=False``: a tuned peer runs with its
    tuned settings only, not also with its library's defaults."""
    started = time.perf_counter()
    own = list(OWN) if own is None else own
    if tuning_report is not None:
        tuning = {name: t for name, t in tuning_report.items() if (name in peers or name in own) and t.get("chosen")}
    else:
        tuning = tune(peers, steps, tune_seeds, workers, progress) if peers and tune_seeds else {}
    jobs = [Job(name, "paper", (), s, k, steps) for k in ks for name in own for s in range(seeds)]
    # an own learner whose search chose its defaults is not run twice
    retuned = [name for name in own if name in tuning and not _same_as_defaults(name, tuning[name]["chosen"])]
    jobs += [Job(name, "tuned", tuple(sorted(tuning[name]["chosen"].items())), s, k, steps)
             for k in ks for name in retuned for s in range(seeds)]
    for p in peers:
        settings = {"default": {}, **({"tuned": tuning[p]["chosen"]} if p in tuning else {})}
        if settings.get("tuned") == {}:
            settings.pop("tuned")  # the defaults won the tuning
        elif "tuned" in settings and not peer_defaults:
            settings.pop("default")
        jobs += [Job(p, name, tuple(sorted(params.items())), s, k, steps)
                 for k in ks for name, params in settings.items() for s in range(seeds)]
    rows = summarise(_pool_map(jobs, workers, progress))
    rows.sort(key=lambda r: (r["n_irrelevant"], (own + peers).index(r["learner"]), r["setting"]))
    report = {"seeds": seeds, "steps": steps, "ks": ks, "rows": rows, "tuning": tuning,
              "versions": software_versions() | _peer_versions(),
              "wall_clock_seconds": round(time.perf_counter() - started, 1)}
    plots.mkdir(parents=True, exist_ok=True)
    for k in ks:
        plot(rows, k, plots / f"compare_k{k}.png")
    out_json.parent.mkdir(parents=True, exist_ok=True)
    out_json.write_text(json.dumps(report, indent=1) + "\n")
    out_md.write_text(markdown(report, os.path.relpath(plots, out_md.parent)))
    return report


def _cpu_path_text() -> str:
    from pv_gait.tools.peers import CPU_PATH

    return ", ".join(f"{key}={value}" for key, value in CPU_PATH.items())


def _peer_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"sb3_cpu_path": _cpu_path_text()}
    for dist in ("torch", "stable-baselines3", "xcsf", "gymnasium"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            pass
    return out


def cmd_compare(args: argparse.Namespace) -> int:
    """``pv-gait compare``."""
    from pv_gait.tools.peers import PEERS, peers_available

    peers = [p for p in args.peers.split(",") if p] if args.peers else []
    unknown = set(peers) - set(PEERS)
    if unknown:
        raise ValueError(f"unknown peers {sorted(unknown)}; choose from {', '.join(PEERS)}")
    if peers and peers_available():
        raise ValueError(peers_available())
    own = [x for x in args.own.split(",") if x]
    if set(own) - set(OWN):
        raise ValueError(f"unknown own learners {sorted(set(own) - set(OWN))}; choose from {', '.join(OWN)}")
    tuning_report = None
    if args.tuning:
        try:
            tuning_report = json.loads(Path(args.tuning).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"--tuning {args.tuning}: cannot read a tuning report ({exc})") from None
        if not isinstance(tuning_report, dict) or not all(isinstance(t, dict) for t in tuning_report.values()):
            raise ValueError(f"--tuning {args.tuning}: not a pv-gait tune report")
    ks = [int(k) for k in args.k.split(",")]
    if any(k < 0 for k in ks):
        raise ValueError("--k values must be >= 0")
    if args.steps < CROSSING_WINDOW:
        raise ValueError(f"--steps must be at least {CROSSING_WINDOW}")
    report = run_compare(args.seeds, args.steps, ks, peers, args.tune_seeds, args.jobs, Path(args.json),
                         Path(args.markdown), Path(args.plots), progress=not args.quiet, own=own,
                         tuning_report=tuning_report, peer_defaults=not args.tuned_only)
    print(Path(args.markdown).read_text())
    print(f"wrote {args.json}, {args.markdown}, {args.plots}/compare_k*.png in {report['wall_clock_seconds']} s")
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``compare`` on the pv-gait command line."""
    from pv_gait.tools.args import nonnegative_int, positive_int

    p = sub.add_parser("compare", help="PV vs Q-learning, SB3 DQN/PPO and XCS on HexapodGait-v0 (needs .[peers])")
    p.add_argument("--seeds", type=positive_int, default=10, help="reported seeds 0..n-1 (default 10)")
    p.add_argument("--steps", type=positive_int, default=30000, help="environment steps per run (default 30000)")
    p.add_argument("--k", default="0,6", help="irrelevant feature counts, comma separated (default 0,6)")
    p.add_argument("--peers", default="dqn,ppo,xcs", help="peers to run, comma separated ('' for none)")
    p.add_argument("--tune-seeds", type=nonnegative_int, default=2,
                   help=f"tuning seeds from {TUNE_SEED_BASE} (default 2; 0: defaults only)")
    p.add_argument("--own", default=",".join(OWN), help=f"the project's learners to run (default {','.join(OWN)})")
    p.add_argument("--tuning", help="a pv-gait tune report: its chosen settings run as 'tuned' "
                                    "(instead of the candidates)")
    p.add_argument("--tuned-only", action="store_true",
                   help="a tuned peer runs only with its tuned settings, not also with its library's defaults "
                        "(halves the cost of a long comparison)")
    p.add_argument("--jobs", type=positive_int, default=2, help="parallel runs (default 2)")
    p.add_argument("--json", default="docs/compare.json", help="JSON report (default docs/compare.json)")
    p.add_argument("--markdown", default="docs/compare.md", help="markdown report (default docs/compare.md)")
    p.add_argument("--plots", default="docs/results/compare", help="PNG directory (default docs/results/compare)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_compare)
