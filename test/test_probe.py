"""`pv-gait probe`: settings parsed by the configuration's own field types and checks, and a run that
reports the tuning seeds only."""

from __future__ import annotations

import numpy as np
import pytest

from pv_gait.core.task import TaskConfig
from pv_gait.tools.cli import main
from pv_gait.tools.probe import parse_settings, probe_seed


def test_settings_take_the_type_of_their_field():
    assert parse_settings("pr", ["tau=2", "leg_rules=true", "horizon=100", "claim_tried=False"]) == {
        "tau": 2, "leg_rules": True, "horizon": 100.0, "claim_tried": False}
    assert parse_settings("pv", ["lam=0.5"]) == {"lam": 0.5}


@pytest.mark.parametrize(
    "pairs, words",
    [
        (["tau"], "expected <field>=<value> with a field of PRConfig"),
        (["theta=1"], "expected <field>=<value> with a field of PRConfig"),
        (["tau=two"], "tau takes an integer"),
        (["beta=high"], "beta takes a number"),
        (["leg_rules=yes"], "leg_rules takes true or false"),
        (["delta=-1"], "delta must be >= 0"),
    ],
)
def test_bad_settings_are_refused_before_any_run(pairs, words):
    with pytest.raises(ValueError, match=words):
        parse_settings("pr", pairs)


def test_a_probe_runs_the_tuning_seeds_and_summarises_them(capsys):
    assert main(["probe", "--seeds", "2", "--steps", "300", "--jobs", "1", "--set", "tau=0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("seed 100: final") and lines[1].startswith("seed 101: final")
    assert lines[2].startswith("pr tau=0, 300 steps, tuning seeds 100-101: final ")
    run = probe_seed(("pr", {"tau": 0}, 100, 300, TaskConfig(), True))
    assert lines[0] == (f"seed 100: final {run.final:6.2f}  tripod no   greedy {run.greedy:6.2f}  "
                        f"(without the loop guard {run.plain_greedy:6.2f})")
    again = probe_seed(("pr", {"tau": 0}, 100, 300, TaskConfig(), True))
    assert again == run and np.array_equal(again.curve, run.curve)  # the same seed, the same numbers
    assert run.curve.shape == (3,) and lines[3] == "the mean curve's 1000-step moving average reaches 22.5 never"
    assert main(["probe", "--set", "tau=two"]) == 2


def test_a_probe_runs_the_task_with_irrelevant_features(capsys):
    assert main(["probe", "--seeds", "1", "--steps", "300", "--jobs", "1", "--k", "3", "--rate", "0.2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("pr defaults, K = 3 at rate 0.2, 300 steps, tuning seeds 100-100: final ")
    run = probe_seed(("pr", {}, 100, 300, TaskConfig(n_irrelevant=3, irrelevant_rate=0.2), True))
    assert lines[0] == (f"seed 100: final {run.final:6.2f}  tripod no   greedy {run.greedy:6.2f}  "
                        f"(without the loop guard {run.plain_greedy:6.2f})")
    assert run != probe_seed(("pr", {}, 100, 300, TaskConfig(), True))  # the features reached the run
    with pytest.raises(SystemExit) as exit_:
        main(["probe", "--rate", "1.5"])
    assert exit_.value.code == 2 and "expected a probability in [0, 1], got '1.5'" in capsys.readouterr().err


def test_a_probe_can_measure_the_greedy_policy_with_the_guard_lifting_no_op_bars(capsys):
    assert main(["probe", "--seeds", "1", "--steps", "300", "--jobs", "1", "--no-keep-no-ops"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("pr defaults, the guard lifting no-op bars, 300 steps, tuning seeds 100-100: final ")
    run = probe_seed(("pr", {}, 100, 300, TaskConfig(), False))
    assert f"greedy {run.greedy:6.2f}" in lines[0]
    assert run.plain_greedy == probe_seed(("pr", {}, 100, 300, TaskConfig(), True)).plain_greedy


def test_a_probe_prints_the_renewed_turnovers_of_each_seed(capsys):
    """retry_below far above any reward: the one renewal retry_limit allows (check at step 150) is
    counted and printed; a probe without renewals prints no count (the tests above)."""
    settings = ["--set", "credit_after=100", "--set", "retry_check=50", "--set", "retry_below=1000"]
    assert main(["probe", "--seeds", "1", "--steps", "300", "--jobs", "1", *settings]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    run = probe_seed(("pr", {"credit_after": 100, "retry_check": 50, "retry_below": 1000.0}, 100, 300, TaskConfig(), True))
    assert run.retries == 1 and line.endswith(f"(without the loop guard {run.plain_greedy:6.2f})  retries 1")
