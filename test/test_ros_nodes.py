"""Each node alone, fed by a test node over real DDS (private domain, see conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from hexapod_sim.model import TRIPOD_A, TRIPOD_B, HexapodModel
from hexapod_sim.sim_node import HexapodSimNode
from pv_gait.core.features import FeatureDetector, feature_names
from pv_gait.core.learners import HandCodedGait
from pv_gait.core.seeding import spawn_rngs
from pv_gait.ros import contract
from pv_gait.ros.feature_detector_node import FeatureDetectorNode
from pv_gait.ros.learner_node import LearnerNode
from pv_gait.ros.node_support import subscription

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`


@pytest.fixture
def ros():
    harness = RosHarness()
    yield harness
    harness.close()


def params(**values) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


# -- the contract's QoS -------------------------------------------------------------

def test_a_monitor_that_matches_the_learner_late_gets_every_command_and_a_robot_reader_no_old_ones(ros):
    from rclpy.node import Node

    from pv_gait.ros.node_support import publisher

    learner = ros.add(lambda context: Node("qos_test_learner", context=context))
    pub = publisher(learner, contract.LEG_COMMANDS)
    for step in range(50):  # published before anybody listens, as by a learner a watcher discovers late
        pub.publish(contract.command_msg(step, step % 64))
    late = ros.add(lambda context: Node("qos_test_late", context=context))
    monitor, robot = [], []
    subscription(late, contract.LEG_COMMANDS, monitor.append, monitor=True)
    subscription(late, contract.LEG_COMMANDS, robot.append)
    ros.spin_until(lambda: pub.get_subscription_count() >= 2, what="both readers matched")
    pub.publish(contract.command_msg(50, 7))
    ros.spin_until(lambda: len(monitor) >= 51 and len(robot) >= 1, what="the commands")
    ros.spin_for(0.3)
    assert [contract.parse_command(m) for m in monitor] == [(k, k % 64) for k in range(50)] + [(50, 7)]
    assert [contract.parse_command(m) for m in robot] == [(50, 7)]


# -- hexapod_sim --------------------------------------------------------------------

def test_simulator_executes_current_commands_vetoes_unstable_ones_and_ignores_stale_ones(ros):
    joints, odom, stab = (ros.record(t) for t in (contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY))
    sim = ros.add(HexapodSimNode, parameter_overrides=params(seed=3, resend_timeout=0.1))
    ros.spin_until(lambda: odom and stab and joints, what="step 0")
    first = contract.parse_stability(stab[-1])
    assert (first.step, first.vetoed, first.episode_start) == (0, False, True)
    assert contract.parse_odometry(odom[-1]) == (0, 0.0)

    reference = HexapodModel(spawn_rngs(3)["robot"])
    expected = reference.step(TRIPOD_A)
    ros.publish(contract.LEG_COMMANDS, contract.command_msg(0, TRIPOD_A))
    ros.spin_until(lambda: any(contract.parse_odometry(m)[0] == 1 for m in odom), what="step 1")
    step1 = [contract.parse_odometry(m) for m in odom if contract.parse_odometry(m)[0] == 1][0]
    assert step1[1] == pytest.approx(expected.advance / 1000.0)
    legs1 = contract.parse_joint_states([m for m in joints if contract.stamp_step(m.header.stamp) == 1][0])
    assert np.array_equal(legs1.in_air, reference.in_air)
    assert np.allclose(legs1.alpha, reference.positions / 25.0 * contract.ALPHA_LIMIT)

    ros.publish(contract.LEG_COMMANDS, contract.command_msg(1, 63))  # lift all six legs
    ros.spin_until(lambda: any(contract.parse_stability(m).step == 2 for m in stab), what="step 2")
    report = [contract.parse_stability(m) for m in stab if contract.parse_stability(m).step == 2][0]
    assert report.vetoed and not report.episode_start
    legs2 = contract.parse_joint_states([m for m in joints if contract.stamp_step(m.header.stamp) == 2][0])
    assert np.array_equal(legs2.alpha, legs1.alpha) and np.array_equal(legs2.in_air, legs1.in_air)  # not executed
    assert [x for s, x in map(contract.parse_odometry, odom) if s == 2][0] == step1[1]

    ros.publish(contract.LEG_COMMANDS, contract.command_msg(0, 0))  # stale
    bad = contract.command_msg(2, 0)
    bad.name = bad.name[:5]  # a leg missing
    ros.publish(contract.LEG_COMMANDS, bad)
    ros.spin_for(0.5)
    assert sim.step == 2 and sim.executed == 2
    assert sum(sim.monitor.rejected.values()) == 2
    assert sim.resends > 0  # the quiet graph got step 2 again


# -- feature_detector ---------------------------------------------------------------

def test_feature_detector_publishes_the_features_of_each_step_and_repeats_them_on_resends(ros):
    out = ros.record(contract.FEATURES)
    node = ros.add(FeatureDetectorNode, parameter_overrides=params(seed=5, n_irrelevant=6))
    positions = np.array([-20.0, 5.0, 25.0, 0.0, -3.0, 25.0])
    in_air = np.array([False, False, True, False, False, True])
    msg = contract.model_joint_states(7, positions, in_air)
    ros.publish(contract.JOINT_STATES, msg)
    ros.spin_for(0.2)
    assert not out  # not before the robot's report of the step
    ros.publish(contract.STABILITY, contract.stability_msg(7, False, True, run="r"))
    ros.spin_until(lambda: len(out) >= 1, what="features")
    step, values = contract.parse_features(out[0], feature_names(6))
    expected = FeatureDetector(spawn_rngs(5)["features"], 6).detect(in_air, positions)
    assert step == 7 and np.array_equal(values, expected)
    ros.publish(contract.JOINT_STATES, msg)  # re-send of step 7
    ros.spin_until(lambda: len(out) >= 2, what="repeated features")
    assert np.array_equal(contract.parse_features(out[1], feature_names(6))[1], values)
    broken = contract.model_joint_states(8, positions, in_air)
    broken.position[0] = float("nan")
    ros.publish(contract.JOINT_STATES, broken)
    ros.publish(contract.STABILITY, contract.stability_msg(8, False, False, run="r"))
    ros.spin_for(0.3)
    assert len(out) == 2 and sum(node.monitor.rejected.values()) == 1
    ros.publish(contract.JOINT_STATES, contract.model_joint_states(9, positions, in_air))
    ros.publish(contract.STABILITY, contract.stability_msg(9, False, False, run="another run"))  # a replay's
    ros.spin_for(0.3)
    assert len(out) == 2  # the joint states of another run's step get no features (and draw no random ones)


# -- learner ---------------------------------------------------------------------------

def feed_step(ros: RosHarness, step: int, features: np.ndarray, distance: float, vetoed: bool = False, start: bool = False) -> None:
    ros.publish(contract.FEATURES, contract.features_msg(step, feature_names(0), features))
    ros.publish(contract.ODOMETRY, contract.odometry_msg(step, distance))
    ros.publish(contract.STABILITY, contract.stability_msg(step, vetoed, start))


def test_learner_acts_learns_minus_50_for_a_veto_and_never_learns_a_step_twice(ros):
    commands = ros.record(contract.LEG_COMMANDS)
    node = ros.add(LearnerNode, parameter_overrides=params(seed=1))
    f0 = FeatureDetector(np.random.default_rng(0)).detect(np.zeros(6, bool), np.full(6, -10.0))
    feed_step(ros, 0, f0, 0.0, start=True)
    ros.spin_until(lambda: len(commands) >= 1, what="command 0")
    step, action = contract.parse_command(commands[0])
    assert step == 0 and 0 <= action < 64 and node.learned == 0

    feed_step(ros, 1, f0, 0.0, vetoed=True)
    ros.spin_until(lambda: len(commands) >= 2, what="command 1")
    assert node.learned == 1 and list(node.rewards) == [-50.0]
    feed_step(ros, 2, f0, 0.025)  # advanced 25 mm = 25 units
    ros.spin_until(lambda: len(commands) >= 3, what="command 2")
    assert node.rewards[-1] == pytest.approx(25.0)

    feed_step(ros, 2, f0, 0.025)  # the robot published step 2 again
    ros.spin_until(lambda: len(commands) >= 4, what="repeated command 2")
    assert contract.parse_command(commands[3]) == contract.parse_command(commands[2])
    assert node.learned == 2

    wrong = contract.features_msg(3, feature_names(1), np.zeros(25, bool))  # layout of K = 1
    ros.publish(contract.FEATURES, wrong)
    ros.spin_for(0.3)
    assert len(commands) == 4 and any("layout" in k for k in node.monitor.rejected)
    assert node.names == feature_names(0) and node.learner.n_features == 24  # it had learned: no adapting
    assert node._refused_layouts == {feature_names(1)}  # reported once, naming both layouts


def test_with_learning_off_the_learner_does_not_repeat_a_command_that_changed_nothing(ros, tmp_path):
    """The deployable policy: greedy on a loaded checkpoint, with the loop guard (pv_gait.core.loop_guard)."""
    from pv_gait.core.learners import make_learner
    from pv_gait.core.persistence import save_checkpoint

    f0 = FeatureDetector(np.random.default_rng(0)).detect(np.zeros(6, bool), np.full(6, -10.0))
    q = make_learner("qlearning", 0, np.random.default_rng(0))
    q._row(f0)[[5, 9, 3]] = 10.0, 8.0, 6.0
    ckpt = save_checkpoint(q, tmp_path / "q.npz", {"learned": 7, "step": 0})
    commands = ros.record(contract.LEG_COMMANDS)
    node = ros.add(LearnerNode, parameter_overrides=params(algorithm="qlearning", checkpoint=str(ckpt), resume=True,
                                                            learn=False))
    for step, distance in enumerate([0.0, 0.0, 0.025, 0.025]):  # the robot stands, stands, advances, stands
        feed_step(ros, step, f0, distance, start=step == 0)
        ros.spin_until(lambda: len(commands) > step, what=f"command {step}")
    # 5, the best; the same situation with nothing gained: the next best, 9; after the advance 5 stays
    # barred, for it left the robot where it was (keep_no_ops): 9 again; standing still after it: 9 is
    # barred too, and the next best is 3.
    assert [contract.parse_command(m)[1] for m in commands] == [5, 9, 9, 3]
    assert node.learned == 7 and node._deployed.guard.loops == 2
    assert node.learner._row(f0).tolist() == q._row(f0).tolist()  # nothing learned


def test_a_learner_that_learned_nothing_adapts_to_the_detectors_layout(ros):
    """The same learner as one configured for K = 2 from the start: same seed, same stream."""
    from pv_gait.core.learners import make_learner

    commands = ros.record(contract.LEG_COMMANDS)
    node = ros.add(LearnerNode, parameter_overrides=params(seed=5))
    f0 = FeatureDetector(np.random.default_rng(0), n_irrelevant=2).detect(np.zeros(6, bool), np.full(6, -10.0))
    ros.publish(contract.ODOMETRY, contract.odometry_msg(0, 0.0))
    ros.publish(contract.STABILITY, contract.stability_msg(0, False, True))
    ros.publish(contract.FEATURES, contract.features_msg(0, feature_names(2), f0))
    ros.spin_until(lambda: len(commands) >= 1, what="command 0")
    assert node.names == feature_names(2) and node.learner.n_features == 26 and not node.monitor.rejected
    fresh = make_learner("pv", 2, spawn_rngs(5)["learner"])
    assert contract.parse_command(commands[0])[1] == fresh.act(f0)


def test_learner_with_the_handcoded_rule_sends_its_commands(ros):
    commands = ros.record(contract.LEG_COMMANDS)
    ros.add(LearnerNode, parameter_overrides=params(algorithm="handcoded"))
    f = FeatureDetector(np.random.default_rng(0)).detect(np.zeros(6, bool), np.array([-25.0, 25, -25, 25, -25, 25]))
    feed_step(ros, 0, f, 0.0, start=True)
    ros.spin_until(lambda: commands, what="command")
    assert contract.parse_command(commands[0]) == (0, HandCodedGait().act(f)) == (0, TRIPOD_A)


def test_invalid_parameter_values_are_refused(ros):
    with pytest.raises(Exception, match="out of range|must be one of"):
        ros.add(LearnerNode, parameter_overrides=params(mu=0))
    with pytest.raises(Exception, match="must be one of"):
        ros.add(HexapodSimNode, parameter_overrides=params(mode="fast"))


def test_realtime_simulator_keeps_its_rate_and_executes_the_latest_command_or_all_descend(ros):
    odom = ros.record(contract.ODOMETRY)
    sim = ros.add(HexapodSimNode, parameter_overrides=params(mode="realtime", control_rate=20.0, seed=1))
    ros.spin_for(1.0)  # nobody commands: the robot steps anyway, with "all descend"
    assert 14 <= sim.step <= 26 and sim.vetoes == 0
    assert sum(n for k, n in sim.monitor.rejected.items() if "deadline" in k) >= sim.step - 1

    def answer(msg):  # a controller that answers every observation at once
        step = contract.parse_odometry(msg)[0]
        ros.publish(contract.LEG_COMMANDS, contract.command_msg(step, (0, TRIPOD_A, 0, TRIPOD_B)[step % 4]))

    subscription(ros.probe, contract.ODOMETRY, answer)
    start, t0 = sim.executed, sim.step
    ros.spin_for(1.0)
    distances = sorted({s: x for s, x in map(contract.parse_odometry, odom)}.items())
    advances = [b[1] - a[1] for a, b in zip(distances, distances[1:]) if a[0] >= t0]
    assert sim.executed - start >= 14  # the rate holds with a controller too
    assert max(advances) == pytest.approx(0.05)  # the tripod gait's 50 mm steps were executed


def test_the_diagnostics_stay_the_same_size_under_10000_different_rejections(ros):
    """A bridge stamping with the wall clock (every stamp different, none on the step grid):
    the learner counts them all under one category, with the last offending message, and
    its /diagnostics status does not grow."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray

    node = ros.add(LearnerNode, parameter_overrides=params(algorithm="handcoded"))
    statuses: list = []
    ros.probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS,
                                  lambda m: statuses.extend(s for s in m.status if s.name == "learner: inputs"), 100)
    ros.spin_until(lambda: statuses, 10.0, "the learner's first status")
    msg = contract.odometry_msg(0, 0.0)

    def burst(first: int, count: int) -> None:
        for k in range(first, first + count):
            msg.header.stamp = Time(sec=k, nanosec=1 + k % 999_999)  # off the step grid, every one different
            node.on_odometry(msg)  # the subscription's own handler, called directly: no DDS losses in the count

    burst(0, 100)
    node.monitor.publish()
    ros.spin_for(0.3)
    small = statuses[-1]
    burst(100, 9900)
    node.monitor.publish()
    ros.spin_for(0.3)
    large = statuses[-1]
    assert node.monitor.rejected == {f"{contract.ODOMETRY}: stamp": 10000}
    values = {kv.key: kv.value for kv in large.values}
    assert values[f"{contract.ODOMETRY}: stamp"] == "10000" and values["rejected"] == "10000"
    assert "9999.000" in values[f"{contract.ODOMETRY}: stamp (last)"]  # the last offender, for the operator
    assert len(large.values) == len(small.values)
    assert sum(len(kv.key) + len(kv.value) for kv in large.values) < 1000


