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


def test_the_code_defaults_are_the_paper_s_values():
    """The dataclass defaults themselves (used by every run that passes no file) are pinned,
    not only the shipped file: a changed default would move every in-process result."""
    from pv_gait.core.learners import PVConfig, QConfig
    from pv_gait.core.task import TaskConfig

    assert PVConfig() == PVConfig(gamma=0.9, beta=0.99, eta=10, delta=10.0, tau=3, mu=124, lam=0.95,
                                  generate_views=True)
    assert QConfig() == QConfig(alpha=0.1, epsilon=0.1, gamma=0.9)
    assert (TaskConfig().n_irrelevant, TaskConfig().irrelevant_rate, TaskConfig().reset_every) == (0, 0.5, 200)
    assert load_params(config_dir() / "paper.yaml").pv == PVConfig()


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
    assert main(["soak", "--steps", "4000", "--chunk", "1000"]) == 0  # flat memory and the cap held (measured +0.0%)
    out = capsys.readouterr().out
    assert "RSS" in out and "views within the cap: True" in out and "-> flat" in out


# -- node parameters: one list per node, its --help, docs/interfaces.md, refusals -------------------

NODE_SCRIPTS = ("hexapod_sim", "hexapod_mujoco", "feature_detector", "learner", "recorder")


def _node(script: str, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    """A node executable of the venv, run to its exit."""
    return subprocess.run([str(Path(sys.executable).parent / script), *args], capture_output=True, text=True,
                          timeout=timeout)


def test_known_parameter_names_are_exactly_those_the_nodes_declare():
    from pv_gait.ros.container import COMPONENTS, component
    from pv_gait.ros.node_support import KNOWN_PARAMETERS

    from pv_gait.core.params import NODE_ONLY_PARAMETERS, PARAMETER_NAMES

    assert KNOWN_PARAMETERS == {p.name for name in COMPONENTS for p in component(name).parameters()}
    assert KNOWN_PARAMETERS == set(PARAMETER_NAMES) | NODE_ONLY_PARAMETERS


def test_docs_interfaces_lists_every_parameter_as_the_nodes_declare_them():
    from pv_gait.tools.paramdoc import with_tables

    doc = Path(__file__).resolve().parents[1] / "docs" / "interfaces.md"
    assert with_tables(doc.read_text()) == doc.read_text(), "run: pv-gait params-doc --write"


@pytest.mark.ros
def test_node_help_lists_every_parameter_with_type_default_and_range_and_survives_a_closed_pipe():
    from pv_gait.ros.container import component

    for script in NODE_SCRIPTS:
        out = _node(script, "--help")
        assert out.returncode == 0 and not out.stderr, out.stderr
        rows = {line.split()[0]: line for line in out.stdout.splitlines()[1:] if line.startswith("  ") and len(line.split()) > 3}
        for p in component(script).parameters():
            assert p.name in rows, (script, p.name)
            assert p.type_name in rows[p.name] and p.default_text in rows[p.name] and p.range_text in rows[p.name]
    piped = subprocess.run(f"{Path(sys.executable).parent / 'learner'} --help | head -1", shell=True, capture_output=True,
                           text=True, timeout=30)
    assert piped.stdout.startswith("usage: learner") and "Traceback" not in piped.stderr and "BrokenPipe" not in piped.stderr


@pytest.mark.ros
def test_the_descriptors_a_running_node_declares_are_its_listed_parameters():
    """What --help and the docs show is what the node declares: names, types, ranges."""
    from rcl_interfaces.msg import ParameterType
    from ros_harness import RosHarness

    from pv_gait.ros.feature_detector_node import FeatureDetectorNode

    ros = RosHarness()
    try:
        node = ros.add(FeatureDetectorNode)
        types = {"bool": ParameterType.PARAMETER_BOOL, "integer": ParameterType.PARAMETER_INTEGER,
                 "double": ParameterType.PARAMETER_DOUBLE, "string": ParameterType.PARAMETER_STRING}
        for p in FeatureDetectorNode.parameters():
            descriptor = node.describe_parameter(p.name)
            assert descriptor.type == types[p.type_name] and descriptor.description.startswith(p.description)
            assert node.get_parameter(p.name).value == p.default
            ranges = list(descriptor.integer_range) + list(descriptor.floating_point_range)
            assert [(r.from_value, r.to_value) for r in ranges] == [(p.low, p.high)]
    finally:
        ros.close()


@pytest.mark.ros
@pytest.mark.parametrize("script, args, message", [
    ("feature_detector", ["--ros-args", "--params-file", "/nonexistent/p.yaml"], "--params-file /nonexistent/p.yaml"),
    ("learner", ["--ros-args", "--params-file", "BAD_YAML"], "not valid YAML"),
    ("hexapod_sim", ["--ros-args", "--params-file", "NOT_ROS"], "not a ROS 2 parameter file"),
    ("feature_detector", ["--ros-args", "-p", "nosuchparam:=3"], "unknown parameter(s) nosuchparam"),
    ("hexapod_sim", ["--ros-args", "-p", "control_rate:=fast"], "invalid parameter"),
    ("recorder", ["--ros-args", "-p", "output:=/nonexistent/dir/bag"], "directory /nonexistent/dir does not exist"),
    ("hexapod_sim", ["--ros-args", "-p", "state_file:=/nonexistent/x.state"], "directory /nonexistent does not exist"),
    ("learner", ["--ros-args", "-p", "checkpoint:=/nonexistent/sub/c.npz"], "directory /nonexistent/sub does not exist"),
])
def test_a_node_refuses_a_bad_file_path_or_parameter_in_one_line_with_exit_2(tmp_path, script, args, message):
    (tmp_path / "bad.yaml").write_text("a: [\n")
    (tmp_path / "notros.yaml").write_text("seed: 3\n")
    args = [{"BAD_YAML": str(tmp_path / "bad.yaml"), "NOT_ROS": str(tmp_path / "notros.yaml")}.get(a, a) for a in args]
    out = _node(script, *args)
    assert out.returncode == 2, out.stdout + out.stderr
    errors = [line for line in out.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], out.stderr
    assert "Traceback" not in out.stderr
    assert not Path("/nonexistent").exists()


@pytest.mark.ros
def test_an_integer_is_accepted_for_a_double_parameter(tmp_path):
    from ros_harness import RosHarness
    from rclpy.parameter import Parameter

    from hexapod_sim.sim_node import HexapodSimNode

    ros = RosHarness()
    try:
        node = ros.add(HexapodSimNode, parameter_overrides=[Parameter("control_rate", Parameter.Type.INTEGER, 10),
                                                           Parameter("mode", Parameter.Type.STRING, "realtime")])
        value = node.get_parameter("control_rate").value
        assert value == 10.0 and isinstance(value, float)
    finally:
        ros.close()


@pytest.mark.ros
def test_a_bringup_that_fails_at_start_leaves_no_empty_bag(tmp_path):
    """A robot parameter the robot refuses (a node section of the file): the robot exits 2 at
    start, bringup says why and exits 1, and the bag the recorder had opened is removed."""
    import os

    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    seed: 0\nhexapod_sim:\n  ros__parameters:\n"
                      "    marker_frame: nowhere\n")
    out = subprocess.run([sys.executable, "-m", "pv_gait.tools.cli", "bringup", "--steps", "100", "--quiet",
                          "--params-file", str(params), "--runs-dir", str(tmp_path / "runs"), "--log-dir",
                          str(tmp_path / "logs"), "--domain-id", os.environ["ROS_DOMAIN_ID"]],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "hexapod_sim exited at start" in out.stderr, out.stdout + out.stderr
    assert "removed" in out.stdout and not any((tmp_path / "runs").iterdir())
    assert "must be one of" in (tmp_path / "logs" / "hexapod_sim.log").read_text()


def test_bringup_refuses_a_step_count_the_robot_cannot_take(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pv_gait.tools.cli", "bringup", "--steps", "99999999999999999999",
                          "--runs-dir", str(tmp_path / "runs")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "1..10^12" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "runs").exists()
