"""The experiments command: every output file, with the documented schema (tiny sizes)."""

from __future__ import annotations

import csv
import json

import pytest

from pv_gait.tools.cli import main
from pv_gait.tools.experiments import memory_table


def test_experiment_all_writes_curves_figures_and_summaries(tmp_path, capsys):
    assert main(["experiment", "all", "--seeds", "2", "--steps", "1000", "--jobs", "2", "--out", str(tmp_path), "--quiet"]) == 0
    for name in ("curves.csv", "summary.json", "summary.md", "fig4.png", "fig5.png", "fig6.png", "sensors.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert (tmp_path / "fig4.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["experiments"]) == {"fig4", "fig5", "fig6", "sensors"}
    assert set(summary["experiments"]["fig4"]) == {"pv", "pr", "qlearning", "handcoded", "qlearning_10x"}
    assert set(summary["experiments"]["fig6"]) == {"pv", "pv_order1", "pr", "pr_no_generation"}
    for arms in summary["experiments"].values():
        for s in arms.values():
            assert {"final_mean", "final_ci95", "steps_to_90pct", "tripod_seeds", "values_stored", "seeds"} <= set(s)
            assert 0 <= s["tripod_seeds"] <= s["seeds"]
            assert s["seeds"] == 2
    assert summary["experiments"]["fig4"]["qlearning_10x"]["steps"] == 10000
    assert summary["experiments"]["fig4"]["handcoded"]["final_mean"] > 20  # the rule walks at once
    assert summary["experiments"]["fig4"]["handcoded"]["tripod_seeds"] == 2  # ... a tripod, from any posture
    assert summary["experiments"]["fig6"]["pv"] == summary["experiments"]["fig4"]["pv"]  # same arm, run once
    sensors = summary["experiments"]["sensors"]
    assert sensors["pr_k0"] == summary["experiments"]["fig4"]["pr"]  # identical arms, run once
    assert sensors["pr_k6"] == summary["experiments"]["fig5"]["pr"]
    assert summary["parameters"]["sensors"]["pr_k100"]["task"]["n_irrelevant"] == 100
    assert len({a["final_mean"] for a in sensors.values()}) > 1  # the irrelevant features change the runs
    k100 = sensors["pr_k100"]["final_mean"] - sensors["pr_k0"]["final_mean"]
    assert f"pr_k100 {k100:+.2f}" in (tmp_path / "summary.md").read_text()
    assert summary["memory"][0]["pv_values"] == 23808 and summary["versions"]["numpy"]
    rows = list(csv.DictReader((tmp_path / "curves.csv").open()))
    assert {r["algorithm"] for r in rows} >= {"pv", "qlearning", "handcoded", "pv_order1"}
    assert all(float(r["ci95_low"]) <= float(r["mean"]) <= float(r["ci95_high"]) for r in rows)


def test_memory_comparison_matches_the_paper():
    k0, k6 = memory_table()
    assert (k0["pv_values"], k0["qlearning_values"]) == (23808, 262144)
    assert k0["ratio"] < 0.10  # less than 10% of Q-learning's memory
    assert k6["ratio"] < 0.0015  # below 0.15% with six irrelevant features


