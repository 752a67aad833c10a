"""The pv-gait command line and parameter files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pv_gait.core.params import config_dir, load_params, params_from_dict
from pv_gait.tools.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_parameter_files_load_with_the_paper_s_values():
    paper = load_params(config_dir() / "paper.yaml")
    assert (paper.pv.gamma, paper.pv.beta, paper.pv.eta, paper.pv.delta, paper.pv.tau, paper.pv.mu, paper.pv.lam) == (
        0.9, 0.99, 10, 10.0, 3, 124, 0.95)
    assert paper.task.n_irrelevant == 0 and paper.q.alpha == 0.1 and paper.q.epsilon == 0.1
    assert load_params(config_dir() / "irrelevant_features.yaml").task.n_irrelevant == 6


def test_config_is_found_in_the_source_tree():
    assert config_dir() == ROOT / "config" or (config_dir() / "paper.yaml").is_file()


@pytest.mark.parametrize("values,message", [
    ({"mu": "many"}, "must be of type int"),
    ({"gama": 0.9}, "unknown parameters"),
    ({"beta": 1.5}, "must be in"),
    ({"algorithm": "sarsa"}, "must be one of"),
    ({"seed": -1}, "must be in \\[0"),
    ({"reset_every": True}, "must be an integer"),
])
def test_invalid_parameters_are_rejected_clearly(values, message):
    with pytest.raises(ValueError, match=message):
        params_from_dict(values)


def test_bad_parameter_files_are_rejected_clearly(tmp_path):
    bad = tmp_path / "bad.yaml"
    for text, message in [("[1, 2", "not valid YAML"), ("just text", "must map node names"),
                          ("/**:\n  params: {}\n", "no 'ros__parameters'"), ("/**:\n  ros__parameters:\n    mu: 3.5\n", "must be of type int")]:
        bad.write_text(text)
        with pytest.raises(ValueError, match=message):
            load_params(bad)
    with pytest.raises(ValueError, match="cannot read parameter file"):
        load_params(tmp_path / "missing.yaml")


def test_demo_runs_and_reports(capsys):
    assert main(["demo", "--steps", "3000", "--quiet", "--algorithm", "handcoded"]) == 0
    out = capsys.readouterr().out
    assert "final average reward" in out and "step (L1,L3,R2)" in out


def test_demo_with_pv_prints_learned_views(capsys):
    assert main(["demo", "--steps", "3000", "--quiet", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert "most relevant learned views" in out and "predicts" in out


def test_cli_errors_are_one_line_without_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    tau: 0\n")
    proc = subprocess.run([sys.executable, "-m", "pv_gait.tools.cli", "demo", "--params-file", str(bad), "--quiet"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "'tau' must be in [1, 10000], got 0" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "pv_gait.tools.cli", "demo", "--steps", "-3"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_soak_smoke_reports_memory_and_view_cap(capsys):
    assert main(["soak", "--steps", "4000", "--chunk", "1000"]) in (0, 1)
    out = capsys.readouterr().out
    assert "RSS" in out and "views within the cap: True" in out