def _feed(ros: RosHarness, step: int, features: np.ndarray, distance: float, run: str, start: bool = False) -> None:
    ros.publish(contract.FEATURES, contract.features_msg(step, feature_names(0), features))
    ros.publish(contract.ODOMETRY, contract.odometry_msg(step, distance))
    ros.publish(contract.STABILITY, contract.stability_msg(step, False, start, run=run))


def test_the_learner_ignores_another_runs_steps_and_resynchronises_to_its_robot(ros):
    """Reports of another run (a replay, a second robot) are never acted on or learned from;
    when its own robot starts counting again from 0, the learner follows within three re-sends."""
    commands = ros.record(contract.LEG_COMMANDS)
    node = ros.add(LearnerNode, parameter_overrides=params(seed=1))
    f0 = FeatureDetector(np.random.default_rng(0)).detect(np.zeros(6, bool), np.full(6, -10.0))
    _feed(ros, 0, f0, 0.0, "live", start=True)
    ros.spin_until(lambda: len(commands) >= 1, what="command 0")
    assert node.run == "live" and contract.command_run(commands[0]) == "live"
    _feed(ros, 2987, f0, 9.0, "replayed")  # a replay far ahead of the robot
    ros.spin_for(0.3)
    assert len(commands) == 1 and node.last.step == 0 and node.learned == 0
    assert node.monitor.rejected[f"{contract.STABILITY}: foreign run"] == 1
    _feed(ros, 1, f0, 0.025, "live")
    ros.spin_until(lambda: len(commands) >= 2, what="command 1")
    assert contract.parse_command(commands[1])[0] == 1 and node.learned == 1 and list(node.rewards) == [25.0]

    for k in range(2, 6):  # the learner walks on to step 5 ...
        _feed(ros, k, f0, 0.025 * k, "live")
        ros.spin_until(lambda: len(commands) >= k + 1, what=f"command {k}")
    for resend in range(1, 5):  # ... then its robot counts from 0 again, re-sending step 0
        _feed(ros, 0, f0, 0.0, "live", start=True)
        ros.spin_for(0.2)
        if resend < 3:
            assert node.last.step == 5
    # the third re-send's report resynchronised it, the fourth re-send is answered
    ros.spin_until(lambda: node.last is not None and node.last.step == 0, what="resynchronised at step 0")
    assert contract.parse_command(commands[-1])[0] == 0 and node.learned == 5


