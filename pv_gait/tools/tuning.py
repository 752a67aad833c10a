"""``pv-gait tune``: the same hyper-parameter search for every learner (Optuna TPE).

Each learner gets the same budget: ``--trials`` configurations, each run on
the tuning seeds 100.. (disjoint from the reported seeds 0..19) for
``--steps`` environment steps at K = 0; the objective is the online average
reward over the last 10% of the run, averaged over the tuning seeds (the
paper's metric, exploration included). The first trial of every learner is a
configuration a user would write by hand (``BASELINES``), so the search can
only improve on it. ``RANGE_NOTES`` gives the reasons for the ranges.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.arms import FINAL_FRACTION

#: Tuning seeds start here; reported seeds are 0..n-1.
TUNE_SEED_BASE = 100
LEARNERS: tuple[str, ...] = ("pr", "dqn", "ppo", "xcs")

#: The hand-written starting point of each search (enqueued as trial 0).
BASELINES: dict[str, dict[str, Any]] = {
    # The "ordinary settings for a 64-action task".
    "dqn": {"learning_rate": 1e-3, "gamma": 0.9, "train_freq": 1, "target_update_interval": 500,
            "exploration_fraction": 0.2, "exploration_final_eps": 0.05, "net_width": 256, "learning_starts": 1000,
            "batch_size": 32},
    "ppo": {"learning_rate": 3e-4, "gamma": 0.9, "n_steps": 512, "batch_size": 64, "n_epochs": 10,
            "gae_lambda": 0.95, "ent_coef": 0.01, "clip_range": 0.2, "net_width": 64},
    "xcs": {"p_explore": 0.1, "gamma": 0.9, "e0": 5.0, "beta": 0.1, "pop_size": 2000},
    # PRConfig's defaults before the search (docs/algorithm.md, "Choices made on the tuning seeds"):
    # the search that docs/results/compare/tuning.json records started here; today's defaults are its best.
    "pr": {"eta": 10, "delta": 30.0, "tau": 1, "mu": 2380, "protect": 1000, "horizon": 5000.0},
}


#: Why each search space is what it is (in the report, so docs/compare.md shows it under the settings).
RANGE_NOTES: dict[str, str] = {
    "dqn": "learning rate 1e-4..3e-3 (log) around Adam's usual 1e-3; gamma 0.9-0.99 (the paper's 0.9 and the "
           "libraries' 0.99); a gradient step every 1 or 4 environment steps; target updates every 250-2,000 "
           "steps; epsilon decayed over 5-40% of the run to 0.005-0.1; two hidden layers of 64-256 (the issue's "
           "256 included); learning starts at 500-2,000; batches of 32-128. The issue's configuration is trial 0.",
    "ppo": "learning rate 1e-4..3e-3 (log); gamma 0.9-0.99; rollouts of 128-2,048 steps (SB3's default 2,048 "
           "included; the gait's cycle is 4 steps, its episodes 200); minibatches 32-128; 4 or 10 epochs; GAE "
           "lambda 0.8-0.99; entropy bonus 1e-4..0.05 (log; 64 actions need some); clip 0.1-0.3; hidden width "
           "64-256.",
    "xcs": "exploration probability 0.02-0.5 (log; the library's 0.9 explores too much online); gamma 0.9 or "
           "0.95; error threshold e0 0.5-20 (log; rewards here are tens, not XCS's usual 1,000); learning rate "
           "beta 0.05-0.3; population 500-4,000 classifiers.",
    "pr": "eta 3-20 and delta 2-40 (log) around the defaults found by the ablations (docs/algorithm.md); tau "
          "1-5 (the seed paper's 3 included); mu 1,500-2,380 (ten values per rule: at most pv's 23,808); "
          "protection 250-2,000 steps; usefulness horizon 1,000-20,000 steps.",
}


def suggest(trial: Any, learner: str) -> dict[str, Any]:
    """One configuration of ``learner`` drawn from its search space."""
    if learner == "dqn":
        return {
            "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
            "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.99]),
            "train_freq": trial.suggest_categorical("train_freq", [1, 4]),
            "target_update_interval": trial.suggest_categorical("target_update_interval", [250, 500, 1000, 2000]),
            "exploration_fraction": trial.suggest_float("exploration_fraction", 0.05, 0.4),
            "exploration_final_eps": trial.suggest_float("exploration_final_eps", 0.005, 0.1, log=True),
            "net_width": trial.suggest_categorical("net_width", [64, 128, 256]),
            "learning_starts": trial.suggest_categorical("learning_starts", [500, 1000, 2000]),
            "batch_size": trial.suggest_categorical("batch_size", [32, 64, 128]),
        }
    if learner == "ppo":
        return {
            "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
            "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.99]),
            "n_steps": trial.suggest_categorical("n_steps", [128, 256, 512, 1024, 2048]),
            "batch_size": trial.suggest_categorical("batch_size", [32, 64, 128]),
            "n_epochs": trial.suggest_categorical("n_epochs", [4, 10]),
            "gae_lambda": trial.suggest_float("gae_lambda", 0.8, 0.99),
            "ent_coef": trial.suggest_float("ent_coef", 1e-4, 0.05, log=True),
            "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
            "net_width": trial.suggest_categorical("net_width", [64, 128, 256]),
        }
    if learner == "xcs":
        return {
            "p_explore": trial.suggest_float("p_explore", 0.02, 0.5, log=True),
            "gamma": trial.suggest_categorical("gamma", [0.9, 0.95]),
            "e0": trial.suggest_float("e0", 0.5, 20.0, log=True),
            "beta": trial.suggest_float("beta", 0.05, 0.3),
            "pop_size": trial.suggest_categorical("pop_size", [500, 1000, 2000, 4000]),
        }
    if learner == "pr":
        return {
            "eta": trial.suggest_int("eta", 3, 20),
            "delta": trial.suggest_float("delta", 2.0, 40.0, log=True),
            "tau": trial.suggest_int("tau", 1, 5),
            "mu": trial.suggest_categorical("mu", [1500, 2000, 2380]),  # 10 mu <= pv's 23,808
            "protect": trial.suggest_categorical("protect", [250, 500, 1000, 2000]),
            "horizon": trial.suggest_categorical("horizon", [1000.0, 5000.0, 20000.0]),
        }
    raise ValueError(f"unknown learner {learner!r}; choose from {', '.join(LEARNERS)}")


def objective_runs(learner: str, params: dict[str, Any], seeds: list[int], steps: int) -> list[float]:
    """Online final average of ``learner`` with ``params`` on each of ``seeds``."""
    from pv_gait.tools.compare import Job, run_job

    tail = max(1, int(steps * FINAL_FRACTION))
    finals = []
    for seed in seeds:
        outcome = run_job(Job(learner, "tuning", tuple(sorted(params.items())), seed, 0, steps), evaluate_greedy=False)
        finals.append(float(outcome.rewards[-tail:].mean()))
    return finals


def tune_learner(learner: str, trials: int, seeds: list[int], steps: int, sampler_seed: int = 0,
                 progress: bool = True,
                 on_trial: Callable[[list[dict[str, Any]]], None] | None = None,
                 done: "list[dict[str, Any]] | None" = None) -> dict[str, Any]:
    """Run the search for one learner; the report of every trial and the best parameters.
    ``on_trial(tried)`` is called after each trial (to save a long search as it goes).
    ``done``: the trials of an interrupted search (its ``tried``), told to the sampler with
    their recorded scores instead of being run again; the search goes on from there (the
    trials after them are drawn from the same history, not the same random stream, so a
    resumed search need not repeat what an uninterrupted one would have drawn)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=sampler_seed, n_startup_trials=min(8, trials))
    study = optuna.create_study(direction="maximize", sampler=sampler)
    done = list(done or [])[:trials]
    for record in done:
        study.enqueue_trial(record["params"])
    if BASELINES[learner] and not done:
        study.enqueue_trial(BASELINES[learner])
    tried: list[dict[str, Any]] = []
    started = time.perf_counter()

    def objective(trial: Any) -> float:
        params = suggest(trial, learner)
        if trial.number < len(done):  # recorded before the interruption: its score as it was
            record = done[trial.number]
            if params != record["params"]:
                raise ValueError(f"the recorded trial {trial.number} of {learner} is outside today's search "
                                 f"space: {record['params']}")
            tried.append(record)
            return float(record["online_final_mean"])
        finals = objective_runs(learner, params, seeds, steps)
        score = float(np.mean(finals))
        tried.append({"trial": trial.number, "params": params, "finals": [round(f, 3) for f in finals],
                      "online_final_mean": round(score, 3)})
        if progress:
            print(f"[tune {learner}] trial {trial.number}: {score:.2f} {params}", flush=True)
        if on_trial is not None:
            on_trial(tried)
        return score

    study.optimize(objective, n_trials=trials)
    best = max(tried, key=lambda t: t["online_final_mean"])
    return {"tried": tried, "chosen": best["params"], "best_online_final_mean": best["online_final_mean"],
            "seeds": seeds, "steps": steps, "n_irrelevant": 0, "trials": trials,
            "seconds": round(time.perf_counter() - started, 1), "ranges": RANGE_NOTES.get(learner, ""),
            **({"resumed_after": len(done)} if done else {})}


