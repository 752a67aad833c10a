"""The fault campaign and the ROS soak as users run them: real processes, real SIGKILLs, a private domain."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`
from pv_gait.tools.faults import CONSUMERS, adversarial_inputs


def _pv_gait(args: list[str], cwd, timeout: float) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pv_gait.tools.cli", *args, "--quiet", "--domain-id", os.environ["ROS_DOMAIN_ID"]]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_every_adversarial_input_is_refused_by_the_contract_parser_of_its_consumer():
    from pv_gait.core.features import feature_names
    from pv_gait.ros import contract

    step = 500
    stale_or_future = 0
    for key, msg in adversarial_inputs(step):
        assert key in CONSUMERS
        parse = {"joint_states": contract.parse_joint_states, "odometry": contract.parse_odometry,
                 "stability": lambda m: (contract.parse_stability(m).step, None),
                 "leg_commands": contract.parse_command,
                 "features": lambda m: contract.parse_features(m, feature_names(0))}[key]
        try:
            parsed_step = parse(msg)[0] if key != "joint_states" else parse(msg).step
        except contract.ContractError:
            continue
        # well-formed ones are for a step that is not the current one: the node refuses them as stale/future
        assert parsed_step != step
        stale_or_future += 1
    assert stale_or_future == 6  # one stale message on each of the 5 topics, plus the future command


def test_fault_campaign_survives_every_kill_rejects_every_bad_input_and_loses_only_what_checkpoints_allow(tmp_path):
    proc = _pv_gait(["fault", "--steps", "6000", "--inject-at", "400", "--checkpoint-every", "200", "--repeats", "3",
                     "--log-dir", str(tmp_path / "logs"), "--runs-dir", str(tmp_path / "runs")], tmp_path, 300)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    assert "faults injected: 5 SIGKILLs; survived: 5" in out
    tried, rejected, acted = map(int, re.search(r"inputs tried: (\d+); rejected: (\d+); acted on: (\d+)", out).groups())
    assert tried == rejected == 3 * len(adversarial_inputs(1000)) and acted == 0
    lost = [int(m) for m in re.findall(r"learner killed \(watcher at step +\d+\): learned transitions lost (-?\d+)", out)]
    assert len(lost) == 2 and all(0 <= n <= 200 for n in lost)
    others = dict(re.findall(r"(hexapod_sim|feature_detector|recorder) killed \(watcher at step +\d+\): learned transitions lost (-?\d+)", out))
    assert others["feature_detector"] == others["recorder"] == "0"
    assert others["hexapod_sim"] in ("0", "1")  # the step it was reporting may not reach the learner (IN_FLIGHT)
    recorded, published, how = _bag_claim(out)
    assert "received again at step" in how, how  # the recorder's kill, and any heal
    assert (recorded == published and how.startswith("every step")) or how.endswith("recorder is handed: ok"), how
    assert "result: every claim holds" in out


def _bag_claim(out: str) -> tuple[int, int, str]:
    """(steps of the watcher's in the bag, steps the watcher logged, the hand-over account) of a
    campaign's report: every step in the bag, or only those older than the history a late
    recorder is handed."""
    handover = re.search(r"bag: (\d+) of (\d+) steps recorded \(([^()]*(?:\([^()]*\)[^()]*)*)\)", out)
    assert handover is not None, out
    return int(handover[1]), int(handover[2]), handover[3]


def test_the_bag_line_counts_the_watchers_steps_and_names_the_ones_it_had_not_logged() -> None:
    """A step in the bag that the watcher had not logged complete when it stopped (seen in CI:
    5,976 in the bag, 5,975 logged) is named, not counted: the claim reads every step."""
    from pv_gait.tools.faults import _bag_line

    account = " (every step: the recorder stopped at step 4133, received again at step 5067 (its first /clock))"
    line = _bag_line(set(range(10)), set(range(11)), account)
    assert line.endswith("; the bag also holds 1 more, which the watcher had not logged: steps 10")
    assert _bag_claim(line) == (10, 10, account[2:-1])
    short = _bag_line(set(range(10)), set(range(2, 10)), " (2 missing, steps 0-1: ...: ok)")
    assert short == "bag: 8 of 10 steps recorded (2 missing, steps 0-1: ...: ok)" and _bag_claim(short)[:2] == (8, 10)


def test_the_bag_claim_forgives_only_the_steps_older_than_what_a_late_recorder_is_handed(tmp_path):
    """A recorder back 1,500 steps after its kill is handed the last 1,000: the 500 before may be
    missing, and its unwritten backlog at the kill; nothing newer, nothing older."""
    from rclpy.serialization import serialize_message

    from pv_gait.ros import contract
    from pv_gait.ros.bag.rosbag import BagWriter, qos_profiles_yaml
    from pv_gait.tools.faults import BACKLOG_SLACK, HANDOVER_SLACK, Campaign, _handover

    depth, t0, kill = contract.STEP_QOS.depth, 1_000_000_000_000, 3000
    campaign = Campaign(inject_at=0, kill_steps=[(kill, "recorder")], repeats=1)
    campaign.timeline = [(t0 + ms * 1_000_000, kill + ms // 4) for ms in range(0, 10_000, 10)]  # 250 steps/s
    back = kill + 6000 // 4  # the first message of the new part, 6 s after the kill
    writer = BagWriter(tmp_path / "part2")
    writer.add_topic(contract.ODOMETRY, "nav_msgs/msg/Odometry", qos_profiles_yaml([]))
    for k in range(back - depth + 1, back + 100):
        writer.write(contract.ODOMETRY, serialize_message(contract.odometry_msg(k, 0.0)), t0 + 6_000_000_000 + k)
    writer.close()
    starts = [(kill, tmp_path / "part2")]
    oldest = back - depth + 1

    ok, line = _handover(campaign, set(), starts)
    assert ok and f"stopped at step {kill}, received again at step {back}" in line
    ok, line = _handover(campaign, set(range(kill - BACKLOG_SLACK, oldest)), starts)
    assert ok and line.endswith("each beyond the history a restarted recorder is handed: ok)")
    assert _handover(campaign, set(range(kill, oldest + HANDOVER_SLACK - 1)), starts)[0]
    ok, line = _handover(campaign, set(range(kill, oldest)) | {back + 10}, starts)  # one lost after it was back
    assert not ok and line.endswith(f"steps {back + 10} were not beyond a history: LOST)")
    assert not _handover(campaign, {oldest + HANDOVER_SLACK}, starts)[0]
    assert not _handover(campaign, {kill - BACKLOG_SLACK - 1}, starts)[0]  # long before the kill: a deaf recorder
    assert not _handover(campaign, {1200}, [])[0]  # never restarted: nothing may be missing
    assert _handover(campaign, set(), [])[0]
    assert not _handover(campaign, {kill + 1}, [(kill, None)])[0]  # its next part unreadable


def test_the_hand_over_is_dated_by_the_robots_clock_in_the_new_part_not_by_a_lagging_watcher(tmp_path):
    """The new part's first /clock (volatile: never handed over) is the robot's step when the
    recorder matched it. A watcher 108 steps behind the robot (CI, 2026-12-25) would date a
    complete hand-over 108 steps early and call the oldest steps of the downtime lost."""
    from rclpy.serialization import serialize_message

    from pv_gait.ros import contract
    from pv_gait.ros.bag.rosbag import BagWriter, qos_profiles_yaml
    from pv_gait.tools.faults import HANDOVER_SLACK, Campaign, _handover

    depth, t0, kill, lag = contract.STEP_QOS.depth, 1_000_000_000_000, 3000, 108
    campaign = Campaign(inject_at=0, kill_steps=[(kill, "recorder")], repeats=1)
    campaign.timeline = [(t0 + ms * 1_000_000, kill + ms // 4 - lag) for ms in range(0, 10_000, 10)]
    back = kill + 6000 // 4  # the robot's step 6 s after the kill, when the recorder matched
    oldest = back - depth + 1
    parts = {}
    off_grid = contract.clock_msg(back)
    off_grid.clock.nanosec += 5
    clocks = {"clock": serialize_message(contract.clock_msg(back)), "no_clock": None,
              "off_grid": serialize_message(off_grid), "not_a_clock": b"\x00\x01"}
    for name, clock in clocks.items():
        writer = BagWriter(tmp_path / name)
        if clock is not None:
            writer.add_topic(contract.CLOCK, "rosgraph_msgs/msg/Clock", qos_profiles_yaml([]))
            writer.write(contract.CLOCK, clock, t0 + 6_000_000_000)
        writer.add_topic(contract.ODOMETRY, "nav_msgs/msg/Odometry", qos_profiles_yaml([]))
        for k in range(oldest, back + 100):
            writer.write(contract.ODOMETRY, serialize_message(contract.odometry_msg(k, 0.0)), t0 + 6_000_000_000 + k)
        writer.close()
        parts[name] = [(kill, tmp_path / name)]
    downtime = set(range(kill - 18, oldest))  # the unwritten backlog and the steps beyond the history

    ok, line = _handover(campaign, downtime, parts["clock"])
    assert ok and f"received again at step {back} (its first /clock)" in line and f"from {oldest}" in line
    assert not _handover(campaign, {oldest + HANDOVER_SLACK}, parts["clock"])[0]  # handed over, yet missing
    for name in ("no_clock", "off_grid", "not_a_clock"):  # the fallback dates it by the lagging watcher
        ok, line = _handover(campaign, downtime, parts[name])
        assert not ok and f"received again at step {back - lag} (the watcher's step" in line, name


def test_ros_soak_samples_every_node_and_reports_flat_memory(tmp_path):
    proc = _pv_gait(["soak", "--ros", "--steps", "1200", "--chunk", "300", "--runs-dir", str(tmp_path / "runs")],
                    tmp_path, 240)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr[-3000:]
    rows = [line.split() for line in out.splitlines() if re.match(r"^\s+[\d,]+\s+\d+\s+[\d.]", line)]
    assert len(rows) == 4  # one sample every 300 steps
    rss = np.array([[float(v) for v in row[2:]] for row in rows])
    assert rss.shape[1] == 5 and np.all(rss > 20)  # four node processes and the watcher, real resident sizes
    assert "node memory flat" in out and "restarts: 0" in out and "(finalised)" in out
