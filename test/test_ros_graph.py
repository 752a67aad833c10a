"""The three nodes as separate OS processes on a private domain: learning, equivalence, resynchronisation."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from ros_harness import RosHarness

from pv_gait.core.params import config_dir
from pv_gait.core.runner import run
from pv_gait.core.steplog import StepLog
from pv_gait.core.task import TaskConfig
from pv_gait.ros import contract
from pv_gait.ros.graph import NodeProcess, WatchHook, node_command, ros_environment, start_graph
from pv_gait.ros.node_support import subscription

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`


class Graph:
    """Node processes plus an in-test watcher of the robot-side topics."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.env = ros_environment(int(os.environ["ROS_DOMAIN_ID"]))
        self.procs: dict[str, NodeProcess] = {}
        self.ros = RosHarness()
        self.log = StepLog()
        subscription(self.ros.probe, contract.ODOMETRY, lambda m: self.log.add_odometry(*contract.parse_odometry(m)))
        subscription(self.ros.probe, contract.STABILITY, lambda m: self._stability(contract.parse_stability(m)))

    def _stability(self, report: contract.Stability) -> None:
        self.log.add_stability(report.step, report.vetoed, report.episode_start)

    def start(self, name: str, **overrides) -> NodeProcess:
        proc = NodeProcess(name, node_command(name, config_dir() / "paper.yaml", overrides), self.env, self.tmp / f"{name}.log")
        proc.start()
        self.procs[name] = proc
        return proc

    def start_graph(self, **overrides: dict) -> None:
        """Robot and detector, then (once this process receives step 0) the learner: no step is missed."""
        procs = [NodeProcess(n, node_command(n, config_dir() / "paper.yaml", overrides.get(n, {})), self.env,
                             self.tmp / f"{n}.log") for n in ("hexapod_sim", "feature_detector", "learner")]
        self.procs.update({p.name: p for p in procs})
        start_graph(procs, lambda: self.ros.executor.spin_once(timeout_sec=0.05), lambda: 0 in self.log.odometry)

    def wait_steps(self, steps: int, timeout: float) -> None:
        def done() -> bool:
            dead = [n for n, p in self.procs.items() if not p.alive and p.proc.returncode not in (0, None)]
            assert not dead, f"{dead} died: " + "".join((self.tmp / f"{n}.log").read_text()[-2000:] for n in dead)
            return self.log.last_step >= steps and len(self.log.reward_by_step) >= steps
        self.ros.spin_until(done, timeout, f"{steps} steps (at {self.log.last_step})")

    def close(self) -> None:
        for proc in self.procs.values():
            proc.stop()
        self.ros.close()


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path)
    yield g
    g.close()


def test_lockstep_ros_run_reproduces_the_in_process_reward_sequence_exactly(graph):
    steps, seed = 600, 4  # three posture resets, two irrelevant features
    graph.start_graph(learner={"seed": seed, "n_irrelevant": 2}, feature_detector={"seed": seed, "n_irrelevant": 2},
                      hexapod_sim={"seed": seed, "max_steps": steps})
    graph.wait_steps(steps, timeout=120)
    _, ros_rewards = graph.log.rewards()
    in_process = run("pv", seed, steps, TaskConfig(n_irrelevant=2)).rewards
    assert ros_rewards.shape == (steps,)
    assert np.array_equal(ros_rewards, in_process)
    assert graph.log.episode_starts == {0, 200, 400, 600}


