"""``pv-gait experiment warmstart``: a PV learner warmed up on a recorded bag, against one from scratch.

The bag is a real recording of the node graph driven by the hand-coded gait
with some exploration (a random command with probability 0.2), so that it
shows both good commands and what the others do. The warm-up feeds every
recorded transition to the learner without acting (off-policy), with the
target bootstrapping on the action the recorded controller took next
(``next_action``: the recorded policy is evaluated). Then each learner walks
in process for ``steps`` steps; the online average reward (exploration
included) of the first 1,000 and of all steps is compared with learners
starting from scratch on the same seeds, and with the warm-up that
bootstraps on the best action (the plain Q-learning-style target). Why the
target and the exploration in the bag matter: docs/recording.md.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_sim.model import N_ACTIONS
from pv_gait.core.features import N_LEG_FEATURES
from pv_gait.core.learners import PartialViewLearner
from pv_gait.core.offline import learn_from_recording
from pv_gait.core.runner import run
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.stats import mean_ci95
from pv_gait.ros.bag.reading import load_run
from pv_gait.tools.report import markdown_table

#: The three arms: no warm-up, warm-up bootstrapping on the recorded next action, and on the best action.
ARMS = ("scratch", "warm_recorded_target", "warm_max_target")
EARLY = 1000


def warm_learner(transitions: list, seed: int, bootstrap_on_recorded: bool = True) -> PartialViewLearner:
    """A PV learner (the learner stream of ``seed``) trained off-policy on recorded transitions."""
    learner = PartialViewLearner(N_LEG_FEATURES, N_ACTIONS, spawn_rngs(seed)["learner"])
    learn_from_recording(learner, transitions, bootstrap_on_recorded)
    return learner


def compare_warm_start(bag: "str | Path", seeds: int, steps: int) -> dict[str, Any]:
    """Per arm: online average reward over the first 1,000 and all ``steps`` steps, per seed and mean +- CI."""
    recorded = load_run(bag)
    transitions = recorded.transitions_with_next_action()
    _, bag_rewards = recorded.rewards()
    out: dict[str, Any] = {"bag": str(bag), "transitions": len(transitions), "bag_average_reward": float(bag_rewards.mean()),
                           "seeds": seeds, "steps": steps, "arms": {}}
    for arm in ARMS:
        early, whole = [], []
        for seed in range(seeds):
            learner = None if arm == "scratch" else warm_learner(transitions, seed, arm == "warm_recorded_target")
            rewards = run("pv", seed, steps, learner=learner).rewards
            early.append(float(rewards[:EARLY].mean()))
            whole.append(float(rewards.mean()))
        (em, eh), (wm, wh) = mean_ci95(np.array(early)), mean_ci95(np.array(whole))
        out["arms"][arm] = {"first_1000": early, "all": whole, "first_1000_mean": round(float(em), 2),
                            "first_1000_ci95": round(float(eh), 2), "all_mean": round(float(wm), 2), "all_ci95": round(float(wh), 2)}
    return out


def markdown(r: dict[str, Any]) -> str:
    """warmstart.md."""
    lines = ["# Warm start from a recorded bag", "",
             f"Bag: `{r['bag']}` ({r['transitions']:,} transitions, average reward {r['bag_average_reward']:.2f}); "
             f"{r['seeds']} seeds, {r['steps']:,} in-process steps each after the warm-up; online average reward "
             "(exploration included), mean +- 95% CI across seeds.", ""]
    lines += markdown_table(
        ("learner", f"first {EARLY:,} steps", f"all {r['steps']:,} steps"),
        [(arm, f"{v['first_1000_mean']:.2f} +- {v['first_1000_ci95']:.2f}", f"{v['all_mean']:.2f} +- {v['all_ci95']:.2f}")
         for arm, v in r["arms"].items()], "lrr")
    return "\n".join(lines) + "\n"


def run_warmstart(bag: "str | None", seeds: int, steps: int, out: Path, domain_id: int) -> dict[str, Any]:
    """Record the demonstration bag (unless given), compare, write warmstart.json and warmstart.md."""
    out.mkdir(parents=True, exist_ok=True)
    if bag is None:
        from pv_gait.tools.physics import graph_run

        demo = graph_run("demonstration", "hexapod_sim", 3, 1500, out, domain_id, algorithm="handcoded",
                         learner={"handcoded_exploration": 0.2})
        bag = demo["bag"]
    report = compare_warm_start(bag, seeds, steps)
    (out / "warmstart.json").write_text(json.dumps(report, indent=1) + "\n")
    (out / "warmstart.md").write_text(markdown(report))
    return report
