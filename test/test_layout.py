"""The layering of the package: the import-linter contracts, and what each node really loads.

The contracts (``.importlinter``) say who may import whom; the fresh-interpreter
checks say what a node process executes when it starts, parents' ``__init__``
and lazy imports of module level included.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_layering_contracts_hold():
    from importlinter import cli

    os.chdir(ROOT)  # the .importlinter file of the checkout
    assert cli.lint_imports(no_cache=True) == cli.EXIT_STATUS_SUCCESS


def loaded_by(module: str) -> set[str]:
    """Modules in sys.modules after importing ``module`` in a fresh interpreter."""
    code = f"import json, sys, importlib; importlib.import_module({module!r}); print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT, env=os.environ)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("node", ["hexapod_sim.sim_node", "hexapod_sim.mujoco_node"])
def test_a_robot_node_loads_no_learner_no_task_and_no_gymnasium(node):
    loaded = loaded_by(node)
    assert node in loaded and "rclpy" in loaded
    ours = {m for m in loaded if m.startswith("pv_gait")}
    assert not {m for m in loaded if m.split(".")[0] == "gymnasium"}
    assert not {m for m in ours if m.startswith(("pv_gait.core.learners", "pv_gait.core.task", "pv_gait.core.envs",
                                                "pv_gait.tools", "pv_gait.ros.graph", "pv_gait.ros.bag"))}
    # all the robot side reaches of the learning package: contract, node support (with its intra-process
    # delivery for containers) and the seeded streams
    assert ours == {"pv_gait", "pv_gait.ros", "pv_gait.ros.contract", "pv_gait.ros.node_support",
                    "pv_gait.ros.intra_process", "pv_gait.core", "pv_gait.core.seeding"}


@pytest.mark.parametrize("module", ["pv_gait.core.runner", "pv_gait.core.persistence", "pv_gait.core.steplog",
                                    "pv_gait.core.envs", "pv_gait.core.arms", "pv_gait.core.offline"])
def test_the_core_loads_no_ros(module):
    loaded = loaded_by(module)
    assert module in loaded
    assert not {m for m in loaded if m.split(".")[0] in ("rclpy", "rcl_interfaces", "sensor_msgs", "nav_msgs", "std_msgs",
                                                          "diagnostic_msgs", "builtin_interfaces", "rosgraph_msgs")}
    assert not {m for m in loaded if m.startswith(("pv_gait.ros", "pv_gait.tools"))}


@pytest.mark.parametrize("node", ["pv_gait.ros.learner_node", "pv_gait.ros.feature_detector_node", "pv_gait.ros.recorder_node"])
def test_a_learning_side_node_loads_no_command_module(node):
    loaded = loaded_by(node)
    assert node in loaded
    assert not {m for m in loaded if m.startswith("pv_gait.tools")}
    if node != "pv_gait.ros.learner_node":
        assert not {m for m in loaded if m.startswith("pv_gait.core.learners")}


def test_importing_the_package_loads_nothing_else():
    assert {m for m in loaded_by("pv_gait") if m.startswith("pv_gait")} == {"pv_gait"}