def test_the_composed_container_reproduces_the_in_process_run_and_its_recorder_misses_no_step(tmp_path):
    """Robot, features and learner in one container process (pv_gait.ros.container), a
    recorder beside it: the rewards are the in-process run's to the bit, and the bag holds
    every step (the container builds the learner only once the monitors matched)."""
    from pv_gait.ros.bag.reading import load_run
    from pv_gait.ros.graph import GraphConfig, GraphRun

    steps, seed = 600, 4
    config = GraphConfig(steps=steps, log_dir=tmp_path / "logs", seed=seed, composed=True, record=tmp_path / "bag",
                         domain_id=int(os.environ["ROS_DOMAIN_ID"]), max_restarts=0, stall_timeout=120.0)
    with GraphRun(config) as g:
        log = g.follow()
        g.wait(0.5)  # the recorder gets the last messages
    assert [p.name for p in g.processes] == ["recorder", "container"]
    assert not g.failed_nodes, g.codes
    _, rewards = log.rewards()
    assert np.array_equal(rewards, run("pv", seed, steps).rewards)
    recorded = load_run(tmp_path / "bag")
    assert set(range(steps + 1)) <= set(recorded.odometry)
    _, bag_rewards = recorded.rewards()
    assert np.array_equal(bag_rewards[:steps], rewards)
    closing = (tmp_path / "logs" / "container.log").read_text()
    for name in ("hexapod_sim", "learner"):  # each node of the container stopped cleanly and reported
        assert f"[{name}] " in closing
    # The loop's five topics went between the nodes in process (joint states, odometry and
    # features once, stability twice, commands once per step), the recorder got them from DDS.
    delivered = int(closing.split("[intra-process] ")[1].split()[0])
    assert 6 * steps <= delivered <= 6 * (steps + 20)


def test_three_processes_learn_through_ros(graph):
    steps = 4000
    graph.start_graph(learner={"seed": 2}, feature_detector={"seed": 2}, hexapod_sim={"seed": 2, "max_steps": steps})
    graph.wait_steps(steps, timeout=240)
    _, rewards = graph.log.rewards()
    rng = np.random.default_rng(0)
    random = run("pv", 2, 2000, learner=_RandomPolicy(rng)).rewards  # the same task under random commands
    assert rewards[-1000:].mean() > random.mean() + 20  # clearly above random (about -25)


class _RandomPolicy:
    n_features, n_actions, values_stored = 24, 64, 0

    def __init__(self, rng):
        self.rng = rng

    def act(self, features):
        return int(self.rng.integers(64))

    def learn(self, *args):
        pass


def test_late_and_restarted_learner_resynchronise_and_no_step_is_counted_twice(graph):
    graph.start("feature_detector")
    sim = graph.start("hexapod_sim", resend_timeout=0.2)
    graph.ros.spin_until(lambda: 0 in graph.log.odometry, 30, "step 0")
    graph.ros.spin_for(2.0)  # nobody answers: the simulator keeps re-publishing step 0
    assert graph.log.last_step == 0
    learner = graph.start("learner")  # late
    graph.wait_steps(300, timeout=60)
    learner.proc.send_signal(signal.SIGKILL)  # crash mid-run
    learner.proc.wait(10)
    graph.ros.spin_for(0.5)  # let a command already in flight land
    stalled_at = graph.log.last_step
    graph.ros.spin_for(1.0)
    assert graph.log.last_step == stalled_at  # lockstep: nothing executes without a learner
    learner = graph.start("learner")
    graph.wait_steps(stalled_at + 300, timeout=60)
    learner.stop()  # the robot stops advancing; let the last messages land
    graph.ros.spin_for(1.0)
    sim.stop()
    report = (graph.tmp / "hexapod_sim.log").read_text()
    executed = int(report.split("stopped at step ")[1].split(":")[1].split()[0])
    step = int(report.split("stopped at step ")[1].split(":")[0])
    assert executed == step  # one command executed per step, never two
    assert sorted(graph.log.odometry) == list(range(step + 1))


