"""Robot and learner on two "hosts": two network namespaces joined by a veth pair.

Each namespace has its own interfaces and addresses (10.203.0.1 and .2, nothing
else but loopback), the DDS traffic is forced onto UDP (no shared memory between
"hosts": FASTDDS_BUILTIN_TRANSPORTS=UDPv4), and the three cases of
docs/deployment.md are run: the default discovery range finds the other host
over multicast, the LOCALHOST range cannot (and the learner says so), and
ROS_STATIC_PEERS makes LOCALHOST work again. Needs root and iproute2 (CI has both).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pv_gait.core.persistence import load_checkpoint

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                 reason="network namespaces need root and iproute2")]

ROBOT_NS, LEARNER_NS = f"pvg_robot_{os.getpid()}", f"pvg_learner_{os.getpid()}"
ROBOT_IP, LEARNER_IP = "10.203.0.1", "10.203.0.2"
STEPS = 1000


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


@pytest.fixture(scope="module")
def hosts():
    veth_r, veth_l = f"pvr{os.getpid() % 10000}", f"pvl{os.getpid() % 10000}"
    try:
        _ip("netns", "add", ROBOT_NS)
        _ip("netns", "add", LEARNER_NS)
        _ip("link", "add", veth_r, "type", "veth", "peer", "name", veth_l)
        for ns, dev, addr in ((ROBOT_NS, veth_r, ROBOT_IP), (LEARNER_NS, veth_l, LEARNER_IP)):
            _ip("link", "set", dev, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)  # multicast discovery over the veth
        yield
    finally:
        for ns in (ROBOT_NS, LEARNER_NS):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)


def _learned(checkpoint: Path) -> int:
    """Transitions learned, from the learner's checkpoint (written atomically every 100)."""
    return int(load_checkpoint(checkpoint)[1].get("learned", 0)) if checkpoint.exists() else 0


def _run(tmp_path: Path, scope: str, robot_peers: str = "", learner_peers: str = "", timeout: float = 60.0) -> tuple[int, str]:
    """The robot side in one namespace, the learner in the other, until the learner has learned
    (almost) every step or ``timeout`` s passed; (transitions learned, learner log)."""
    bin_dir = Path(sys.executable).parent
    base = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": scope, "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
    base.pop("ROS_STATIC_PEERS", None)
    case = f"{scope}_{bool(learner_peers)}"
    checkpoint = tmp_path / f"learner_{case}.npz"
    specs = [(ROBOT_NS, robot_peers, "robot", ["hexapod_sim", "--ros-args", "-p", f"max_steps:={STEPS}"]),
             (ROBOT_NS, robot_peers, "features", ["feature_detector"]),
             (LEARNER_NS, learner_peers, "learner", ["learner", "--ros-args", "-p", f"checkpoint:={checkpoint}",
                                                     "-p", "checkpoint_every:=100"])]
    procs, logs = [], {}
    for ns, peers, name, argv in specs:
        env = {**base, "ROS_STATIC_PEERS": peers} if peers else base
        logs[name] = tmp_path / f"{name}_{case}.log"
        procs.append(subprocess.Popen(["ip", "netns", "exec", ns, str(bin_dir / argv[0]), *argv[1:]], env=env,
                                      stdout=logs[name].open("w"), stderr=subprocess.STDOUT))
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and _learned(checkpoint) < STEPS - 100:  # the last periodic save
            time.sleep(0.5)
        if _learned(checkpoint):
            time.sleep(2.0)  # the last hundred steps take a fraction of a second
    finally:
        for proc in reversed(procs):  # the learner first: it saves its checkpoint on the way out
            proc.send_signal(2)
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
    return _learned(checkpoint), logs["learner"].read_text()


def test_the_learner_on_another_host_learns_over_multicast_discovery(hosts, tmp_path):
    learned, log = _run(tmp_path, "SUBNET")
    assert learned >= STEPS - 10, log[-2000:]


def test_the_localhost_range_cannot_find_the_other_host_and_the_learner_says_so(hosts, tmp_path):
    learned, log = _run(tmp_path, "LOCALHOST", timeout=12.0)  # two of the learner's 5-second waiting reports
    assert learned == 0
    assert "no publisher found" in log and "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in log and "ROS_STATIC_PEERS" in log


def test_static_peers_connect_the_hosts_with_the_localhost_range(hosts, tmp_path):
    learned, log = _run(tmp_path, "LOCALHOST", robot_peers=LEARNER_IP, learner_peers=ROBOT_IP)
    assert learned >= STEPS - 10, log[-2000:]
