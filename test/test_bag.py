"""Recording to rosbag2 MCAP bags, reading them back with independent readers, recovery, replay, analysis."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_harness import RosHarness

from pv_gait.core.features import feature_names
from pv_gait.core.learners import PartialViewLearner
from pv_gait.core.runner import run
from pv_gait.core.steplog import StepLog
from pv_gait.ros import contract
from pv_gait.ros.bag.reading import load_run
from pv_gait.ros.bag.rosbag import BagError, bag_info, read_messages, recover
from pv_gait.ros.graph import GraphConfig, GraphRun
from pv_gait.ros.node_support import subscription
from pv_gait.ros.recorder_node import RecorderNode
from pv_gait.tools.analyze import analyze

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`


def fields_equal(a, b) -> bool:
    """Field-by-field equality of two ROS messages (or of a ROS message and a decoded mcap_ros2 object)."""
    if isinstance(a, bytes) and isinstance(b, int):  # ROS `byte`: bytes in rclpy, int in mcap_ros2
        return a == bytes([b])
    if hasattr(a, "get_fields_and_field_types"):
        return all(fields_equal(getattr(a, f), getattr(b, f)) for f in a.get_fields_and_field_types())
    if isinstance(a, (list, tuple, np.ndarray)) or (hasattr(a, "__len__") and not isinstance(a, (str, bytes))):
        return len(a) == len(b) and all(fields_equal(x, y) for x, y in zip(a, b))
    return a == b


def published_messages() -> list[tuple[str, object]]:
    names = feature_names(0)
    msgs = []
    for k in range(25):
        positions = np.linspace(-20, 20, 6) + k % 5
        in_air = np.array([k % 2 == 0, False, k % 2 == 0, False, k % 2 == 1, False])
        msgs += [(contract.CLOCK, contract.clock_msg(k)),
                 (contract.JOINT_STATES, contract.model_joint_states(k, positions, in_air)),
                 (contract.ODOMETRY, contract.odometry_msg(k, 0.025 * k)),
                 (contract.STABILITY, contract.stability_msg(k, k % 7 == 3, k == 0)),
                 (contract.FEATURES, contract.features_msg(k, names, np.arange(24) % (k % 3 + 2) == 0)),
                 (contract.LEG_COMMANDS, contract.command_msg(k, (k * 11) % 64))]
    return msgs


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory) -> tuple[Path, list[tuple[str, object]]]:
    """Messages published by a test node, recorded by the recorder node (in this process, over DDS)."""
    bag = tmp_path_factory.mktemp("rt") / "roundtrip"
    ros = RosHarness()
    recorder = ros.add(RecorderNode, parameter_overrides=[Parameter("output", value=str(bag))])
    sent = published_messages()
    pubs = {t: ros.probe.create_publisher(contract.TOPIC_TYPES[t], t, contract.TOPIC_QOS[t]) for t in contract.TOPIC_TYPES}
    ros.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()), 10, "recorder subscriptions")
    ros.spin_for(0.3)
    for topic, msg in sent:
        pubs[topic].publish(msg)
        ros.spin_for(0.002)
    expected = {t: sum(1 for tt, _ in sent if tt == t) for t in pubs}
    expected[contract.CLOCK] = None  # keep-last-1 QoS may merge clock messages
    ros.spin_until(lambda: all(n is None or recorder.seen.get(t, 0) >= n for t, n in expected.items()), 10, "recording")
    recorder.writer.close()
    ros.close()
    return bag, sent


def test_bag_layout_follows_rosbag2(recorded_bag):
    bag, sent = recorded_bag
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "roundtrip_0.mcap"]
    info = bag_info(bag)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["relative_file_paths"] == ["roundtrip_0.mcap"]
    from mcap.reader import make_reader

    with (bag / "roundtrip_0.mcap").open("rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
        joint = next(s for s in summary.schemas.values() if s.name == "sensor_msgs/msg/JointState").data.decode()
        assert "MSG: std_msgs/Header" in joint and "MSG: builtin_interfaces/Time" in joint and "=" * 80 in joint
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert qos[0]["reliability"] == "reliable"
        meta = list(reader.iter_metadata())
        assert meta[0].name == "rosbag2" and "serialized_metadata" in meta[0].metadata
        assert summary.chunk_indexes  # chunked


def test_round_trip_every_message_equal_field_by_field_in_order(recorded_bag):
    bag, sent = recorded_bag
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    for topic in (contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY, contract.FEATURES, contract.LEG_COMMANDS):
        mine = [m for t, m in sent if t == topic]
        # rclpy deserialisation of the raw bytes
        decoded = [deserialize_message(m.data, contract.TOPIC_TYPES[topic]) for m in read_messages(bag, {topic})]
        assert len(decoded) == len(mine), topic
        assert all(a == b for a, b in zip(mine, decoded)), topic
        # mcap_ros2's own decoder, from the ros2msg schema in the file
        with next(bag.glob("*.mcap")).open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            other = [d for _, _, _, d in reader.iter_decoded_messages(topics=[topic], log_time_order=True)]
        assert len(other) == len(mine) and all(fields_equal(a, b) for a, b in zip(mine, other)), topic


def test_an_independent_rosbag2_reader_agrees_with_metadata(recorded_bag):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag, _ = recorded_bag
    info = bag_info(bag)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        assert reader.message_count == info["message_count"]
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[contract.ODOMETRY] == "nav_msgs/msg/Odometry"
        odom = [store.deserialize_cdr(raw, conn.msgtype) for conn, _, raw in reader.messages() if conn.topic == contract.ODOMETRY]
        assert [round(m.pose.pose.position.x, 6) for m in odom] == [round(0.025 * k, 6) for k in range(25)]
        assert reader.duration == info["duration"]["nanoseconds"] + 1  # rosbags counts the end inclusively


def _messages_in_file_order(mcap_path: Path) -> list[tuple[str, bytes]]:
    from mcap.reader import make_reader

    with mcap_path.open("rb") as fh:
        return [(c.topic, m.data) for _, c, m in make_reader(fh).iter_messages(log_time_order=False)]


@settings(max_examples=25, deadline=None)
@given(fraction=st.floats(0.0, 1.0))
def test_truncated_bag_recovers_its_complete_chunks_and_reports(recorded_bag, tmp_path_factory, fraction):
    bag, _ = recorded_bag
    source = bag / "roundtrip_0.mcap"
    original = _messages_in_file_order(source)
    data = source.read_bytes()
    cut = int(len(data) * fraction)
    work = tmp_path_factory.mktemp("cut")
    (work / "cut.mcap").write_bytes(data[:cut])
    if cut < 8:  # not even the MCAP magic is left: refused, nothing written
        with pytest.raises(BagError, match="not an MCAP file"):
            recover(work / "cut.mcap", work / "recovered")
        assert not (work / "recovered").exists()
        return
    report = recover(work / "cut.mcap", work / "recovered")
    got = _messages_in_file_order(work / "recovered" / "recovered_0.mcap")
    assert got == original[: len(got)]  # a clean prefix: nothing garbled, nothing reordered
    assert sum(report.messages.values()) == len(got)
    assert report.bytes_used <= cut and report.bytes_total == cut
    text = "\n".join(report.lines())
    assert "recovered" in text and "lost" in text
    if cut == len(data):
        assert len(got) == len(original)
    assert (work / "recovered" / "metadata.yaml").exists()


def test_recover_leaves_out_a_topic_whose_type_name_is_damaged(recorded_bag, tmp_path):
    """A bit flipped in a schema's type name (found by the fuzz test): recover reports, never raises."""
    bag, _ = recorded_bag
    data = bytearray((bag / "roundtrip_0.mcap").read_bytes())
    name = b"diagnostic_msgs/msg/DiagnosticArray"
    at = data.find(name)
    assert at >= 0
    while at >= 0:  # every copy of the schema record (data section and summary)
        data[at] ^= 1  # 'd' -> 'e'
        at = data.find(name, at + 1)
    (tmp_path / "f.mcap").write_bytes(bytes(data))
    report = recover(tmp_path / "f.mcap", tmp_path / "out")
    assert report.unreadable and all(n > 0 for n in report.unreadable.values())
    assert not set(report.unreadable) & set(report.messages)  # the other topics are all copied
    assert sum(report.messages.values()) == len(_messages_in_file_order(tmp_path / "out" / "out_0.mcap"))
    assert any("unknown message type" in line for line in report.lines())


