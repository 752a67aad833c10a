"""``pv-gait bench``: speed of the in-process control loop, measured, not guessed.

Runs every algorithm in the same process, interleaved over several repeats so
that the ratios compare runs made under the same machine load, and prints the
median steps/s of each with the spread.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pv_gait.runner import ALGORITHMS, run
from pv_gait.task import TaskConfig


def bench_inprocess(steps: int, repeats: int, n_irrelevant: int = 0) -> dict[str, dict[str, float]]:
    """Median and range of steps/s of simulator + features + learner, per algorithm."""
    rates: dict[str, list[float]] = {alg: [] for alg in ALGORITHMS}
    task = TaskConfig(n_irrelevant=n_irrelevant)
    for repeat in range(repeats):
        for alg in ALGORITHMS:  # interleaved: each repeat sees every algorithm
            result = run(alg, repeat, steps, task)
            rates[alg].append(steps / result.seconds)
    return {alg: {"median": float(np.median(r)), "min": float(np.min(r)), "max": float(np.max(r)), "runs": len(r)}
            for alg, r in rates.items()}


def cmd_bench(args: argparse.Namespace) -> int:
    """``pv-gait bench``."""
    results = {"inprocess": bench_inprocess(args.steps, args.repeats), "steps": args.steps, "repeats": args.repeats}
    print(f"in-process loop (simulator + features + learner), {args.steps} steps x {args.repeats} repeats, interleaved:")
    for alg, r in results["inprocess"].items():
        print(f"  {alg:10s} median {r['median']:>9,.0f} steps/s  (min {r['min']:,.0f}, max {r['max']:,.0f})")
    ratio = results["inprocess"]["pv"]["median"] / results["inprocess"]["qlearning"]["median"]
    results["pv_over_qlearning"] = ratio
    print(f"  ratio PV / Q-learning: {ratio:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``bench`` on the pv-gait command line."""
    from pv_gait.cli import _positive_int

    p = sub.add_parser("bench", help="measure steps/s of every algorithm in the same run")
    p.add_argument("--steps", type=_positive_int, default=20000, help="steps per run (default 20000)")
    p.add_argument("--repeats", type=_positive_int, default=5, help="runs per algorithm (default 5)")
    p.add_argument("--json", help="also write the figures to this JSON file")
    p.set_defaults(func=cmd_bench)
