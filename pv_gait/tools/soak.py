"""``pv-gait soak``: one long run, watching memory, stalls and the view cap.

In process (default): the PV learner for many steps in chunks; after each
chunk the resident set size of this process and the number of views.
``--ros``: the node graph in lockstep (as ``pv-gait bringup``, recording),
sampling every node process's RSS every ``--chunk`` steps and the longest
pause between two steps. Both print the figures and whether memory stayed
flat after warm-up (growth below 5% over the second half).
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pv_gait.core.learners import make_learner
from pv_gait.core.runner import run
from pv_gait.core.seeding import spawn_rngs
from pv_gait.ros.graph import GraphConfig, GraphRun, WatchHook


def rss_mb(pid: "int | str" = "self") -> float:
    """Resident set size of a process (this one by default) in MiB (Linux /proc)."""
    with open(f"/proc/{pid}/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def growth(values: list[float]) -> float:
    """Relative change over the second half of a series of samples."""
    half = values[len(values) // 2:]
    return (half[-1] - half[0]) / half[0] if len(half) > 1 and half[0] else 0.0


@dataclass
class MemorySampler(WatchHook):
    """Watcher hook: every node's RSS every ``every`` steps, and the longest pause between steps."""

    every: int
    samples: list[tuple[int, float, dict[str, float]]] = field(default_factory=list)
    longest_pause: float = 0.0
    _last_step: int = -1
    _last_change: float = 0.0
    _start: float = 0.0

    def attach(self, node: Any) -> None:
        self._start = self._last_change = time.monotonic()

    def tick(self, graph: Any) -> None:
        log, now = graph.log, time.monotonic()
        if log.last_step != self._last_step:
            if self._last_step >= 1:  # from the first executed command on (start-up is not a stall)
                self.longest_pause = max(self.longest_pause, now - self._last_change)
            self._last_step, self._last_change = log.last_step, now
            if log.last_step >= (len(self.samples) + 1) * self.every:
                rss = {p.name: rss_mb(p.proc.pid) for p in graph.processes if p.alive}
                rss["watcher"] = rss_mb()
                self.samples.append((log.last_step, now - self._start, rss))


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
    g = growth([s[1] for s in samples])
    return {"steps": done, "seconds": time.perf_counter() - start, "samples": samples, "max_views": max_views,
            "mu": learner.config.mu, "rss_growth_second_half": g,
            "flat": g < 0.05, "views_within_cap": max_views <= learner.config.mu}


def ros_soak(args: argparse.Namespace) -> int:
    """The node graph for ``args.steps`` lockstep steps with memory samples; 0 if memory stayed flat."""
    from pv_gait.core.params import config_dir, load_params

    params_file = config_dir() / "paper.yaml"
    params = load_params(params_file)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    sampler = MemorySampler(args.chunk)
    config = GraphConfig(steps=args.steps, log_dir=Path(args.log_dir or Path(".ros") / "soak" / stamp), seed=args.seed,
                         algorithm=params.algorithm, params_file=params_file, domain_id=args.domain_id,
                         record=Path(args.runs_dir) / f"soak-{stamp}", max_restarts=args.max_restarts,
                         stall_timeout=args.stall_timeout, heal_after=args.heal_after or None, progress=not args.quiet)
    with GraphRun(config, hook=sampler) as graph:
        log = graph.follow()
    names = list(sampler.samples[0][2]) if sampler.samples else []
    print("     step   seconds  " + "  ".join(f"{n:>16}" for n in names) + "   (RSS, MiB)")
    for step, seconds, rss in sampler.samples:
        print(f"  {step:>7,} {seconds:>9.0f}  " + "  ".join(f"{rss.get(n, float('nan')):>16.1f}" for n in names))
    flat = True
    for n in names:
        g = growth([rss[n] for _, _, rss in sampler.samples if n in rss])
        if n == "watcher":  # keeps the whole run's per-step log for its summary: grows by design
            print(f"  {n}: RSS growth over the second half {g:+.1%} (its per-step log of the run; not judged)")
            continue
        flat &= g < 0.05
        print(f"  {n}: RSS growth over the second half {g:+.1%}")
    first, last = (sampler.samples[0], sampler.samples[-1]) if sampler.samples else ((0, 0.0, {}), (0, float("nan"), {}))
    rate = (last[0] - first[0]) / (last[1] - first[1]) if last[1] > first[1] else float("nan")
    summary = log.summary(1000)
    for line in summary.lines() if summary is not None else ["no complete step was observed"]:
        print(line)
    for line, _ in graph.bags():
        print(line)
    print(f"{log.last_step:,} steps in {last[1]:.0f} s ({rate:.0f} steps/s between the first and last sample); longest pause between "
          f"two steps {sampler.longest_pause:.2f} s; restarts: {sum(p.restarts for p in graph.processes)}; "
          f"node memory {'flat' if flat else 'GROWING'}; exit codes " + ", ".join(f"{k} {v}" for k, v in graph.codes.items()))
    return 0 if flat and log.last_step >= args.steps else 1


def cmd_soak(args: argparse.Namespace) -> int:
    """``pv-gait soak``."""
    args.steps = args.steps or (100_000 if args.ros else 1_000_000)
    args.chunk = args.chunk or (5_000 if args.ros else 50_000)
    if args.ros:
        return ros_soak(args)
    r = soak(args.steps, args.chunk, args.seed)
    for done, rss, views, reward in r["samples"]:
        print(f"  step {done:>9,}: RSS {rss:7.1f} MiB, {views} views, average reward of the chunk {reward:6.2f}")
    print(f"{r['steps']:,} steps in {r['seconds']:.0f} s; max views {r['max_views']} (mu {r['mu']}); "
          f"RSS growth over the second half {r['rss_growth_second_half']:+.1%} -> "
          f"{'flat' if r['flat'] else 'GROWING'}; views within the cap: {r['views_within_cap']}")
    return 0 if r["flat"] and r["views_within_cap"] else 1


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``soak`` on the pv-gait command line."""
    from pv_gait.tools.args import graph_run_options, nonnegative_int, positive_int

    p = sub.add_parser("soak", parents=[graph_run_options("soak", stall_timeout=60.0, what=" (with --ros)")],
                       help="long PV run (in process, or --ros through the node graph): memory stays flat")
    p.add_argument("--ros", action="store_true", help="soak the node graph (lockstep, recording) instead")
    p.add_argument("--steps", type=positive_int, default=None, help="steps (default 1,000,000; with --ros 100,000)")
    p.add_argument("--chunk", type=positive_int, default=None, help="steps between samples (default 50,000; with --ros 5,000)")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.set_defaults(func=cmd_soak, max_restarts=0)  # a soak must not need a restart
