"""Paired speed of the `pr` learner at a git revision against the working tree's, in one process.

Usage: ``python scripts/speed_ab.py REV [--steps N] [--chunk C] [--seed S] [--k K]`` from the checkout.

Whole runs timed in separate processes move by +-30% with this machine's load, far more than most
changes to the learner (docs/algorithm.md, "Branches and a set out of three kernels"). Here both
versions run in one process: REV's ``partial_rules.py`` and ``partial_rules_kernels.py`` (read with
``git show``) are loaded as a module pair of their own beside the working tree's; two learners of
one seed step their own environments in lockstep, C steps at a time, the version that goes first
alternating every chunk, so that a slow second slows both. Printed: each version's steps/s in its
median chunk and the median, over the chunk pairs, of REV's time over the working tree's (above 1: the working tree is
faster), with its interquartile range, and whether both made the same rewards (a change meant to be
equal to the bit must). The same revision on both sides gives 1.00 (0.999 and 1.000 in session 31).
Only the learner comes from REV: the task, features and runner are the working tree's.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

from hexapod_sim.model import N_LEGS
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.learners import Learner, PRConfig, make_learner
from pv_gait.core.runner import control_step, make_env
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import TaskConfig
from pv_gait.tools.args import nonnegative_int, positive_int

CHECKOUT = Path(__file__).resolve().parents[1]  # the repository whose revisions are read
LEARNER = "pv_gait/core/learners/partial_rules.py"
KERNELS = "pv_gait/core/learners/partial_rules_kernels.py"
KERNELS_IMPORT = "from pv_gait.core.learners import partial_rules_kernels as kernels\n"


def load_revision(rev: str, where: Path) -> ModuleType:
    """REV's partial-rule module, importing REV's kernels (both written to ``where``)."""
    def show(path: str) -> str:
        done = subprocess.run(["git", "show", f"{rev}:{path}"], capture_output=True, text=True, cwd=CHECKOUT)
        if done.returncode:
            raise SystemExit(f"speed_ab: cannot read {path} at {rev!r}: {done.stderr.strip()}")
        return done.stdout

    learner = show(LEARNER)
    if learner.count(KERNELS_IMPORT) != 1:
        raise SystemExit(f"speed_ab: {LEARNER} at {rev!r} does not import its kernels as {KERNELS_IMPORT.strip()!r}")
    (where / "ab_rev_kernels.py").write_text(show(KERNELS))
    (where / "ab_rev_partial_rules.py").write_text(learner.replace(KERNELS_IMPORT, "import ab_rev_kernels as kernels\n"))
    sys.path.insert(0, str(where))
    return importlib.import_module("ab_rev_partial_rules")


class Lockstep:
    """One learner on its own environment, advanced a chunk at a time by the runner's control step."""

    def __init__(self, learner: Learner, seed: int, k: int) -> None:
        self.learner, self.env = learner, make_env(TaskConfig(n_irrelevant=k))
        obs, _ = self.env.reset(seed=seed)
        self.features, self.rewards = obs.view(bool), []

    def advance(self, steps: int) -> float:
        """Seconds spent on ``steps`` more steps."""
        start = time.perf_counter()
        for _ in range(steps):
            _, reward, _, self.features = control_step(self.env, self.learner, self.features)
            self.rewards.append(reward)
        return time.perf_counter() - start


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", help="git revision whose learner is compared with the working tree's")
    parser.add_argument("--steps", type=positive_int, default=20000, help="steps per learner (default 20000)")
    parser.add_argument("--chunk", type=positive_int, default=500, help="steps per timed chunk (default 500)")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="seed of both runs (default 0)")
    parser.add_argument("--k", type=nonnegative_int, default=0, help="irrelevant features (default 0)")
    args = parser.parse_args(argv)
    if args.steps < 2 * args.chunk:
        parser.error("--steps must hold at least two chunks")
    with tempfile.TemporaryDirectory(prefix="pv_gait_speed_ab_") as tmp:
        rev = load_revision(args.rev, Path(tmp))
        n_features = N_LEG_FEATURES + args.k

        def rev_learner(seed: int, **changes: int) -> Learner:
            config = dataclasses.replace(rev.PRConfig(), **changes)
            return rev.PartialRuleLearner(n_features, N_LEGS, spawn_rngs(seed)["learner"], config)

        def new_learner(seed: int, **changes: int) -> Learner:
            return make_learner("pr", args.k, spawn_rngs(seed)["learner"], pr_config=PRConfig(**changes))

        # Untimed: compile (or load) every kernel of both versions, those of the credit phase too
        # (REV's compile afresh in a temporary directory, a few seconds inside a chunk otherwise).
        for make in (rev_learner, new_learner):
            Lockstep(make(args.seed + 1, credit_after=1000), args.seed + 1, args.k).advance(2500)
        sides = [Lockstep(rev_learner(args.seed), args.seed, args.k), Lockstep(new_learner(args.seed), args.seed, args.k)]
        spent: list[list[float]] = [[], []]
        for chunk in range(args.steps // args.chunk):
            for side in ((0, 1) if chunk % 2 == 0 else (1, 0)):
                spent[side].append(sides[side].advance(args.chunk))
    old, new = np.array(spent[0]), np.array(spent[1])
    ratios = old / new
    done = old.size * args.chunk
    same = sides[0].rewards == sides[1].rewards
    print(f"{done} steps of seed {args.seed} (K = {args.k}) in {args.chunk}-step chunks, medians: {args.rev} "
          f"{args.chunk / np.median(old):,.0f} steps/s, working tree {args.chunk / np.median(new):,.0f}; chunk ratio "
          f"{np.median(ratios):.3f} (interquartile {np.percentile(ratios, 25):.3f}-{np.percentile(ratios, 75):.3f}); "
          f"rewards {'the same' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
