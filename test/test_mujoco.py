"""The MuJoCo hexapod: physics agrees with the kinematic model where it should, the veto matches
the physics, measurements come from the physics, and the bridge node keeps the contract."""

from __future__ import annotations

import os

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from hexapod_sim.model import LEGS, TRIPOD_A, TRIPOD_B, action_from_legs
from hexapod_sim.mujoco_model import MujocoHexapod, PhysicsConfig
from hexapod_sim.mujoco_node import HexapodMujocoNode
from pv_gait.core.steplog import StepLog
from pv_gait.ros import contract

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`

TRIPOD_POSTURE = [-25.0 if leg in ("L1", "L3", "R2") else 25.0 for leg in LEGS]  # tripod A behind


def robot(seed: int = 0, veto: bool = True) -> MujocoHexapod:
    return MujocoHexapod(np.random.default_rng(seed), veto=veto)


def test_open_loop_tripod_gait_walks_about_50_per_step_and_straight():
    r = robot()
    r.reset(TRIPOD_POSTURE)
    results = [r.step((TRIPOD_A, 0, TRIPOD_B, 0)[k % 4]) for k in range(24)]
    assert not any(res.vetoed or res.fell for res in results)
    per_tripod_step = np.array([res.advance for res in results]).reshape(-1, 2).sum(axis=1)
    # Measured 44-46.5 mm (feet slip a little on their arcs): within 15% of the scaled 50.
    assert np.all(np.abs(per_tripod_step - 50.0) < 7.5), per_tripod_step
    assert abs(r.yaw) < 0.05 and r.tilt < 0.03


def test_commands_the_check_vetoes_tilt_the_body_far_more_than_any_accepted_support():
    r = robot(veto=False)
    rng = np.random.default_rng(1)
    accepted, vetoed = [], []
    for _ in range(40):
        r.reset()
        action = int(rng.integers(64))
        ok = r.plan(action) is not None
        r.step(action)
        (accepted if ok else vetoed).append(r.max_tilt)
    assert accepted and vetoed
    assert max(accepted) < 0.05  # measured 0.022 rad
    assert np.median(vetoed) > 3 * max(accepted)  # measured median 0.22 rad
    for legs, posture in ((["L1", "L2", "L3"], None), (["L1", "R1"], [-20.0, -20.0, 0.0, -20.0, -20.0, 0.0])):
        r.reset(posture)
        action = action_from_legs(legs)
        assert r.plan(action) is None  # the check rejects it ...
        result = r.step(action)  # ... and executed anyway, the robot falls over
        assert result.fell and r.max_tilt > 0.15


def test_the_veto_keeps_the_robot_still_and_it_never_falls_under_random_commands():
    r = robot(seed=2)
    rng = np.random.default_rng(2)
    vetoes = 0
    for _ in range(60):
        x = r.body_x
        result = r.step(int(rng.integers(64)))
        assert not result.fell and r.max_tilt < 0.05
        if result.vetoed:
            vetoes += 1
            assert abs(r.body_x - x) < 1e-3 and result.advance == 0.0
    assert vetoes > 10


def test_leg_states_are_measured_by_the_physics_not_copied_from_the_commands():
    r = robot(seed=3)
    r.reset(TRIPOD_POSTURE)
    _, _, force = r.measure()
    assert np.all(force > 0.5) and force.sum() == pytest.approx(r.model.body_subtreemass[1] * 9.81, rel=0.05)
    r.step(TRIPOD_A)
    alpha, lift, force = r.measure()
    lifted = np.array([leg in ("L1", "L3", "R2") for leg in LEGS])
    assert np.array_equal(r.in_air, lifted)
    assert np.all(force[lifted] == 0.0) and np.all(force[~lifted] > 1.0)
    assert np.all(lift[lifted] > 0.4) and np.all(np.abs(alpha[lifted] - 0.4) < 0.02)
    assert np.all(alpha[~lifted] < -0.35)  # the supporting tripod swung back


def test_physics_is_deterministic_per_seed():
    runs = []
    for _ in range(2):
        r = robot(seed=7)
        actions = np.random.default_rng(0).integers(64, size=25)
        runs.append([(res.advance, res.vetoed) for res in map(r.step, map(int, actions))] + [tuple(r.data.qpos)])
    assert runs[0] == runs[1]


def test_physics_config_rejects_geometry_where_tripods_cannot_be_stable():
    with pytest.raises(ValueError):
        PhysicsConfig(leg_pitch=0.04)
    with pytest.raises(ValueError):
        PhysicsConfig(swing_time=0.0)


@pytest.fixture
def ros():
    harness = RosHarness()
    yield harness
    harness.close()


def test_bridge_node_keeps_the_contract_stamps_measured_states_and_veto(ros):
    joints, odom, stab = (ros.record(t) for t in (contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY))
    node = ros.add(HexapodMujocoNode, parameter_overrides=[Parameter("seed", value=4), Parameter("resend_timeout", value=0.2)])
    ros.spin_until(lambda: odom and stab and joints, what="step 0")
    first = contract.parse_stability(stab[-1])
    assert (first.step, first.vetoed, first.episode_start) == (0, False, True)
    legs0 = contract.parse_joint_states(joints[-1])
    assert legs0.step == 0 and not legs0.in_air.any() and legs0.foot_force.sum() > 10.0

    ros.publish(contract.LEG_COMMANDS, contract.command_msg(0, TRIPOD_A))
    ros.spin_until(lambda: any(contract.parse_stability(m).step == 1 for m in stab), what="step 1")
    legs1 = contract.parse_joint_states([m for m in joints if contract.stamp_step(m.header.stamp) == 1][0])
    assert list(legs1.in_air) == [leg in ("L1", "L3", "R2") for leg in LEGS]  # from the contact forces
    assert joints[-1].header.stamp == contract.step_stamp(1)

    ros.publish(contract.LEG_COMMANDS, contract.command_msg(1, action_from_legs(["L2", "R1"])))  # + tripod A up: 4 lifted
    ros.spin_until(lambda: any(contract.parse_stability(m).step == 2 for m in stab), what="step 2")
    report = [contract.parse_stability(m) for m in stab if contract.parse_stability(m).step == 2][0]
    assert report.vetoed
    x1 = [x for s, x in map(contract.parse_odometry, odom) if s == 1][0]
    assert [x for s, x in map(contract.parse_odometry, odom) if s == 2][0] == x1  # nothing moved

    ros.publish(contract.LEG_COMMANDS, contract.command_msg(5, 0))  # a future step
    ros.spin_for(0.5)
    assert node.step == 2 and node.executed == 2 and node.falls == 0
    assert node.monitor.rejected


def test_bridge_feature_detector_and_learner_run_unchanged_through_ros_deterministically(tmp_path):
    import subprocess
    import sys

    outputs = []
    for run in ("a", "b"):  # the same seed twice, lockstep: the same run
        cmd = [sys.executable, "-m", "pv_gait.tools.cli", "bringup", "--robot", "mujoco", "--steps", "300", "--quiet",
               "--domain-id", os.environ["ROS_DOMAIN_ID"], "--log-dir", str(tmp_path / run / "logs"),
               "--runs-dir", str(tmp_path / run / "runs")]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
        assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
        assert "hexapod_mujoco" in proc.stdout and "steps: 300" in proc.stdout and "(finalised)" in proc.stdout
        assert "hexapod_mujoco ready" in (tmp_path / run / "logs" / "hexapod_mujoco.log").read_text()
        outputs.append([line for line in proc.stdout.splitlines() if line.startswith(("average reward", "commands vetoed", "gait"))])
    assert len(outputs[0]) == 3 and outputs[0] == outputs[1]


def test_bridge_realtime_mode_executes_at_its_rate_and_all_descend_without_commands(ros):
    import time

    odom = ros.record(contract.ODOMETRY)
    node = ros.add(HexapodMujocoNode, parameter_overrides=[Parameter("mode", value="realtime"),
                                                           Parameter("control_rate", value=10.0)])
    ros.spin_until(lambda: odom, what="step 0")
    start, t0 = node.step, time.monotonic()
    ros.spin_for(1.5)
    rate = (node.step - start) / (time.monotonic() - t0)
    assert 4.0 <= rate <= 11.0  # paced by the timer (each step's physics takes a few ms)
    assert node.monitor.rejected and all(k.endswith("missed deadline") for k in node.monitor.rejected)
    assert node.falls == 0


def test_physics_experiment_runs_both_robots_and_the_transfer_through_ros(tmp_path):
    import json
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "pv_gait.tools.cli", "experiment", "physics", "--seeds", "1", "--steps", "120",
           "--transfer-steps", "80", "--out", str(tmp_path / "out"), "--domain-id", os.environ["ROS_DOMAIN_ID"]]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    report = json.loads((tmp_path / "out" / "physics.json").read_text())
    assert [r["robot"] for r in report["runs"]] == ["hexapod_sim", "hexapod_mujoco"]
    assert all(r["steps"] == 120 for r in report["runs"])
    assert [r["name"] for r in report["transfer"]] == ["transfer_frozen", "transfer_learning"]
    import re

    def learned(run: str) -> tuple[int, int]:
        log = (tmp_path / "out" / run / "logs" / "learner.log").read_text()
        assert "resumed from" in log
        total, before = re.search(r"(\d+) transitions learned \((\d+) before resuming\)", log).groups()
        return int(total), int(before)

    total, before = learned("transfer_frozen")
    assert total == before > 0  # acted on the loaded checkpoint, learned nothing
    total, before = learned("transfer_learning")
    assert total > before > 0
    assert (tmp_path / "out" / "hexapod_mujoco_seed0" / "analysis" / "gait.png").stat().st_size > 0
    snap = report["runs"][1]["snapshot"]  # rendered where offscreen GL (EGL) exists, else the reason
    assert snap.endswith("snapshot.png") or snap.startswith("not rendered: ")


def _recorded_run(seed: int, steps: int, reset_every: int) -> StepLog:
    """A StepLog as the graph's watcher fills it, from the MuJoCo robot stepped in process with
    random commands and the reset protocol (a new posture every ``reset_every`` steps)."""
    from pv_gait.core.seeding import spawn_rngs

    r = MujocoHexapod(spawn_rngs(seed)["robot"])
    log = StepLog()
    log.add_stability(0, False, True)
    for k, action in enumerate(np.random.default_rng(seed + 100).integers(64, size=steps).tolist()):
        result = r.step(action)
        log.add_command(k, action)
        start = (k + 1) % reset_every == 0
        log.add_stability(k + 1, result.vetoed, start or result.fell)
        if start and not result.fell:
            r.reset()
    return log


def test_the_benchmark_replays_a_runs_own_commands_on_the_physics_and_refuses_other_work():
    """`pv-gait bench`'s yardstick for the MuJoCo loop (issue 16: >= 0.8 of the physics' own
    rate): the run's commands replayed in process from its seed, checked step by step by the
    vetoes; another seed, a dropped episode start or a changed veto is not the run's work."""
    from pv_gait.tools.bench import physics_of_the_run

    log = _recorded_run(5, 24, 8)
    vetoes = [log.vetoed[k] for k in range(1, 25)]
    assert any(vetoes) and not all(vetoes)  # both kinds of step, so that the check compares something
    assert physics_of_the_run(log, 5, 4, 24) > 0
    with pytest.raises(RuntimeError, match="not the run's work"):
        physics_of_the_run(log, 6, 4, 24)  # other postures
    no_reset = _recorded_run(5, 24, 8)
    no_reset.episode_start[8] = False  # the posture the run renewed at step 8 is kept: other vetoes after it
    with pytest.raises(RuntimeError, match="not the run's work"):
        physics_of_the_run(no_reset, 5, 4, 24)
    changed = _recorded_run(5, 24, 8)
    changed.vetoed[20] = not changed.vetoed[20]
    with pytest.raises(RuntimeError, match="of step 19 was"):
        physics_of_the_run(changed, 5, 4, 24)
    del changed.actions[3]
    with pytest.raises(RuntimeError, match="lacks the command or the stability report of 1 of steps 0-23 .the first: step 3"):
        physics_of_the_run(changed, 5, 4, 24)