def test_bad_arguments_give_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "fig9"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit):
        main(["experiment", "fig4", "--seeds", "0"])
    assert main(["experiment", "fig4", "--steps", "10", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "error: --steps must be at least 1000" in err and "Traceback" not in err


def test_scaling_study_smoke_writes_its_tables_and_plots(tmp_path):
    assert main(["experiment", "scaling", "--seeds", "2", "--steps", "1000", "--jobs", "2", "--out", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "scaling.json").read_text())
    assert set(summary["K"]) == {"0", "6", "24", "100", "500"} and set(summary["mu"]) == {"24", "64", "124", "256", "512"}
    assert summary["K"]["500"]["pv"]["values_stored"] == 3 * (124 + 500) * 64
    assert "qlearning" not in summary["K"]["100"] and summary["K"]["100"]["qlearning_table_values"] == 2**112 * 64
    assert summary["mu"]["124"]["pv"] == summary["K"]["0"]["pv"]
    for name in ("scaling.md", "reward_vs_k.png", "cost_vs_k.png", "reward_vs_mu.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_bench_smoke_writes_the_documented_schema(tmp_path):
    out, md = tmp_path / "results.json", tmp_path / "benchmarks.md"
    assert main(["bench", "--steps", "500", "--repeats", "1", "--warmup-steps", "50", "--ros-steps", "0", "--mujoco-steps", "20",
                 "--json", str(out), "--markdown", str(md)]) == 0
    results = json.loads(out.read_text())
    assert set(results["inprocess"]) == {"pv", "qlearning", "handcoded", "pr"}
    assert {"median", "min", "max", "runs"} <= set(results["inprocess"]["pv"])
    assert set(results["pv_phases_us"]) >= {"features", "action selection", "statistics update", "view management"}
    assert results["memory_values"]["PV (K=0)"] == 23808 and results["machine"]["cores"] >= 1
    assert "| pv |" in md.read_text() and "PR: " in md.read_text() and results["machine"]["numba"] != "not installed"
    assert results["mujoco"]["tripod gait"]["median"] > 0 and results["mujoco"]["physics_steps_per_control_step"] == 165
    assert "MuJoCo hexapod" in md.read_text()
    assert results["warmup_steps"] == 50 and "first ran 50 untimed steps" in md.read_text()


def test_bench_runs_every_algorithm_untimed_before_the_timed_repeats(monkeypatch):
    """The warm-up (where a cold numba cache compiles PR's kernels) comes before every timed run,
    on a seed of its own, and PR's reaches its credit phase; the timed runs are the repeats' seeds,
    interleaved, with the defaults."""
    from pv_gait.core import runner
    from pv_gait.core.learners import ALGORITHMS
    from pv_gait.tools import bench

    calls, credited = [], []

    def recorded(alg, seed, steps, task, **configs):
        calls.append((alg, seed, steps))
        result = runner.run(alg, seed, steps, task, **configs)
        if alg == "pr":
            credited.append(result.learner._late())
        return result

    monkeypatch.setattr(bench, "run", recorded)
    out = bench.bench_inprocess(60, 2, warmup=30)
    assert calls == [(alg, 2, 30) for alg in ALGORITHMS] + [(alg, r, 60) for r in range(2) for alg in ALGORITHMS]
    assert credited == [True, False, False]  # the warm-up past its credit's start, 60 default steps before theirs
    assert all(out[alg]["runs"] == 2 for alg in ALGORITHMS)
    calls.clear()
    bench.bench_inprocess(60, 1, warmup=0)
    assert calls == [(alg, 0, 60) for alg in ALGORITHMS]


def test_sensors_experiment_runs_pr_with_each_irrelevant_setting():
    """`experiment sensors`: issue 13's robustness arms, each with its own task (the run itself is in
    the `all` test above)."""
    from pv_gait.tools.experiments import experiment_arms

    tasks = {arm.label: (arm.algorithm, arm.task.n_irrelevant, arm.task.irrelevant_rate)
             for arm in experiment_arms("sensors")}
    assert tasks == {"pr_k0": ("pr", 0, 0.5), "pr_k6": ("pr", 6, 0.5), "pr_k100": ("pr", 100, 0.5),
                     "pr_k6_rate0.1": ("pr", 6, 0.1), "pr_k6_rate0.9": ("pr", 6, 0.9)}


def test_update_reruns_named_experiments_and_keeps_the_others(tmp_path, capsys):
    args = ["--seeds", "2", "--steps", "1000", "--jobs", "2", "--out", str(tmp_path), "--quiet"]
    assert main(["experiment", "fig4", "fig6", *args]) == 0
    first = json.loads((tmp_path / "summary.json").read_text())
    rows = list(csv.reader((tmp_path / "curves.csv").open()))
    assert main(["experiment", "fig5", "fig4", "--update", *args]) == 0
    second = json.loads((tmp_path / "summary.json").read_text())
    assert list(second["experiments"]) == ["fig4", "fig5", "fig6"]  # the figures' order
    assert second["experiments"]["fig6"] == first["experiments"]["fig6"]  # kept
    untimed = lambda arms: {label: {k: v for k, v in s.items() if k != "steps_per_second"} for label, s in arms.items()}
    assert untimed(second["experiments"]["fig4"]) == untimed(first["experiments"]["fig4"])  # re-run: the same numbers
    assert [r["experiments"] for r in second["runs"]] == [["fig4", "fig6"], ["fig5", "fig4"]]
    new_rows = list(csv.reader((tmp_path / "curves.csv").open()))
    assert sorted(r for r in new_rows if r[0] != "fig5") == sorted(rows)  # fig4 rows replaced by equal ones, fig6 kept
    assert {r[1] for r in new_rows if r[0] == "fig5"} == {"pv", "pr", "qlearning"}
    assert "## fig6" in (tmp_path / "summary.md").read_text()
    capsys.readouterr()
    assert main(["experiment", "fig5", "--update", *args[:3], "1100", *args[4:]]) == 2  # other steps
    assert "was made with 2 seeds and 1000 steps, not 2 and 1100" in capsys.readouterr().err
    assert main(["experiment", "fig5", "--update", *args[:-2], str(tmp_path / "none"), "--quiet"]) == 2
    assert "--update needs the summary.json and curves.csv of an earlier run" in capsys.readouterr().err
    assert main(["experiment", "physics", "fig5", *args]) == 2
    assert "physics runs alone" in capsys.readouterr().err
    assert json.loads((tmp_path / "summary.json").read_text()) == second  # refused runs write nothing