def test_nodes_load_parameter_files_and_refuse_invalid_values(tmp_path):
    env = ros_environment(int(os.environ["ROS_DOMAIN_ID"]))
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    mu: 0\n")
    proc = subprocess.run(node_command("learner", bad, {}), env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "invalid parameter" in proc.stderr and "mu" in proc.stderr and "Traceback" not in proc.stderr
    for name in ("hexapod_sim", "feature_detector", "learner"):
        p = NodeProcess(name, node_command(name, config_dir() / "irrelevant_features.yaml", {}), env, tmp_path / f"{name}.log")
        p.start()
        time.sleep(0.1)
        deadline = time.monotonic() + 30
        while "ready" not in (tmp_path / f"{name}.log").read_text() and time.monotonic() < deadline and p.alive:
            time.sleep(0.1)
        assert p.stop() == 0, (tmp_path / f"{name}.log").read_text()
        text = (tmp_path / f"{name}.log").read_text()
        assert "ready" in text
        if name != "hexapod_sim":
            assert "30 features" in text or "K = 6" in text


def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    kids.append(int(entry.name))
            except (OSError, IndexError, ValueError):
                continue
    return kids


def _alive(pids: list[int]) -> list[int]:
    out = []
    for pid in pids:
        try:
            state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.append(pid)
    return out


@contextlib.contextmanager
def _bringup(cmd: list[str]):
    """A bringup subprocess that is killed (its nodes die with it) whatever the test does."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)


def _kill_each_node(proc, tmp_path):
    from pv_gait.ros.graph import NODE_MODULES

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(_children(proc.pid)) < 4:
        time.sleep(0.2)
    killed = []
    deadline = time.monotonic() + 60
    while not (tmp_path / "logs" / "learner.npz").exists() and time.monotonic() < deadline:
        time.sleep(0.1)  # the first checkpoint (after 1000 learned transitions)
    for name in ("learner", "hexapod_sim", "feature_detector", "recorder"):
        time.sleep(1.5)
        deadline = time.monotonic() + 20
        pid = None
        while pid is None and time.monotonic() < deadline:
            pid = _child_named(proc.pid, NODE_MODULES[name])
            time.sleep(0.1)
        assert pid is not None, f"{name} not running"
        os.kill(pid, signal.SIGKILL)
        killed.append(name)
    out, err = proc.communicate(timeout=240)
    return out, err, killed


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_bringup_stops_on_a_signal_and_leaves_no_orphans(tmp_path, sig):
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "pv_gait.tools.cli", "bringup", "--steps", "1000000", "--quiet",
           "--domain-id", os.environ["ROS_DOMAIN_ID"], "--log-dir", str(tmp_path / "logs"), "--runs-dir", str(runs)]
    with _bringup(cmd) as proc:
        ros = RosHarness()  # watch the run's own odometry: stop it only once it is really walking
        steps: set[int] = set()
        subscription(ros.probe, contract.ODOMETRY, lambda m: steps.add(contract.parse_odometry(m)[0]))
        try:
            ros.spin_until(lambda: max(steps, default=0) >= 50, 120, "50 steps of the bringup run")
        finally:
            ros.close()
        children = _children(proc.pid)
        assert len(children) == 4  # simulator, feature detector, learner, recorder
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    deadline = time.monotonic() + 15
    while _alive(children) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _alive(children) == []  # no orphans, even after SIGKILL of bringup
    if sig == signal.SIGINT:
        assert proc.returncode == 0, out + err  # stdout lists each node's exit code
        assert "steps:" in out and "(finalised)" in out
        bag = next(runs.iterdir())
        assert (bag / "metadata.yaml").exists()


def test_learner_killed_with_sigkill_resumes_from_its_checkpoint(graph):
    ckpt = graph.tmp / "learner.npz"
    learner_params = {"checkpoint": str(ckpt), "checkpoint_every": 100, "resume": True}
    graph.start_graph(learner=learner_params, hexapod_sim={"resend_timeout": 0.2})
    graph.wait_steps(650, timeout=90)
    graph.procs["learner"].proc.send_signal(signal.SIGKILL)
    graph.procs["learner"].proc.wait(10)
    graph.ros.spin_for(0.5)
    killed_at = graph.log.last_step
    from pv_gait.core.persistence import load_checkpoint

    _, extra = load_checkpoint(ckpt)
    assert killed_at - 100 - 5 <= extra["learned"] <= killed_at  # at most one interval (+ resets) lost
    graph.procs["learner"] = graph.start("learner", **learner_params)
    graph.wait_steps(killed_at + 300, timeout=90)
    graph.procs["learner"].stop()
    log = (graph.tmp / "learner.log").read_text()
    assert f"resumed from {ckpt}: {extra['learned']} transitions learned before" in log
    final, _ = load_checkpoint(ckpt)  # saved again at shutdown, and still valid
    assert final.steps > extra["learned"]


def test_a_corrupt_checkpoint_is_refused_kept_aside_and_nothing_is_learned(tmp_path):
    ckpt = tmp_path / "learner.npz"
    ckpt.write_bytes(b"PK\x03\x04 definitely not a checkpoint")
    env = ros_environment(int(os.environ["ROS_DOMAIN_ID"]))
    proc = subprocess.run(node_command("learner", None, {"checkpoint": str(ckpt), "resume": True}), env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert f"checkpoint {ckpt}" in proc.stderr and "not resuming" in proc.stderr
    assert not ckpt.exists() and (tmp_path / "learner.npz.rejected-1").read_bytes().startswith(b"PK\x03\x04 definitely")


def _child_named(pid: int, module: str) -> "int | None":
    for child in _alive(_children(pid)):
        try:
            if module in (Path("/proc") / str(child) / "cmdline").read_bytes().decode(errors="replace"):
                return child
        except OSError:
            continue
    return None


def test_bringup_restarts_every_killed_node_and_the_run_completes(tmp_path):
    from pv_gait.ros.bag.rosbag import read_messages

    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "pv_gait.tools.cli", "bringup", "--steps", "3000", "--quiet", "--stall-timeout", "30",
           "--domain-id", os.environ["ROS_DOMAIN_ID"], "--log-dir", str(tmp_path / "logs"), "--runs-dir", str(runs)]
    with _bringup(cmd) as proc:
        out, err, killed = _kill_each_node(proc, tmp_path)
    assert proc.returncode == 0, out + err
    for name in killed:
        assert f"{name} exited (status -9), restart 1" in out
    assert "steps: 3" in out  # the run reached its step budget (numbering continues past restarts)
    assert "resumed from" in (tmp_path / "logs" / "learner.log").read_text()
    assert "restarted: continuing at step" in (tmp_path / "logs" / "hexapod_sim.log").read_text()
    bags = [p for p in runs.iterdir() if (p / "metadata.yaml").exists()]
    assert len(bags) >= 2  # the killed recorder's part (recovered) and the final one
    assert all(sum(1 for _ in read_messages(b)) > 0 for b in bags)


def test_the_ros_benchmark_pairs_every_case_with_its_own_ping_pong(monkeypatch):
    """`pv-gait bench`'s ROS part on two cases, short: every case has its ping-pong, its ratio
    and its latency figures, and the composed case ran in one container process."""
    from pv_gait.tools import bench

    monkeypatch.setattr(bench, "ROS_CASES", {"handcoded": {"algorithm": "handcoded"},
                                             "handcoded_composed": {"algorithm": "handcoded", "composed": True},
                                             "pv_mujoco_composed": {"algorithm": "pv", "robot": "hexapod_mujoco",
                                                                    "composed": True}})
    out = bench.bench_ros(300, int(os.environ["ROS_DOMAIN_ID"]))
    loops = out["ros_loop"]
    assert set(loops) == {"handcoded", "handcoded_composed", "pv_mujoco_composed"}
    assert len(out["ros_pingpong"]["all_round_trips_per_s"]) == 3
    # The MuJoCo loop's yardstick: its own commands replayed on the physics alone, every veto as
    # in the graph (physics_of_the_run raises otherwise); a learner from scratch, so both kinds of step
    mj = loops["pv_mujoco_composed"]
    assert mj["ratio_to_physics"] == pytest.approx(mj["steps_per_s"] / mj["physics_alone_steps_per_s"])
    assert 0.0 < mj["vetoed_share"] < 1.0
    assert "ratio_to_physics" not in loops["handcoded_composed"]
    for case, r in loops.items():
        assert r["steps"] >= 150 and 0 < r["p50_ms"] <= r["p99_ms"]
        assert r["ratio_to_pingpong"] == pytest.approx(r["steps_per_s"] / r["pingpong_round_trips_per_s"])
    assert set(loops["handcoded_composed"]["peak_rss_mb"]) == {"container"}
    assert set(loops["handcoded"]["peak_rss_mb"]) == {"hexapod_sim", "feature_detector", "learner"}
    # CPU per step of every process: each node works at every step, and no process can use
    # more than the two cores' worth of its wall time
    cpu = loops["handcoded"]["cpu_us_per_step"]
    assert set(cpu) == {"hexapod_sim", "feature_detector", "learner", "watcher", "wall"}
    assert all(0 < cpu[k] <= 2 * cpu["wall"] * 1.1 for k in cpu if k != "wall")
    assert set(loops["handcoded_composed"]["cpu_us_per_step"]) == {"container", "watcher", "wall"}
    md = bench.markdown({"machine": bench.machine(), "inprocess": {}, "steps": 1, "repeats": 1, "pv_over_qlearning": 0.0,
                         "pv_phases_us": {}, "memory_values": {}, **out})
    assert "| handcoded_composed | lean |" in md
    assert f"pv_mujoco_composed: {mj['steps_per_s']:,.0f} steps/s against" in md


def test_the_readme_three_terminal_example_runs_as_written(tmp_path):
    """README: hexapod_sim with the paper's file, feature_detector with K = 6, learner with
    Q-learning (configured for 24 features): the learner adapts to the detector's 30
    features before it has learned anything, and the graph walks on."""
    import re

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    lines = [line.split("#")[0].split() for line in readme.splitlines()
             if re.match(r"\.venv/bin/(hexapod_sim|feature_detector|learner) ", line)][:3]  # the first of each
    assert [cmd[0] for cmd in lines] == [".venv/bin/hexapod_sim", ".venv/bin/feature_detector", ".venv/bin/learner"]
    env = ros_environment(int(os.environ["ROS_DOMAIN_ID"]))
    root = Path(__file__).resolve().parents[1]
    procs = [NodeProcess(cmd[0].rsplit("/", 1)[1], [str(Path(sys.executable).parent / cmd[0].rsplit("/", 1)[1]), *cmd[1:]],
                         env, tmp_path / f"{k}.log") for k, cmd in enumerate(lines)]
    ros = RosHarness()
    log = StepLog()
    subscription(ros.probe, contract.ODOMETRY, lambda m: log.add_odometry(*contract.parse_odometry(m)))
    cwd = os.getcwd()
    try:
        os.chdir(root)  # the README's paths are relative to the checkout
        for proc in procs:
            proc.start()
        ros.spin_until(lambda: log.last_step >= 300, 120, f"300 steps (at {log.last_step})")
    finally:
        os.chdir(cwd)
        for proc in reversed(procs):
            proc.stop()
        ros.close()
    learner_log = (tmp_path / "2.log").read_text()
    assert "publishes 30 features (K = 6 irrelevant)" in learner_log and "adapting" in learner_log
    assert "layout does not match" not in learner_log


def test_a_replay_onto_a_live_graph_is_ignored_and_the_run_learns_as_a_clean_one(tmp_path):
    """The issue's case: a bag of another run, its steps far ahead of the live robot's,
    replayed onto the recorded topic names (--namespace '') while a graph runs on the same
    domain. The learner never acts on the replayed steps (another run id), the robot never
    executes the replayed commands, and the live run's rewards are the clean run's to the bit."""
    import json
    import subprocess

    from pv_gait.ros.graph import GraphConfig, GraphRun

    domain, steps = int(os.environ["ROS_DOMAIN_ID"]), 800
    recorded_logs = tmp_path / "recorded_logs"
    recorded_logs.mkdir()
    (recorded_logs / "hexapod_sim.state").write_text(json.dumps({"step": 3000, "distance_m": 5.0,
                                                                    "run": f"{time.time_ns() - 10**9:x}"}))
    bag = tmp_path / "bag"
    with GraphRun(GraphConfig(steps=3101 + steps, log_dir=recorded_logs, seed=9, record=bag, domain_id=domain,
                              max_restarts=0, stall_timeout=120.0)) as g:
        g.follow()
        g.wait(0.5)
    live = GraphConfig(steps=steps, log_dir=tmp_path / "live_logs", seed=4, domain_id=domain, max_restarts=0,
                       stall_timeout=120.0)
    with GraphRun(live) as g:  # the live robot's run starts now: later than the recorded one
        while g.log.last_step < 100:  # the graph runs, its learner follows its robot; then the replay starts
            g.spin_once()
        replay = subprocess.Popen([sys.executable, "-m", "pv_gait.tools.cli", "replay", str(bag), "--namespace", "",
                                   "--domain-id", str(domain)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            log = g.follow()
            g.wait(3.0)  # the live robot stops; the replay goes on: the learner must not follow it
        finally:
            replay.wait(60)
    assert replay.returncode == 0, replay.stderr
    _, rewards = log.rewards()
    assert np.array_equal(rewards, run("pv", 4, steps).rewards)
    learner_log = (tmp_path / "live_logs" / "learner.log").read_text()
    assert "reports of another run (" in learner_log and "resynchronising" not in learner_log
    assert ": following run" not in learner_log  # the replayed run (older) is never followed, not even after the end


def test_a_killed_container_is_restarted_and_the_composed_run_resumes(tmp_path):
    """`bringup --composed`: SIGKILL of the container (robot, features and learner at once)
    after the first checkpoint; the supervisor restarts it, the robot continues its step
    numbering, the learner resumes from its checkpoint, and the run completes."""
    from pv_gait.ros.graph import NODE_MODULES

    cmd = [sys.executable, "-m", "pv_gait.tools.cli", "bringup", "--composed", "--steps", "3000", "--quiet",
           "--stall-timeout", "30", "--domain-id", os.environ["ROS_DOMAIN_ID"], "--log-dir", str(tmp_path / "logs"),
           "--no-record"]
    with _bringup(cmd) as proc:
        deadline = time.monotonic() + 60
        while not (tmp_path / "logs" / "learner.npz").exists() and time.monotonic() < deadline:
            time.sleep(0.1)  # the first checkpoint (1000 learned transitions)
        pid = _child_named(proc.pid, NODE_MODULES["container"])
        assert pid is not None, "no container process"
        os.kill(pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, out + err
    assert "container exited (status -9), restart 1" in out and "steps: 3" in out
    log = (tmp_path / "logs" / "container.log").read_text()
    assert "resumed from" in log and "restarted: continuing at step" in log


class _FreezeLearner(WatchHook):
    """Watch hook: SIGSTOP the learner process once the run is past step 20 (a hung node, not a dead one)."""

    frozen_at: "int | None" = None

    def tick(self, graph) -> None:
        if self.frozen_at is None and graph.log.last_step >= 20:
            graph.process("learner").proc.send_signal(signal.SIGSTOP)
            self.frozen_at = graph.log.last_step


def test_a_stalled_run_says_which_side_went_quiet_and_what_each_node_was_doing(tmp_path):
    """A hung learner (SIGSTOP: alive, silent) stalls the lockstep graph; the stall error names
    the newest step of each topic (odometry ahead of the commands: the learner side went quiet),
    every node's state and its log's last lines, instead of only the step."""
    from pv_gait.ros.graph import GraphConfig, GraphRun

    hook = _FreezeLearner()
    config = GraphConfig(steps=100_000, log_dir=tmp_path / "logs", domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                         max_restarts=0, stall_timeout=15.0, heal_after=None)  # start-up under load: seconds
    with pytest.raises(RuntimeError) as stall, GraphRun(config, hook) as g:
        try:
            g.follow()
        finally:
            g.process("learner").proc.send_signal(signal.SIGCONT)  # so that the stop can end it
    report = str(stall.value)
    assert hook.frozen_at is not None and report.startswith("no progress for 15.0 s at step ")
    newest = dict(part.rsplit(" ", 1) for part in report.splitlines()[0].split("newest step of each part: ")[1].split(", "))
    assert int(newest["odometry"]) == int(newest["vetoed"]) == g.log.last_step >= hook.frozen_at
    assert int(newest["actions"]) == g.log.last_step - 1  # the robot reported the step the learner never answered
    for name in ("hexapod_sim", "feature_detector", "learner"):
        assert f"  {name}: running, 0 restarts, log {tmp_path / 'logs' / name}.log" in report
    assert "    | " in report  # the nodes' last log lines


def test_a_frozen_graph_is_healed_by_starting_the_loops_nodes_again_and_the_run_completes(tmp_path):
    """Every node alive and no step for heal_after seconds: the watcher stops the loop's nodes
    and starts them again (the frozen DDS readers of docs/reliability.md; here a SIGSTOPped
    learner stands in for them). The run goes on from where it was and completes."""
    from pv_gait.ros.graph import GraphConfig, GraphRun

    hook = _FreezeLearner()
    (tmp_path / "runs").mkdir()
    config = GraphConfig(steps=400, log_dir=tmp_path / "logs", domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                         record=tmp_path / "runs" / "healed", max_restarts=0, stall_timeout=60.0, heal_after=10.0,
                         max_heals=1, learner={"checkpoint_every": 10})  # 10 s: longer than a loaded start-up
    with GraphRun(config, hook) as g:
        log = g.follow()
        g.wait(1.0)
    parts = g.bags()
    assert hook.frozen_at is not None and len(g.heals) == 1 and hook.frozen_at <= g.heals[0] <= hook.frozen_at + 1
    assert log.last_step >= 400 and 399 in log.actions  # past the freeze, to the end
    assert any("heal 1" in e for e in g.events)
    assert all(p.restarts == 0 for p in g.processes)  # a heal is not a restart of a dead node
    # the recorder was renewed too: its first part finalised, the second one started at the heal
    assert [line.endswith("(finalised)") for line, _ in parts] == [True, True]
    assert g.recorder_starts == [(g.heals[0], tmp_path / "runs" / "healed.part2")]
    learner_log = (tmp_path / "logs" / "learner.log").read_text()
    assert "resumed from" in learner_log  # its checkpoint (every 10 transitions) carried over
    assert "restarted: continuing at step" in (tmp_path / "logs" / "hexapod_sim.log").read_text()


class _FreezeRobotAtStart(WatchHook):
    """Watch hook: SIGSTOP the robot process as soon as it runs, once (a start that never hears step 0)."""

    frozen: bool = False

    def starting(self, graph) -> None:
        robot = graph.process("hexapod_sim")
        if not self.frozen and robot.alive:
            robot.proc.send_signal(signal.SIGSTOP)
            self.frozen = True


def test_a_start_that_hears_no_first_step_is_healed_and_the_run_completes(tmp_path):
    """No step 0 within start_timeout: every started node and the watcher are stopped (the stopped
    robot by SIGKILL) and the start begins again; the recorder writes a new part."""
    from pv_gait.ros.graph import GraphConfig, GraphRun

    hook = _FreezeRobotAtStart()
    (tmp_path / "runs").mkdir()
    config = GraphConfig(steps=200, log_dir=tmp_path / "logs", domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                         record=tmp_path / "runs" / "late", max_restarts=0, stall_timeout=60.0, heal_after=10.0,
                         max_heals=1, start_timeout=8.0)
    with GraphRun(config, hook) as g:
        log = g.follow()
    assert hook.frozen and g.heals == [0] and any(e.startswith("start: step 0 of the robot") for e in g.events)
    assert log.last_step >= 200 and 199 in log.actions
    assert g.recorder_starts == [(0, tmp_path / "runs" / "late.part2")]
    assert [line.endswith("(finalised)") for line, _ in g.bags()] == [True, True]


def test_a_start_without_heals_left_fails_with_the_start_timeout(tmp_path):
    from pv_gait.ros.graph import GraphConfig, GraphRun, StartTimeout

    config = GraphConfig(steps=50, log_dir=tmp_path / "logs", domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                         max_restarts=0, heal_after=None, start_timeout=5.0)
    with pytest.raises(StartTimeout, match="not received within 5.0 s"):
        with GraphRun(config, _FreezeRobotAtStart()):
            pass


def test_heal_after_and_max_heals_are_checked():
    from pv_gait.ros.graph import GraphConfig

    for bad in ({"heal_after": 0.0}, {"heal_after": -1.0}, {"max_heals": -1}):
        with pytest.raises(ValueError, match="heal_after"):
            GraphConfig(steps=10, log_dir=Path("unused"), **bad)
    with pytest.raises(ValueError, match="start_timeout"):
        GraphConfig(steps=10, log_dir=Path("unused"), start_timeout=0.0)


def test_shm_cleaning_removes_only_the_files_of_dead_owners(tmp_path):
    import fcntl

    from pv_gait.ros.graph import clean_shm_zombies

    old = time.time() - 60
    for base in ("fastrtps_port7003", "fastrtps_port7004", "fastrtps_feedbeef", "fastrtps_port7005"):
        (tmp_path / base).write_bytes(b"segment")
    for name in ("fastrtps_port7003_el", "fastrtps_port7004_el", "sem.fastrtps_port7004_mutex"):
        (tmp_path / name).write_bytes(b"")
    for f in tmp_path.iterdir():
        if f.name != "fastrtps_port7005":  # 7005: just created, its owner may not hold its lock yet
            os.utime(f, (old, old))
    live = os.open(tmp_path / "fastrtps_port7003_el", os.O_RDWR)
    fcntl.flock(live, fcntl.LOCK_EX)  # 7003's owner is alive
    try:
        removed = clean_shm_zombies(tmp_path)
    finally:
        os.close(live)
    assert sorted(removed) == ["fastrtps_feedbeef", "fastrtps_port7004", "fastrtps_port7004_el",
                               "sem.fastrtps_port7004_mutex"]
    assert sorted(f.name for f in tmp_path.iterdir()) == ["fastrtps_port7003", "fastrtps_port7003_el",
                                                          "fastrtps_port7005"]


def _lock_held(path: str) -> bool:
    import fcntl

    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def test_a_killed_participants_shared_memory_is_cleaned_and_a_live_ones_is_kept():
    """The real thing: Fast DDS's files of a live rclpy process survive the cleaning; after its
    SIGKILL they are zombies and go."""
    from pv_gait.ros.graph import SHM_DIR, clean_shm_zombies

    child = subprocess.Popen([sys.executable, "-c", "import rclpy, sys, time\nfrom rclpy.node import Node\n"
                              "rclpy.init(); n = Node('shm_owner'); print('up', flush=True); time.sleep(60)"],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "up"
        time.sleep(2.5)  # older than the cleaning's 2 s of grace
        mapped = [line.split(maxsplit=5)[-1] for line in Path(f"/proc/{child.pid}/maps").read_text().splitlines()]
        own = {f for f in mapped if f.startswith(str(SHM_DIR / "fastrtps_")) and not f.endswith("(deleted)")}
        assert own, "the participant maps no Fast DDS segment"
        inodes = {f: os.stat(f).st_ino for f in own}
        clean_shm_zombies()
        assert all(Path(f).exists() and os.stat(f).st_ino == inodes[f] for f in own)  # alive: kept
        child.kill()
        child.wait()
        time.sleep(2.5)
        clean_shm_zombies()
        # dead: gone. A live participant of another graph may have taken the same port number since
        # (ports 7000 + k are shared by every domain), as a new file or the old one: then it holds its lock.
        left = [f for f in own if Path(f).exists() and os.stat(f).st_ino == inodes[f]]
        assert all(_lock_held(f"{f}_el") for f in left), left
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
