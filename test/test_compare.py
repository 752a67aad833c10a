"""pv-gait compare: the report from the project's own learners, and a tiny-budget run of each peer adapter."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from pv_gait.tools.cli import main
from pv_gait.tools.peers import PEERS, peers_available, run_peer

MISSING = peers_available()
HAS_AVX2 = " avx2" in Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else False


def test_compare_reports_curves_greedy_scores_memory_and_plots(tmp_path):
    out = tmp_path / "c.json"
    args = ["compare", "--seeds", "2", "--steps", "2000", "--k", "0,2", "--peers", "", "--jobs", "1", "--quiet",
            "--json", str(out), "--markdown", str(tmp_path / "c.md"), "--plots", str(tmp_path / "plots")]
    assert main(args) == 0
    report = json.loads(out.read_text())
    rows = {(r["n_irrelevant"], r["learner"]): r for r in report["rows"]}
    assert set(rows) == {(k, name) for k in (0, 2) for name in ("pv", "qlearning", "pr")}
    assert rows[(0, "pr")]["memory"]["values"] <= 23808 and len(rows[(0, "pr")]["curve_mean"]) == 20
    pv = rows[(0, "pv")]
    assert len(pv["curve_mean"]) == 20 and pv["seeds"] == 2 and pv["memory"]["values"] == 23808
    assert rows[(2, "qlearning")]["memory"]["values"] == 2 ** 14 * 64
    # greedy after 2,000 steps, 2 seeds: measured -4.41; random commands score -41, the worst command -50
    assert pv["greedy_mean"] > -20.0 and pv["seconds_median"] > 0
    assert np.isfinite(pv["plain_greedy_mean"])  # the greedy policy without the loop guard, its ablation
    assert "| learner | setting | online final | greedy | plain greedy |" in (tmp_path / "c.md").read_text()
    assert (tmp_path / "plots" / "compare_k0.png").stat().st_size > 0 and (tmp_path / "plots" / "compare_k2.png").exists()
    assert "| pv | paper |" in (tmp_path / "c.md").read_text()
    assert "![curves](plots/compare_k0.png)" in (tmp_path / "c.md").read_text()  # relative to the markdown


def test_compare_refuses_unknown_peers_and_bad_budgets(tmp_path, capsys):
    assert main(["compare", "--peers", "dqn,alphazero", "--quiet"]) == 2
    assert "unknown peers ['alphazero']" in capsys.readouterr().err
    assert main(["compare", "--peers", "", "--steps", "10", "--quiet"]) == 2
    assert main(["compare", "--peers", "", "--k", "-1", "--quiet"]) == 2


@pytest.mark.skipif(MISSING is not None, reason=f"peer adapters not tested: {MISSING}")
@pytest.mark.parametrize("peer", PEERS)
def test_each_peer_adapter_runs_on_the_environment_with_a_tiny_budget(peer, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    result = run_peer(peer, {}, seed=0, k=2, steps=300)
    assert not list(tmp_path.glob("SB3-*"))  # no log directory left behind (SB3's default logger makes one)
    assert result.rewards.shape == (300,) and np.all(np.isfinite(result.rewards))
    assert set(np.unique(result.rewards)) - {-50.0} and result.rewards.min() >= -50.0  # real env rewards
    assert result.memory["values"] > 0 and result.seconds > 0
    action = result.policy(np.zeros(26, dtype=np.int8), ())
    assert isinstance(action, int) and 0 <= action < 64
    # the loop guard's exclusions: its next best, then the one after
    second = result.policy(np.zeros(26, dtype=np.int8), (action,))
    third = result.policy(np.zeros(26, dtype=np.int8), (action, second))
    assert len({action, second, third}) == 3 and 0 <= min(second, third) and max(second, third) < 64


@pytest.mark.skipif(MISSING is not None, reason=f"peer adapters not tested: {MISSING}")
@pytest.mark.skipif(not HAS_AVX2, reason="the CPU has no AVX2: torch cannot take the pinned path")
def test_a_peer_run_pins_torchs_cpu_path_whatever_the_process_was_started_with():
    """An SB3 run computes on the pinned AVX2 path even in a process told to take the scalar one:
    unpinned, a PPO run's curve depends on the CPU (docs/algorithm.md, "Baselines")."""
    code = ("import torch, os\n"
            "from pv_gait.tools.peers import pin_cpu_path\n"
            "print(pin_cpu_path(), torch.backends.cpu.get_cpu_capability(), os.environ['MKL_CBWR'])\n")
    env = {**os.environ, "ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["AVX2", "AVX2", "AVX2"], out.stdout + out.stderr


def test_run_peer_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown peer"):
        run_peer("sarsa", {}, 0, 0, 10)


def test_compare_runs_the_settings_of_a_tuning_report(tmp_path):
    from pv_gait.tools.tuning import RANGE_NOTES

    tuning = tmp_path / "tuning.json"
    tried = [{"trial": 0, "params": {"delta": 30.0}, "online_final_mean": 1.5},
             {"trial": 1, "params": {"delta": 5.0, "tau": 2}, "online_final_mean": 2.5}]
    tuning.write_text(json.dumps({"pr": {"chosen": {"delta": 5.0, "tau": 2}, "tried": tried, "seeds": [100],
                                         "trials": 2, "steps": 1000, "best_online_final_mean": 2.5,
                                         "complete": True, "ranges": RANGE_NOTES["pr"]},
                                  "ppo": {"tried": [], "complete": False}}))
    out = tmp_path / "c.json"
    args = ["compare", "--seeds", "2", "--steps", "1000", "--k", "0", "--peers", "", "--own", "pr", "--tuning",
            str(tuning), "--jobs", "1", "--quiet", "--json", str(out), "--markdown", str(tmp_path / "c.md"),
            "--plots", str(tmp_path / "plots")]
    assert main(args) == 0
    rows = {(r["learner"], r["setting"]): r for r in json.loads(out.read_text())["rows"]}
    assert set(rows) == {("pr", "paper"), ("pr", "tuned")}
    assert rows[("pr", "tuned")]["params"] == {"delta": 5.0, "tau": 2} and rows[("pr", "paper")]["params"] == {}
    assert rows[("pr", "tuned")]["curve_mean"] != rows[("pr", "paper")]["curve_mean"]
    md = (tmp_path / "c.md").read_text()  # the search's settings, its ranges' reasons, the cost per step
    assert '| pr | 2 | 1.50 | 2.50 | `{"delta": 5.0, "tau": 2}` |' in md and RANGE_NOTES["pr"] in md
    assert "us / step" in md and "ppo" not in md.split("## Settings")[1]
    # a search that chose the defaults: the learner runs once, as `paper`
    from pv_gait.core.learners.partial_rules import PRConfig
    report = json.loads(tuning.read_text())
    report["pr"]["chosen"] = {"delta": PRConfig().delta, "mu": PRConfig().mu}
    tuning.write_text(json.dumps(report))
    assert main(args) == 0
    assert [(r["learner"], r["setting"]) for r in json.loads(out.read_text())["rows"]] == [("pr", "paper")]


@pytest.mark.skipif(MISSING is not None, reason=f"peer adapters not tested: {MISSING}")
def test_compare_tuned_only_runs_a_tuned_peer_without_its_library_defaults(tmp_path):
    tuning = tmp_path / "tuning.json"
    tuning.write_text(json.dumps({"xcs": {"chosen": {"p_explore": 0.1}, "tried": [], "seeds": [100]}}))
    out = tmp_path / "c.json"
    args = ["compare", "--seeds", "1", "--steps", "1000", "--k", "0", "--peers", "xcs", "--own", "", "--tuning",
            str(tuning), "--jobs", "1", "--quiet", "--json", str(out), "--markdown", str(tmp_path / "c.md"),
            "--plots", str(tmp_path / "plots")]
    assert main(args + ["--tuned-only"]) == 0
    assert [(r["learner"], r["setting"]) for r in json.loads(out.read_text())["rows"]] == [("xcs", "tuned")]
    assert main(args) == 0
    assert sorted((r["learner"], r["setting"]) for r in json.loads(out.read_text())["rows"]) == [
        ("xcs", "default"), ("xcs", "tuned")]


def test_compare_refuses_unknown_learners_and_bad_reports(tmp_path, capsys):
    assert main(["compare", "--own", "sarsa", "--peers", ""]) == 2
    (tmp_path / "bad.json").write_text("[]")
    assert main(["compare", "--peers", "", "--tuning", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert "unknown own learners ['sarsa']" in err and "not a pv-gait tune report" in err