def test_the_robot_executes_no_command_meant_for_another_run(ros):
    sim = ros.add(HexapodSimNode)
    stab = ros.record(contract.STABILITY)
    ros.spin_until(lambda: stab, what="the robot's step 0")
    run = contract.parse_stability(stab[0]).run
    assert run and run == sim.run
    ros.publish(contract.LEG_COMMANDS, contract.command_msg(0, TRIPOD_A, run="another"))
    ros.spin_for(0.3)
    assert sim.step == 0 and sim.monitor.rejected[f"{contract.LEG_COMMANDS}: foreign run"] == 1
    ros.publish(contract.LEG_COMMANDS, contract.command_msg(0, TRIPOD_A, run=run))
    ros.spin_until(lambda: sim.step == 1, what="step 1")
    ros.publish(contract.LEG_COMMANDS, contract.command_msg(1, 0))  # no run named: an external controller, accepted
    ros.spin_until(lambda: sim.step == 2, what="step 2")


def test_implausible_robot_data_is_warned_about_once(ros):
    """Odometry in millimetres instead of metres, a veto reported with level OK, foot forces
    that never support the body: each gets one clear warning (the data is still taken)."""
    from diagnostic_msgs.msg import DiagnosticStatus

    commands = ros.record(contract.LEG_COMMANDS)
    learner = ros.add(LearnerNode, parameter_overrides=params(seed=1))
    f0 = FeatureDetector(np.random.default_rng(0)).detect(np.zeros(6, bool), np.full(6, -10.0))
    for k, x_mm in enumerate((0.0, 25.0, 50.0)):  # a bridge sending millimetres
        _feed(ros, k, f0, x_mm, "r", start=k == 0)
        ros.spin_until(lambda: len(commands) >= k + 1, what=f"command {k}")
    veto = contract.stability_msg(3, True, False, run="r")
    veto.status[0].level = DiagnosticStatus.OK
    ros.publish(contract.FEATURES, contract.features_msg(3, feature_names(0), f0))
    ros.publish(contract.ODOMETRY, contract.odometry_msg(3, 50.0))
    ros.publish(contract.STABILITY, veto)
    ros.spin_until(lambda: len(commands) >= 4, what="command 3")
    assert set(learner.warnings) == {"odometry jump", "veto level"}
    assert "is it in metres" in learner.warnings["odometry jump"] and learner.rewards[-1] == -50.0

    detector = ros.add(FeatureDetectorNode)
    for k in range(FeatureDetectorNode.AIRBORNE_STEPS + 5):  # 0.3 N per foot: every leg "in the air"
        ros.publish(contract.JOINT_STATES, contract.joint_states_msg(k, np.zeros(6), np.zeros(6), np.full(6, 0.3)))
    ros.spin_until(lambda: "airborne" in getattr(detector, "warnings", {}), what="the airborne warning")
    assert "in newtons" in detector.warnings["airborne"]


