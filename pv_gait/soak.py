"""``pv-gait soak``: one long in-process run, watching memory and the view cap.

Runs the PV learner for many steps in chunks, and after each chunk records
the resident set size of this process and the number of views; prints the
figures and whether memory stayed flat after warm-up (growth below 5% over
the second half) and the view count never exceeded mu.
"""

from __future__ import annotations

import argparse
import os
import time

from pv_gait.runner import make_learner, run
from pv_gait.seeding import spawn_rngs


def rss_mb() -> float:
    """Resident set size of this process in MiB (Linux /proc)."""
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(steps: int, chunk: int, seed: int = 0) -> dict:
    """Run ``steps`` PV steps; memory and view count after every ``chunk``."""
    learner = make_learner("pv", 0, spawn_rngs(seed)["learner"])
    samples, max_views, done = [], 0, 0
    start = time.perf_counter()
    while done < steps:
        n = min(chunk, steps - done)
        result = run("pv", seed + done, n, learner=learner)  # a new posture stream per chunk, the same learner
        done += n
        max_views = max(max_views, learner.n_views)
        samples.append((done, rss_mb(), learner.n_views, float(result.rewards.mean())))
    half = [s[1] for s in samples[len(samples) // 2:]]
    growth = (half[-1] - half[0]) / half[0] if half else 0.0
    return {"steps": done, "seconds": time.perf_counter() - start, "samples": samples, "max_views": max_views,
            "mu": learner.config.mu, "rss_growth_second_half": growth,
            "flat": growth < 0.05, "views_within_cap": max_views <= learner.config.mu}


def cmd_soak(args: argparse.Namespace) -> int:
    """``pv-gait soak``."""
    r = soak(args.steps, args.chunk, args.seed)
    for done, rss, views, reward in r["samples"]:
        print(f"  step {done:>9,}: RSS {rss:7.1f} MiB, {views} views, average reward of the chunk {reward:6.2f}")
    print(f"{r['steps']:,} steps in {r['seconds']:.0f} s; max views {r['max_views']} (mu {r['mu']}); "
          f"RSS growth over the second half {r['rss_growth_second_half']:+.1%} -> "
          f"{'flat' if r['flat'] else 'GROWING'}; views within the cap: {r['views_within_cap']}")
    return 0 if r["flat"] and r["views_within_cap"] else 1


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``soak`` on the pv-gait command line."""
    from pv_gait.cli import _nonnegative_int, _positive_int

    p = sub.add_parser("soak", help="long in-process PV run: memory stays flat, views stay within mu")
    p.add_argument("--steps", type=_positive_int, default=1_000_000, help="steps (default 1,000,000)")
    p.add_argument("--chunk", type=_positive_int, default=50_000, help="steps between samples (default 50,000)")
    p.add_argument("--seed", type=_nonnegative_int, default=0)
    p.set_defaults(func=cmd_soak)