def test_unreadable_bags_give_clear_errors(tmp_path):
    with pytest.raises(BagError, match="no bag"):
        list(read_messages(tmp_path / "missing"))
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="cannot read"):
        list(read_messages(tmp_path / "junk.mcap"))
    with pytest.raises(BagError, match="metadata.yaml"):
        bag_info(tmp_path)


@pytest.mark.parametrize("damage", ["cut", "flip", "metadata"])
def test_bag_info_checks_the_file_and_reports_a_cut_or_damaged_bag_with_exit_1(recorded_bag, tmp_path, damage, capsys):
    """`pv-gait bag info` does not trust metadata.yaml: a bag cut in the middle, with a flipped
    byte, or whose metadata counts are wrong, is reported as such and the exit status is 1."""
    import shutil

    from pv_gait.ros.bag.rosbag import check_bag
    from pv_gait.tools.cli import main

    bag, _ = recorded_bag
    assert check_bag(bag) == []
    assert main(["bag", "info", str(bag)]) == 0
    assert "the file is complete" in capsys.readouterr().out
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    mcap = copy / "roundtrip_0.mcap"
    data = bytearray(mcap.read_bytes())
    if damage == "cut":
        mcap.write_bytes(bytes(data[: len(data) // 2]))
    elif damage == "flip":
        data[len(data) // 3] ^= 0xFF
        mcap.write_bytes(bytes(data))
    else:
        meta = yaml.safe_load((copy / "metadata.yaml").read_text())
        meta["rosbag2_bagfile_information"]["topics_with_message_count"][0]["message_count"] += 1
        (copy / "metadata.yaml").write_text(yaml.safe_dump(meta))
    problems = check_bag(copy)
    assert problems
    assert main(["bag", "info", str(copy)]) == 1
    out = capsys.readouterr()
    assert "NOT complete" in out.out and out.err.count("pv-gait bag info:") == len(problems)


def test_recover_refuses_a_file_that_is_not_an_mcap_bag(tmp_path, capsys):
    from pv_gait.tools.cli import main

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(BagError, match="not an MCAP file"):
        recover(junk, tmp_path / "out")
    assert main(["bag", "recover", str(junk), "--out", str(tmp_path / "out")]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# -- a real lockstep run, recorded --------------------------------------------------------

@pytest.fixture(scope="module")
def graph_run(tmp_path_factory) -> tuple[Path, StepLog]:
    """1500 lockstep steps of the hand-coded gait through the three node processes, recorded."""
    tmp = tmp_path_factory.mktemp("graph")
    bag = tmp / "handcoded"
    config = GraphConfig(steps=1500, log_dir=tmp, seed=3, algorithm="handcoded", record=bag,
                         domain_id=int(os.environ["ROS_DOMAIN_ID"]), max_restarts=0, stall_timeout=120.0)
    with GraphRun(config) as graph:
        log = graph.follow()
    assert not graph.failed_nodes
    return bag, log


def test_analysis_of_a_recorded_run_matches_the_run_log(graph_run, tmp_path):
    bag, log = graph_run
    summary = analyze(bag, tmp_path / "analysis", window=100)
    for name in ("learning_curve.png", "learning_curve.csv", "gait.png", "summary.json", "summary.md"):
        assert (tmp_path / "analysis" / name).stat().st_size > 0
    _, rewards = log.rewards()
    assert summary["steps"] == 1500
    assert summary["average_reward"] == pytest.approx(rewards.mean(), abs=1e-3)
    assert summary["final_average_reward"] == pytest.approx(rewards[-100:].mean(), abs=1e-3)
    assert summary["vetoed"] == 0 and summary["tripod_gait"]
    assert json.loads((tmp_path / "analysis" / "summary.json").read_text())["steps"] == 1500


def test_recorded_markers_show_the_measured_robot_and_its_support(graph_run):
    """/hexapod/markers of a recorded run, decoded by an independent reader (rosbags): the
    feet are where the recorded joint states and odometry of the same step put them, the
    support polygon's vertices are supporting feet and enclose every one of them, and the
    centre of mass lies inside it after every accepted command."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from hexapod_sim.model import ALPHA_LIMIT, LEG_ROW, Geometry
    from hexapod_sim.scene import point_in_polygon

    bag, log = graph_run
    store = get_typestore(Stores.ROS2_JAZZY)
    markers, joints = [], {}
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[contract.MARKERS] == "visualization_msgs/msg/MarkerArray"
        assert types[contract.POSE] == "geometry_msgs/msg/PoseStamped"
        for conn, _, raw in reader.messages():
            if conn.topic == contract.MARKERS:
                markers.append(store.deserialize_cdr(raw, conn.msgtype))
            elif conn.topic == contract.JOINT_STATES:
                msg = store.deserialize_cdr(raw, conn.msgtype)
                joints[msg.header.stamp.sec * 10 + msg.header.stamp.nanosec // 100_000_000] = msg
    assert len(markers) >= 5  # 10 Hz over a run of a few seconds
    geometry, checked = Geometry(), 0
    for array in markers:
        by_ns: dict[str, list] = {}
        for m in array.markers:
            assert m.header.frame_id == "odom"
            by_ns.setdefault(m.ns, []).append(m)
        assert set(by_ns) == set(contract.MARKER_NAMESPACES)
        stamp = array.markers[0].header.stamp
        step = stamp.sec * 10 + stamp.nanosec // 100_000_000
        assert all(len(ms) == 1 for ms in by_ns.values())
        feet = by_ns["feet"][0].points  # a sphere list in LEGS order
        xy = np.array([(p.x, p.y) for p in feet])
        on_ground = np.array([p.z == 0.0 for p in feet])
        green = np.array([c.g > c.r for c in by_ns["feet"][0].colors])
        np.testing.assert_array_equal(green, on_ground)  # supporting feet drawn green, the others orange
        legs = by_ns["legs"][0].points  # a line list: hip, foot of each leg
        np.testing.assert_allclose([(p.x, p.y) for p in legs[1::2]], xy)
        if step in joints and step in log.odometry:  # the same step's measurement
            alpha = np.array(joints[step].position[:6])
            expected_x = log.odometry[step] + (np.array(LEG_ROW) * geometry.leg_pitch
                                               + alpha / ALPHA_LIMIT * geometry.half_swing) / 1000.0
            np.testing.assert_allclose(xy[:, 0], expected_x, atol=1e-9)
            np.testing.assert_array_equal(on_ground, np.array(joints[step].effort[6:]) >= contract.CONTACT_THRESHOLD)
        polygon = np.array([(p.x, p.y) for p in by_ns["support"][0].points])
        assert np.allclose(polygon[0], polygon[-1])  # a closed line
        vertices = polygon[:-1]
        supporting = {tuple(np.round(v, 9)) for v in xy[on_ground]}
        assert {tuple(np.round(v, 9)) for v in vertices} <= supporting
        for foot in xy[on_ground]:  # every supporting foot inside or on the polygon
            edges = np.roll(vertices, -1, axis=0) - vertices
            rel = foot - vertices
            assert np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= -1e-12)
        com = by_ns["com"][0].pose.position
        if step > 0 and step in log.vetoed and not log.vetoed[step] and not log.episode_start.get(step, False):
            assert point_in_polygon(np.array([com.x, com.y]), vertices)
            assert by_ns["com"][0].color.g > by_ns["com"][0].color.r  # drawn green
            checked += 1
        assert by_ns["veto"][0].action == (0 if log.vetoed.get(step) else 2)  # ADD / DELETE
    assert checked >= 5


def test_replay_republishes_the_same_sequence_at_the_requested_rate(graph_run):
    from pv_gait.ros.bag.replay import replay

    bag, _ = graph_run
    recorded = [m for m in read_messages(bag, {contract.ODOMETRY})][:300]
    span = (recorded[-1].log_time_ns - recorded[0].log_time_ns) / 1e9
    received: list[tuple[float, bytes]] = []
    ros = RosHarness()
    subscription(ros.probe, contract.ODOMETRY, lambda data: received.append((time.perf_counter(), data)), raw=True)
    import threading

    # A bag of the first 300 odometry messages only, replayed at twice the speed.
    from pv_gait.ros.bag.rosbag import BagWriter

    short = bag.parent / "short_odom"
    writer = BagWriter(short)
    info = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in bag_info(bag)["topics_with_message_count"]}
    writer.add_topic(contract.ODOMETRY, "nav_msgs/msg/Odometry", info[contract.ODOMETRY]["offered_qos_profiles"])
    for m in recorded:
        writer.write(m.topic, m.data, m.log_time_ns)
    writer.close()
    thread = threading.Thread(target=replay, args=(short, 2.0), kwargs={"quiet": True, "wait_for_subscribers": 5.0})
    thread.start()
    ros.spin_until(lambda: len(received) >= 300 or not thread.is_alive(), 60, "replayed odometry")
    thread.join(30)
    ros.spin_for(0.2)
    ros.close()
    assert [d for _, d in received] == [m.data for m in recorded]  # same bytes, same order
    took = received[-1][0] - received[0][0]
    assert took == pytest.approx(span / 2.0, rel=0.25, abs=0.05)  # rate 2 within 25 %


def test_replay_under_its_namespace_leaves_the_recorded_topics_alone(graph_run, tmp_path):
    """The CLI's default namespace /replay: the messages arrive under /replay/..., none on
    the recorded names (a live graph on the domain is not disturbed); --rate nan is refused."""
    import subprocess
    import sys

    from pv_gait.ros.bag.rosbag import BagWriter

    bag, _ = graph_run
    short = tmp_path / "short"
    writer = BagWriter(short)
    for m in [m for m in read_messages(bag, {contract.ODOMETRY})][:50]:
        if contract.ODOMETRY not in writer.topics:
            writer.add_topic(contract.ODOMETRY, "nav_msgs/msg/Odometry", yaml.safe_dump([{"history": "keep_last",
                             "depth": 1000, "reliability": "reliable", "durability": "volatile"}]))
        writer.write(m.topic, m.data, m.log_time_ns)
    writer.close()
    ros = RosHarness()
    moved, original = [], []
    ros.probe.create_subscription(contract.TOPIC_TYPES[contract.ODOMETRY], "/replay" + contract.ODOMETRY,
                                  moved.append, contract.reader_qos(contract.ODOMETRY))
    subscription(ros.probe, contract.ODOMETRY, original.append)
    # generous waits: on a loaded machine discovery between two processes can take seconds, and
    # the whole short bag is sent within milliseconds at rate 20
    cmd = [sys.executable, "-m", "pv_gait.tools.cli", "replay", str(short), "--rate", "20",
           "--wait-for-subscribers", "30", "--delay", "2", "--domain-id", os.environ["ROS_DOMAIN_ID"]]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ros.spin_until(lambda: len(moved) >= 50 or proc.poll() is not None, 60, "replayed odometry under /replay")
        ros.spin_for(0.3)
    finally:
        out, err = proc.communicate(timeout=30)
        ros.close()
    assert len(moved) == 50 and not original, err
    assert "under /replay/..." in out
    bad = subprocess.run(cmd[:4] + [str(short), "--rate", "nan"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "positive, finite" in bad.stderr
    bad = subprocess.run(cmd[:4] + [str(short), "--delay", "-1"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "non-negative, finite" in bad.stderr


def test_replay_into_the_feature_detector_reproduces_the_recorded_features(graph_run):
    from pv_gait.ros.bag.replay import replay
    from pv_gait.ros.feature_detector_node import FeatureDetectorNode

    bag, _ = graph_run
    recorded = load_run(bag)
    ros = RosHarness()
    ros.add(FeatureDetectorNode, parameter_overrides=[Parameter("seed", value=3)])
    out: dict[int, np.ndarray] = {}

    def on_features(msg):
        step, values = contract.parse_features(msg, feature_names(0))
        out.setdefault(step, values)

    subscription(ros.probe, contract.FEATURES, on_features)
    import threading

    # the joint states and the robot's reports (the detector publishes a step's features once both are in)
    thread = threading.Thread(target=replay, args=(bag, 2.0), kwargs={"topics": {contract.JOINT_STATES, contract.STABILITY},
                                                                      "quiet": True, "wait_for_subscribers": 5.0})
    thread.start()
    ros.spin_until(lambda: len(out) >= 1501 or not thread.is_alive(), 120, "features from the replay")
    thread.join(60)
    ros.spin_for(0.3)
    ros.close()
    assert len(out) == 1501
    assert all(np.array_equal(out[k], recorded.features[k]) for k in range(1501))


def test_transitions_learned_from_a_bag_are_exactly_those_of_the_run(graph_run):
    """Off-policy learning from a bag sees the very transitions the robot made (same seed in process)."""
    from pv_gait.core.learners import HandCodedGait

    class Recording(HandCodedGait):
        """The hand-coded rule, keeping every transition the in-process loop hands to learn()."""

        def __init__(self) -> None:
            super().__init__()
            self.seen: list = []

        def learn(self, features, action, reward, next_features) -> None:
            self.seen.append((features, action, reward, next_features))

    bag, _ = graph_run
    from_bag = load_run(bag).transitions()
    rule = Recording()
    run("handcoded", 3, 1500, learner=rule)
    expected = rule.seen
    assert len(from_bag) == len(expected) == 1500 - 7
    for (f, a, r, f2), (ef, ea, er, ef2) in zip(from_bag, expected):
        assert np.array_equal(f, ef) and a == ea and r == er and np.array_equal(f2, ef2)
    learner = PartialViewLearner(24, 64, np.random.default_rng(0))
    for f, a, r, f2 in from_bag:  # learning without acting
        learner.learn(f, a, r, f2)
    assert learner.steps == len(from_bag) and learner.views_generated > 0


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_fuzzed_bags_give_a_clear_error_or_a_clean_prefix(recorded_bag, tmp_path_factory, data):
    bag, _ = recorded_bag
    good = (bag / "roundtrip_0.mcap").read_bytes()
    mode = data.draw(st.sampled_from(["random", "flip"]))
    if mode == "random":
        blob = data.draw(st.binary(max_size=2048))
    else:
        blob = bytearray(good)
        for pos in data.draw(st.lists(st.integers(0, len(good) - 1), min_size=1, max_size=6)):
            blob[pos] ^= 1 << data.draw(st.integers(0, 7))
        blob = bytes(blob)
    work = tmp_path_factory.mktemp("fz")
    (work / "f.mcap").write_bytes(blob)
    try:
        list(read_messages(work / "f.mcap"))
    except BagError as exc:
        assert "f.mcap" in str(exc)
    if not blob.startswith(b"\x89MCAP0\r\n"):  # not an MCAP file at all: refused, nothing written
        with pytest.raises(BagError, match="not an MCAP file"):
            recover(work / "f.mcap", work / "out")
        assert not (work / "out").exists()
        return
    report = recover(work / "f.mcap", work / "out")  # never raises on damage: it reports
    original = _messages_in_file_order(bag / "roundtrip_0.mcap")
    got = _messages_in_file_order(work / "out" / "out_0.mcap")
    if mode == "flip":
        # chunks are CRC-checked: a flipped chunk is dropped, never decoded into garbage
        assert all(m in original for m in got)
    assert sum(report.messages.values()) == len(got)


def test_a_learner_warmed_up_on_a_recorded_hand_coded_bag_starts_better_than_from_scratch(tmp_path):
    """The bag is recorded by the real node graph (hand-coded gait, 20% random commands)."""
    from pv_gait.tools.warmstart import run_warmstart

    report = run_warmstart(None, seeds=4, steps=1000, out=tmp_path, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    arms = report["arms"]
    assert report["transitions"] > 1400
    # Measured (8 seeds): first 1,000 steps -14.9 warm against -28.1 from scratch.
    assert arms["warm_recorded_target"]["first_1000_mean"] > arms["scratch"]["first_1000_mean"] + 6.0
    assert min(arms["warm_recorded_target"]["first_1000"]) > max(arms["scratch"]["first_1000"]) - 3.0


def test_the_learner_node_warms_up_from_a_bag_and_refuses_a_missing_one(tmp_path, graph_run):
    import subprocess

    from pv_gait.ros.graph import node_command, ros_environment

    bag, _ = graph_run
    env = ros_environment(int(os.environ["ROS_DOMAIN_ID"]))
    proc = subprocess.run(node_command("learner", None, {"warm_start_bag": str(tmp_path / "nope")}), env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "warm_start_bag" in proc.stderr and "Traceback" not in proc.stderr
    node = subprocess.Popen(node_command("learner", None, {"warm_start_bag": str(bag)}), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        lines = []
        while time.monotonic() < deadline:
            line = node.stdout.readline()
            lines.append(line)
            if "learner ready" in line:
                break
        import re

        learned = [int(m.group(1)) for x in lines for m in [re.search(r"warm start: learned (\d+) transitions", x)] if m]
        assert learned and learned[0] > 1400, lines
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(20)
