"""``pv-gait probe``: one learner configuration on the tuning seeds, with the numbers a design choice is
decided on (online final tenth, tripod seeds, greedy policy), so that every ablation in docs/algorithm.md is
a command. It only runs tuning seeds (100 and up): the reported seeds 0-19 are never used for a decision.
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from pv_gait.core.arms import CROSSING_WINDOW, bin_rewards, final_means, final_tripod, steps_to_90pct
from pv_gait.core.learners import PRConfig, PVConfig
from pv_gait.core.runner import run
from pv_gait.core.task import TaskConfig
from pv_gait.tools.compare import TUNE_SEED_BASE, evaluate_learner

#: The learners a probe can configure: their runner keyword and configuration class.
CONFIGS: dict[str, tuple[str, type]] = {"pr": ("pr_config", PRConfig), "pv": ("pv_config", PVConfig)}


def parse_settings(algorithm: str, pairs: list[str]) -> dict[str, Any]:
    """``["tau=2", "leg_rules=true"]`` as the configuration's typed fields, or ValueError naming the problem."""
    if algorithm not in CONFIGS:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(CONFIGS)}")
    cls = CONFIGS[algorithm][1]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    settings: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or name not in fields:
            raise ValueError(f"--set {pair!r}: expected <field>=<value> with a field of {cls.__name__}: "
                             f"{', '.join(fields)}")
        kind = type(fields[name].default)
        if kind is bool:
            if text.lower() not in ("true", "false"):
                raise ValueError(f"--set {pair!r}: {name} takes true or false")
            settings[name] = text.lower() == "true"
        else:
            try:
                settings[name] = kind(text)
            except ValueError:
                raise ValueError(f"--set {pair!r}: {name} takes {'an integer' if kind is int else 'a number'}") from None
    cls(**settings)  # the configuration's own checks, before any run starts
    return settings


@dataclasses.dataclass(frozen=True)
class ProbeRun:
    """What one seed of a probe measured."""

    seed: int
    final: float
    """Mean online reward over the final tenth."""
    tripod: bool
    """Whether the final tenth walks a tripod (as summary.json's tripod_seeds)."""
    greedy: float
    """Mean reward of the final policy with learning off (as `pv-gait compare`: with the loop guard)."""
    plain_greedy: float
    """The same without the loop guard (its ablation)."""
    retries: int = 0
    """Renewed turnover phases of a ``pr`` learner (PRConfig.retry_check)."""
    curve: np.ndarray = dataclasses.field(repr=False, compare=False, default_factory=lambda: np.zeros(0))
    """The online rewards binned (arms.bin_rewards), for the mean curve's crossing."""


def probe_seed(job: tuple[str, dict[str, Any], int, int, TaskConfig, bool]) -> ProbeRun:
    """Run one seed (a process pool job)."""
    algorithm, settings, seed, steps, task, keep_no_ops = job
    keyword, cls = CONFIGS[algorithm]
    result = run(algorithm, seed, steps, task, **{keyword: cls(**settings)})
    curve = bin_rewards(result.rewards)
    return ProbeRun(seed, float(final_means(curve)), final_tripod(result),
                    evaluate_learner(result.learner, task, seed, keep_no_ops=keep_no_ops),
                    evaluate_learner(result.learner, task, seed, loop_guard=False),
                    getattr(result.learner, "retries", 0), curve)


def cmd_probe(args: argparse.Namespace) -> int:
    settings = parse_settings(args.algorithm, args.set)
    task = TaskConfig(n_irrelevant=args.k, irrelevant_rate=args.rate)
    seeds = range(TUNE_SEED_BASE, TUNE_SEED_BASE + args.seeds)
    jobs = [(args.algorithm, settings, seed, args.steps, task, args.keep_no_ops) for seed in seeds]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        runs = list(pool.map(probe_seed, jobs))
    for r in runs:
        print(f"seed {r.seed}: final {r.final:6.2f}  tripod {'yes' if r.tripod else 'no '}  greedy {r.greedy:6.2f}  "
              f"(without the loop guard {r.plain_greedy:6.2f})" + (f"  retries {r.retries}" if r.retries else ""))
    finals, greedies = np.array([r.final for r in runs]), np.array([r.greedy for r in runs])
    plain = np.array([r.plain_greedy for r in runs])
    described = ((" ".join(args.set) or "defaults") + (f", K = {args.k} at rate {args.rate}" if args.k else "")
                 + ("" if args.keep_no_ops else ", the guard lifting no-op bars"))
    print(f"{args.algorithm} {described}, {args.steps} steps, tuning seeds {seeds.start}-{seeds.stop - 1}: "
          f"final {finals.mean():.2f} +- {finals.std():.2f}, tripod {sum(r.tripod for r in runs)}/{len(runs)}, "
          f"greedy {greedies.mean():.2f} +- {greedies.std():.2f} (without the loop guard {plain.mean():.2f} +- "
          f"{plain.std():.2f})")
    crossing = steps_to_90pct(np.array([r.curve for r in runs]))
    print(f"the mean curve's {CROSSING_WINDOW}-step moving average reaches 22.5 "
          + ("never" if crossing is None else f"at step {crossing:,}"))
    return 0


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``probe`` on the pv-gait command line."""
    from pv_gait.tools.args import int_at_least, nonnegative_int, positive_int, unit_interval

    p = sub.add_parser("probe", help="one learner configuration on the tuning seeds: final, tripod seeds, greedy")
    p.add_argument("--algorithm", default="pr", choices=sorted(CONFIGS), help="learner (default pr)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="a configuration field (repeatable), e.g. --set leg_rules=true")
    p.add_argument("--seeds", type=int_at_least(1, "an integer in [1, 20]", 20), default=4,
                   help=f"tuning seeds from {TUNE_SEED_BASE} (default 4)")
    p.add_argument("--steps", type=int_at_least(100, "an integer >= 100"), default=20000,
                   help="steps per run (default 20000)")
    p.add_argument("--k", type=nonnegative_int, default=0,
                   help="irrelevant features (default 0)")
    p.add_argument("--rate", type=unit_interval, default=0.5,
                   help="probability that an irrelevant feature is active (default 0.5)")
    p.add_argument("--jobs", type=positive_int, default=2, help="parallel runs (default 2)")
    p.add_argument("--keep-no-ops", action=argparse.BooleanOptionalAction, default=True,
                   help="the greedy policy's loop guard keeps a command that changed nothing barred (LoopGuard; "
                        "default on, --no-keep-no-ops for the guard before session 24)")
    p.set_defaults(func=cmd_probe)