def test_a_burst_beyond_the_reader_history_is_counted_as_lost_not_silent(ros):
    """5,000 bad commands published before the robot takes any: its reader keeps the last
    1,000 (contract.STEP_QOS.depth), and the 4,000 dropped are counted and reported."""
    from diagnostic_msgs.msg import DiagnosticArray

    sim = ros.add(HexapodSimNode)
    statuses: list = []
    ros.probe.create_subscription(DiagnosticArray, contract.DIAGNOSTICS,
                                  lambda m: statuses.extend(s for s in m.status if s.name == "hexapod_sim: inputs"), 100)
    ros.record(contract.STABILITY)
    ros.publish(contract.LEG_COMMANDS, contract.command_msg(7, 0))  # matches the publisher, sequence number 1
    ros.spin_until(lambda: sum(sim.monitor.rejected.values()) == 1, what="the first command")
    pub = ros._pubs[contract.LEG_COMMANDS]
    future = contract.command_msg(9, 0)
    for _ in range(5000):  # a burst: nothing is taken while it is published
        pub.publish(future)
    ros.spin_until(lambda: sum(sim.monitor.rejected.values()) + sum(sim.monitor.lost.values()) >= 5001, 30.0,
                   "the burst taken and counted")
    assert sum(sim.monitor.rejected.values()) == 1 + contract.STEP_QOS.depth
    assert sim.monitor.lost == {contract.LEG_COMMANDS: 5000 - contract.STEP_QOS.depth}
    sim.monitor.publish()
    ros.spin_until(lambda: any(kv.key == f"{contract.LEG_COMMANDS}: lost" for s in statuses for kv in s.values),
                   what="the loss on /diagnostics")


