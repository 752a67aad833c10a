"""`pv-gait tune`: every learner gets the same search; each search starts at its hand-written baseline."""

from __future__ import annotations

import json

import optuna
import pytest

from pv_gait.tools.cli import main
from pv_gait.tools.tuning import BASELINES, LEARNERS, suggest


@pytest.mark.parametrize("learner", LEARNERS)
def test_each_baseline_lies_inside_its_search_space(learner: str) -> None:
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    study.enqueue_trial(BASELINES[learner])
    trial = study.ask()
    params = suggest(trial, learner)
    assert params == BASELINES[learner]
    for name, value in params.items():
        dist = trial.distributions[name]
        assert dist._contains(dist.to_internal_repr(value)), (name, value)


def test_the_issue_dqn_configuration_is_dqns_baseline() -> None:
    dqn = BASELINES["dqn"]
    assert (dqn["gamma"], dqn["learning_rate"], dqn["train_freq"], dqn["target_update_interval"]) == (0.9, 1e-3, 1, 500)
    assert (dqn["exploration_fraction"], dqn["exploration_final_eps"], dqn["net_width"], dqn["learning_starts"]) == (
        0.2, 0.05, 256, 1000)


def test_tune_runs_the_search_and_saves_every_trial(tmp_path, capsys) -> None:
    out = tmp_path / "tuning.json"
    assert main(["tune", "--learners", "pr", "--trials", "3", "--steps", "1000", "--seeds", "2", "--json", str(out),
                 "--quiet"]) == 0
    report = json.loads(out.read_text())["pr"]
    assert report["complete"] and len(report["tried"]) == 3 and report["seeds"] == [100, 101]
    assert report["tried"][0]["params"] == BASELINES["pr"]
    assert all(len(t["finals"]) == 2 and -50 <= t["online_final_mean"] <= 50 for t in report["tried"])
    assert report["best_online_final_mean"] == max(t["online_final_mean"] for t in report["tried"])
    assert report["ranges"].startswith("eta 3-20")  # the reasons for the search space travel with the report
    assert "pr: best" in capsys.readouterr().out


def test_tune_refuses_bad_input(tmp_path, capsys) -> None:
    assert main(["tune", "--learners", "sarsa", "--json", str(tmp_path / "t.json")]) == 2
    assert "unknown learners ['sarsa']" in capsys.readouterr().err
    (tmp_path / "list.json").write_text("[1, 2]")
    assert main(["tune", "--learners", "pr", "--json", str(tmp_path / "list.json")]) == 2
    assert "does not hold a tuning report" in capsys.readouterr().err
    (tmp_path / "broken.json").write_text("{")
    assert main(["tune", "--learners", "pr", "--json", str(tmp_path / "broken.json")]) == 2
    assert "broken.json is not JSON" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["tune", "--trials", "0"])


def test_tune_resumes_an_interrupted_search_without_running_its_trials_again(tmp_path, capsys) -> None:
    """--resume: the recorded trials keep their recorded scores (a marker score no run could
    give proves they were not re-run), the missing ones run; other seeds are refused."""
    out = tmp_path / "tuning.json"
    assert main(["tune", "--learners", "pr", "--trials", "2", "--steps", "1000", "--json", str(out), "--quiet"]) == 0
    report = json.loads(out.read_text())
    recorded = report["pr"]["tried"]
    recorded[1]["online_final_mean"] = 999.0
    report["pr"] = {"tried": recorded, "complete": False, "seeds": [100, 101], "steps": 1000}
    out.write_text(json.dumps(report))
    assert main(["tune", "--learners", "pr", "--trials", "3", "--steps", "1000", "--json", str(out), "--quiet",
                 "--resume"]) == 0
    resumed = json.loads(out.read_text())["pr"]
    assert resumed["complete"] and resumed["resumed_after"] == 2 and len(resumed["tried"]) == 3
    assert resumed["tried"][:2] == recorded and resumed["chosen"] == recorded[1]["params"]
    assert len(resumed["tried"][2]["finals"]) == 2 and resumed["tried"][2]["online_final_mean"] < 50
    assert "resuming after 2 recorded trials" in capsys.readouterr().out
    assert main(["tune", "--learners", "pr", "--trials", "3", "--steps", "1000", "--json", str(out), "--quiet",
                 "--resume"]) == 0  # a complete search is not run again
    assert json.loads(out.read_text())["pr"] == resumed and "complete in" in capsys.readouterr().out
    report["pr"]["complete"] = False
    out.write_text(json.dumps(report))
    assert main(["tune", "--learners", "pr", "--trials", "3", "--steps", "2000", "--json", str(out), "--resume"]) == 2
    assert "not [100, 101] with 2000" in capsys.readouterr().err