def cmd_tune(args: argparse.Namespace) -> int:
    """``pv-gait tune``."""
    learners = [x for x in args.learners.split(",") if x]
    unknown = set(learners) - set(LEARNERS)
    if unknown or not learners:
        raise ValueError(f"unknown learners {sorted(unknown)}; choose from {', '.join(LEARNERS)}")
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ValueError("pv-gait tune needs optuna: pip install '.[peers]'") from None
    out = Path(args.json)
    try:
        report = json.loads(out.read_text()) if out.exists() else {}
    except json.JSONDecodeError as exc:
        raise ValueError(f"{out} is not JSON ({exc}); give another --json or remove it") from None
    if not isinstance(report, dict):
        raise ValueError(f"{out} does not hold a tuning report (a JSON object)")
    seeds = [TUNE_SEED_BASE + s for s in range(args.seeds)]
    out.parent.mkdir(parents=True, exist_ok=True)

    def save_partial(learner: str, tried: list[dict[str, Any]]) -> None:
        report[learner] = {"tried": tried, "complete": False, "seeds": seeds, "steps": args.steps}
        out.write_text(json.dumps(report, indent=1) + "\n")

    for learner in learners:
        earlier = report.get(learner) or {}
        if not isinstance(earlier, dict):
            raise ValueError(f"{out}: the entry of {learner} is not a tuning report (a JSON object)")
        done = None
        if args.resume and earlier.get("complete"):
            print(f"[tune {learner}] its search is complete in {out}: kept as it is")
            continue
        if args.resume and earlier:
            if earlier.get("seeds") != seeds or earlier.get("steps") != args.steps:
                raise ValueError(f"{out}: the interrupted search of {learner} ran on seeds {earlier.get('seeds')} "
                                 f"with {earlier.get('steps')} steps, not {seeds} with {args.steps}")
            done = earlier.get("tried") or []
            print(f"[tune {learner}] resuming after {len(done)} recorded trials")
        report[learner] = tune_learner(learner, args.trials, seeds, args.steps, progress=not args.quiet,
                                       on_trial=lambda tried, name=learner: save_partial(name, tried), done=done)
        report[learner]["complete"] = True
        out.write_text(json.dumps(report, indent=1) + "\n")  # after every trial and learner: nothing lost
        print(f"{learner}: best {report[learner]['best_online_final_mean']:.2f} with {report[learner]['chosen']}")
    return 0


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``tune`` on the pv-gait command line."""
    from pv_gait.tools.args import int_at_least, positive_int

    p = sub.add_parser("tune", help="the same Optuna search for pr, DQN, PPO and XCS on the tuning seeds")
    p.add_argument("--learners", default=",".join(LEARNERS), help=f"comma separated (default {','.join(LEARNERS)})")
    p.add_argument("--trials", type=int_at_least(1, "an integer >= 1"), default=20,
                   help="configurations per learner (default 20)")
    p.add_argument("--seeds", type=positive_int, default=2, help=f"tuning seeds from {TUNE_SEED_BASE} (default 2)")
    p.add_argument("--steps", type=int_at_least(1000, "an integer >= 1000"), default=20000,
                   help="steps per run (default 20000)")
    p.add_argument("--json", default="docs/results/compare/tuning.json", help="report, updated per learner")
    p.add_argument("--resume", action="store_true",
                   help="go on with a learner's interrupted search in --json (same seeds and steps) instead of "
                        "starting it again")
    p.add_argument("--quiet", action="store_true", help="no line per trial")
    p.set_defaults(func=cmd_tune)