def test_a_failure_while_a_signal_shuts_the_context_down_is_told_from_a_crash():
    """run_nodes treats a callback's failure as the requested stop only if the context goes down."""
    import threading

    import rclpy

    from pv_gait.ros.node_support import context_shutting_down

    assert not rclpy.ok() and context_shutting_down(0.0)  # no default context: nothing runs
    rclpy.init()
    try:
        assert not context_shutting_down(0.05)  # a live context: a crash
        threading.Timer(0.1, rclpy.shutdown).start()  # as rclpy's signal handling does, a moment later
        assert context_shutting_down(2.0)
    finally:
        rclpy.try_shutdown()


_STUCK_NODE = """
import sys, time
from rclpy.node import Node
from pv_gait.ros.node_support import run_node

class StuckAtShutdown(Node):
    def __init__(self):
        super().__init__("stuck_at_shutdown")
        self.timer = self.create_timer(0.05, self.tell)

    def tell(self):
        print("spinning", flush=True)  # the test signals the node only once it spins
        self.timer.cancel()

    def closing_report(self):
        time.sleep(3600)  # a teardown that never ends

sys.exit(run_node(StuckAtShutdown, []))
"""


def test_a_node_whose_shutdown_hangs_ends_itself_after_the_shutdown_limit():
    """Nobody may be left to escalate (bringup killed): the node bounds its own shutdown."""
    import signal
    import subprocess
    import sys
    import time

    from pv_gait.ros.node_support import SHUTDOWN_LIMIT

    proc = subprocess.Popen([sys.executable, "-c", _STUCK_NODE], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "spinning", proc.stderr.read()
        proc.send_signal(signal.SIGTERM)
        start = time.monotonic()
        proc.wait(timeout=SHUTDOWN_LIMIT + 20)
        elapsed = time.monotonic() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGALRM
    assert SHUTDOWN_LIMIT - 1 < elapsed < SHUTDOWN_LIMIT + 10
