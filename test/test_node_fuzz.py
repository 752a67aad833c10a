"""Random and adversarial messages into every node's handlers: rejected and counted, never a crash,
never a step executed out of turn, never an unstable command executed, nothing learned from garbage."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from sensor_msgs.msg import JointState

from hexapod_sim.model import LEGS, is_statically_stable
from hexapod_sim.sim_node import HexapodSimNode
from pv_gait.core.features import feature_names
from pv_gait.ros import contract
from pv_gait.ros.feature_detector_node import FeatureDetectorNode
from pv_gait.ros.learner_node import LearnerNode

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`

floats = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([0.0, 1.0, -1.0, 0.5, 1e308])
names = st.sampled_from(list(LEGS) + list(contract.ALPHA_JOINTS + contract.LIFT_JOINTS) + ["L4", "", "x" * 50] + list(feature_names(0)))
stamps = st.builds(Time, sec=st.integers(0, 3), nanosec=st.integers(0, 999_999_999) | st.sampled_from([0, 100_000_000]))


@st.composite
def joint_states(draw):
    msg = JointState()
    msg.header.stamp = draw(stamps)
    if draw(st.booleans()):  # mostly well-formed names, to get past the first checks
        msg.name = list(draw(st.sampled_from([LEGS, contract.ALPHA_JOINTS + contract.LIFT_JOINTS, feature_names(0)])))
    else:
        msg.name = draw(st.lists(names, max_size=30))
    n = len(msg.name) + draw(st.sampled_from([0, 0, 0, -1, 1]))
    msg.position = draw(st.lists(floats, min_size=max(0, n), max_size=max(0, n)))
    msg.effort = draw(st.lists(floats, min_size=max(0, n), max_size=max(0, n)))
    return msg


@st.composite
def stability(draw):
    status = DiagnosticStatus(name=draw(st.sampled_from([contract.STABILITY_NAME, "other"])))
    status.values = [KeyValue(key=draw(st.sampled_from(["step", "vetoed", "episode_start", "x"])),
                              value=draw(st.sampled_from(["true", "false", "0", "1", "", "yes"])))
                     for _ in range(draw(st.integers(0, 4)))]
    msg = DiagnosticArray(status=[status] * draw(st.integers(0, 2)))
    msg.header.stamp = draw(stamps)
    return msg


@st.composite
def odometry(draw):
    msg = Odometry()
    msg.header.stamp = draw(stamps)
    msg.pose.pose.position.x = draw(floats)
    return msg


@pytest.fixture(scope="module")
def nodes():
    ros = RosHarness()
    sim = ros.add(HexapodSimNode, parameter_overrides=[Parameter("seed", value=1)])
    detector = ros.add(FeatureDetectorNode)
    learner = ros.add(LearnerNode)
    yield ros, sim, detector, learner
    ros.close()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(msg=joint_states())
def test_simulator_never_executes_an_invalid_stale_or_unstable_command(nodes, msg):
    _, sim, _, _ = nodes
    before = (sim.step, sim.executed, sim.vetoes)
    sim.on_command(msg)
    try:
        step, action = contract.parse_command(msg)
        valid = step == before[0]
    except contract.ContractError:
        valid = False
    assert sim.step == before[0] + (1 if valid else 0)
    assert is_statically_stable(~sim.robot.in_air, sim.robot.positions)  # whatever arrived


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(msg=joint_states())
def test_feature_detector_rejects_bad_joint_states(nodes, msg):
    _, _, detector, _ = nodes
    rejected = sum(detector.monitor.rejected.values())
    detector.on_joint_states(msg)
    try:
        contract.parse_joint_states(msg)
    except contract.ContractError:
        assert sum(detector.monitor.rejected.values()) == rejected + 1


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["features", "odometry", "stability"]), data=st.data())
def test_learner_learns_nothing_from_garbage(nodes, kind, data):
    _, _, _, learner = nodes
    learned = learner.learned
    if kind == "features":
        msg = data.draw(joint_states())
        learner.on_features(msg)
    elif kind == "odometry":
        msg = data.draw(odometry())
        learner.on_odometry(msg)
        if not math.isfinite(msg.pose.pose.position.x):
            assert learner.learned == learned
    else:
        learner.on_stability(data.draw(stability()))
    # Learning only ever happens on a complete, valid step following the last decision.
    assert learner.learned - learned in (0, 1)
    if learner.learned > learned:
        assert all(math.isfinite(r) for r in learner.rewards[-1:])
