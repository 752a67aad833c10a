"""``pv-gait fault``: a fault campaign against the running node graph, with one summary.

Runs the graph as ``pv-gait bringup`` does (lockstep, recording, restart
policy) and, from inside the watcher:

1. injects adversarial inputs on every topic a node consumes (wrong lengths,
   unknown or duplicate names, NaN/inf, out-of-range angles, negative forces,
   wrong feature layouts, malformed stability reports, stale and future
   steps) and reads back, from each consumer's ``/diagnostics`` status, how
   many it rejected;
2. SIGKILLs the nodes one after the other at fixed steps; bringup restarts
   them and the graph resynchronises;
3. follows the learner's progress (its status carries the transitions it has
   learned and its last step), so that every fault's cost in learned
   transitions is measured: the gap between the transitions the robot
   produced and those the learner holds.

The summary: faults injected and survived, inputs tried and rejected, and the
learned transitions lost per fault against what the checkpoint interval
allows (a learner kill loses at most ``checkpoint_every``, a robot kill at
most the step it was reporting, ``IN_FLIGHT``; any other fault loses nothing).
Exit status 0 only if every claim holds.
"""

from __future__ import annotations

import argparse
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait.core.steplog import StepLog
from pv_gait.ros.graph import GraphConfig, GraphRun, WatchHook
from pv_gait.tools.args import graph_run_options, graph_steps, positive_int

#: Which node consumes (and must reject) each input topic.
CONSUMERS = {"joint_states": "feature_detector", "features": "learner", "odometry": "learner",
             "stability": "learner", "leg_commands": "hexapod_sim"}
#: Steps the graph must go on after a fault before the next one.
RECOVERY_STEPS = 200
#: Steps between two kills at least.
KILL_SPACING = 300
#: Nodes killed in turn, the learner twice.
KILL_ORDER = ("learner", "hexapod_sim", "feature_detector", "recorder", "learner")
#: Transitions a robot kill may cost: the step whose reports it was publishing. The campaign
#: kills the robot the moment the watcher sees a step's odometry; a reliable writer killed
#: then cannot re-send a sample that one reader missed, so the watcher and the recorder may
#: hold step k while the learner never got it (seen once in CI, 2026-12-18: step 2266 in
#: the bag without the learner's answer). The restarted robot starts a new episode, so k
#: cannot come back.
IN_FLIGHT = {"hexapod_sim": 1}
#: Steps by which the matching of a restarted recorder's odometry reader may precede that of
#: its /clock reader, which dates the hand-over (see _handover); without a /clock, by which the
#: watcher's timeline may lag the robot (it hears each step a little after the recorder).
HANDOVER_SLACK = 50
#: Steps before its kill that a recorder may not have written yet: its open chunk (some 26 steps
#: of 64 KiB) and the messages DDS had received but Python had not taken (some 2 s of lockstep).
BACKLOG_SLACK = 500


def adversarial_inputs(step: int, n_irrelevant: int = 0) -> list[tuple[str, Any]]:
    """(topic key, message) pairs that the consumer of each topic must reject at ``step``.

    ``step`` is the current step of the graph: stale messages use step - 50,
    future commands step + 1000; nothing here is valid for the current step.
    """
    from pv_gait.core.features import feature_names
    from pv_gait.ros import contract

    stale, future = max(0, step - 50), step + 1000
    names = feature_names(n_irrelevant)
    out: list[tuple[str, Any]] = []

    def joints(mutate) -> Any:
        msg = contract.joint_states_msg(step, np.zeros(6), np.zeros(6), np.full(6, 10.0 / 6))
        mutate(msg)
        return msg

    def set_(attr: str, index: int, value: Any):
        def mutate(msg: Any) -> None:
            values = list(getattr(msg, attr))
            values[index] = value
            setattr(msg, attr, values)
        return mutate

    out += [("joint_states", joints(lambda m: setattr(m, "position", list(m.position)[:-1]))),  # 12 names, 11 positions
            ("joint_states", joints(set_("name", 0, "L4_alpha"))),  # unknown joint
            ("joint_states", joints(set_("name", 1, "L1_alpha"))),  # duplicate joint
            ("joint_states", joints(set_("position", 2, float("nan")))),
            ("joint_states", joints(set_("position", 3, 2.0))),  # swing angle beyond the joint limit
            ("joint_states", joints(set_("effort", 8, -5.0))),  # negative foot force
            ("joint_states", contract.joint_states_msg(stale, np.zeros(6), np.zeros(6), np.full(6, 10.0 / 6)))]

    def features(mutate=None, at: int = step, layout: "tuple[str, ...]" = names) -> Any:
        msg = contract.features_msg(at, layout, np.zeros(len(layout), dtype=bool))
        if mutate is not None:
            mutate(msg)
        return msg

    out += [("features", features(layout=feature_names(n_irrelevant + 3))),  # layout of another configuration
            ("features", features(set_("position", 0, 0.5))),
            ("features", features(set_("position", 5, float("inf")))),
            ("features", features(lambda m: setattr(m, "position", list(m.position)[:-2]))),
            ("features", features(at=stale))]
    bad_odom = contract.odometry_msg(step, 0.0)
    bad_odom.pose.pose.position.x = float("nan")
    out += [("odometry", bad_odom), ("odometry", contract.odometry_msg(stale, 0.0))]
    no_status = contract.stability_msg(step, False)
    no_status.status = []
    bad_flag = contract.stability_msg(step, False)
    bad_flag.status[0].values[1].value = "maybe"
    wrong_step = contract.stability_msg(step, False)
    wrong_step.status[0].values[0].value = str(step + 1)
    out += [("stability", no_status), ("stability", bad_flag), ("stability", wrong_step),
            ("stability", contract.stability_msg(stale, False))]

    def command(mutate=None, at: int = step) -> Any:
        msg = contract.command_msg(at, 0)
        if mutate is not None:
            mutate(msg)
        return msg

    out += [("leg_commands", command(set_("name", 0, "L4"))),
            ("leg_commands", command(set_("position", 1, 2.0))),
            ("leg_commands", command(set_("position", 2, float("nan")))),
            ("leg_commands", command(lambda m: (setattr(m, "name", list(m.name)[:5]), setattr(m, "position", list(m.position)[:5])))),
            ("leg_commands", command(at=stale)),
            ("leg_commands", command(at=future))]
    return out


@dataclass
class Fault:
    """One SIGKILL and what it cost."""

    node: str
    scheduled: int
    step: int
    time: float
    before: "tuple[int, int] | None" = None
    """(learned, step) of the learner's last status before the kill."""
    after: "tuple[int, int] | None" = None
    """(learned, step) just before the next fault, or at the end of the run."""
    survived: bool = False

    def lost(self, log: StepLog) -> "int | None":
        """Learned transitions this fault cost: the growth of the gap between the
        transitions the robot produced and those the learner holds. Computed after
        the run, when the watcher has every step's report."""
        if self.before is None or self.after is None:
            return None
        return gap(log, *self.after) - gap(log, *self.before)


def gap(log: StepLog, learned: int, step: int) -> int:
    """Transitions the robot produced up to ``step`` that the learner (holding ``learned``) does not hold."""
    return log.learnable(step) - learned


@dataclass
class Campaign(WatchHook):
    """The watcher hook that injects inputs and faults and measures their cost."""

    inject_at: int
    kill_steps: list[tuple[int, str]]
    repeats: int
    n_irrelevant: int = 0
    publishers: dict[str, Any] = field(default_factory=dict)
    rejected: dict[str, int] = field(default_factory=dict)
    progress: list[tuple[float, int, int]] = field(default_factory=list)  # the learner's (time, learned, step)
    tried: dict[str, int] = field(default_factory=dict)
    baseline: "dict[str, int] | None" = None
    rejected_by_injection: "dict[str, int] | None" = None
    injected_time: float = 0.0
    faults: list[Fault] = field(default_factory=list)
    phase: str = "warmup"
    heals_seen: int = 0
    timeline: list[tuple[int, int]] = field(default_factory=list)
    """(wall-clock ns, the watcher's newest step) every 10 ms: which step the robot was at when
    a restarted recorder received its first message."""

    def attach(self, node: Any) -> None:
        from pv_gait.ros import contract
        from pv_gait.ros.node_support import publisher

        topics = {"joint_states": contract.JOINT_STATES, "features": contract.FEATURES, "odometry": contract.ODOMETRY,
                  "stability": contract.STABILITY, "leg_commands": contract.LEG_COMMANDS}
        self.publishers = {key: publisher(node, topic) for key, topic in topics.items()}

    def on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if not status.name.endswith(": inputs"):
                continue
            values = {kv.key: kv.value for kv in status.values}
            name = status.name[: -len(": inputs")]
            self.rejected[name] = int(values.get("rejected", 0))
            if name == "learner" and "learned" in values:
                self.progress.append((time.monotonic(), int(values["learned"]), int(values["step"])))

    def tick(self, graph: GraphRun) -> None:
        log, now = graph.log, time.monotonic()
        if len(graph.heals) > self.heals_seen:
            self.heals_seen = len(graph.heals)
            if self.phase in ("warmup", "settle"):  # restarted consumers count afresh: inject again
                self.phase, self.tried, self.rejected, self.baseline = "warmup", {}, {}, None
        if self.phase == "warmup" and log.last_step >= self.inject_at and set(CONSUMERS.values()) <= set(self.rejected):
            self.baseline = dict(self.rejected)
            for _ in range(self.repeats):
                for key, msg in adversarial_inputs(log.last_step, self.n_irrelevant):
                    self.publishers[key].publish(msg)
                    self.tried[key] = self.tried.get(key, 0) + 1
            self.injected_time, self.phase = now, "settle"
        elif self.phase == "settle" and now - self.injected_time > 3.0:  # three status periods
            self.rejected_by_injection = {n: self.rejected.get(n, 0) - self.baseline.get(n, 0) for n in set(CONSUMERS.values())}
            self.phase = "kills"
        elif self.phase == "kills" and self._recovered(log, now):
            done = {(f.scheduled, f.node) for f in self.faults}
            for step, name in self.kill_steps:
                if (step, name) not in done and log.last_step >= max(step, self._earliest()):
                    proc = graph.process(name)
                    if proc.alive:
                        self.faults.append(Fault(name, step, log.last_step, now, before=self.sample(before=now)))
                        proc.proc.kill()
                        proc.proc.wait(10)
                    break

        wall = time.time_ns()  # the clock of the recorder's log times
        if not self.timeline or wall - self.timeline[-1][0] >= 10_000_000:
            self.timeline.append((wall, log.last_step))

    def step_at(self, wall_ns: int) -> "int | None":
        """The watcher's newest step at wall-clock time ``wall_ns`` (None: before the timeline)."""
        before = [step for t, step in self.timeline if t <= wall_ns]
        return before[-1] if before else None

    def _earliest(self) -> int:
        """Kills come at least KILL_SPACING steps apart, however late the previous one was."""
        return self.faults[-1].step + KILL_SPACING if self.faults else 0

    def _recovered(self, log: StepLog, now: float) -> bool:
        """The last fault is behind us: the graph went on for RECOVERY_STEPS and the learner
        reported progress since, so the next fault's cost is measured on its own."""
        if not self.faults:
            return True
        last = self.faults[-1]
        return (log.last_step >= last.step + RECOVERY_STEPS
                and any(t > last.time + 1.0 and step >= last.step + RECOVERY_STEPS // 2 for t, _, step in self.progress))

    def sample(self, before: float) -> "tuple[int, int] | None":
        """(learned, step) of the learner's last status before ``before``."""
        samples = [(learned, step) for t, learned, step in self.progress if t <= before and step >= 0]
        return samples[-1] if samples else None


def run_campaign(args: argparse.Namespace) -> int:
    """Run the graph with the campaign and print the summary; 0 if every claim holds."""
    from pv_gait.core.params import config_dir, load_params
    from pv_gait.core.persistence import load_checkpoint

    params_file = Path(args.params_file) if args.params_file else config_dir() / "paper.yaml"
    params = load_params(params_file)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    log_dir = Path(args.log_dir or Path(".ros") / "fault" / stamp)
    span = args.steps - args.inject_at
    kill_steps = [(args.inject_at + span * (i + 1) // (len(KILL_ORDER) + 1), name) for i, name in enumerate(KILL_ORDER)]
    campaign = Campaign(args.inject_at, kill_steps, args.repeats, params.task.n_irrelevant)
    config = GraphConfig(steps=args.steps, log_dir=log_dir, seed=params.seed, algorithm=params.algorithm,
                         params_file=params_file, domain_id=args.domain_id, record=Path(args.runs_dir) / f"fault-{stamp}",
                         learner={"checkpoint_every": args.checkpoint_every},
                         max_restarts=max(args.max_restarts, KILL_ORDER.count("learner")),
                         stall_timeout=args.stall_timeout, heal_after=args.heal_after or None, progress=not args.quiet)
    print(f"pv-gait fault: {args.steps} lockstep steps, checkpoint every {args.checkpoint_every}, inputs at step "
          f"{args.inject_at}, kills at " + ", ".join(f"{n}@{s}" for s, n in kill_steps) + f"; logs in {log_dir}")
    with GraphRun(config, hook=campaign) as graph:
        log = graph.follow()
        graph.wait(1.5)  # the learner answers the last step before it is stopped
    _, extra = load_checkpoint(log_dir / "learner.npz")  # saved by the learner at shutdown
    final = (int(extra["learned"]), int(extra["step"]))
    final_gap = gap(log, *final)
    kill_times = [f.time for f in campaign.faults]
    for i, fault in enumerate(campaign.faults):
        proc = graph.process(fault.node)
        following = campaign.faults[i + 1].step if i + 1 < len(campaign.faults) else log.last_step
        fault.survived = proc.restarts >= 1 and following - fault.step >= RECOVERY_STEPS
        # the gap just before the next fault (or at the end): what this fault cost, once resynchronised
        fault.after = campaign.sample(before=kill_times[i + 1]) if i + 1 < len(kill_times) else final
    parts = graph.bags()
    readable = dict(zip(graph.part_paths, (r for _, r in parts)))
    starts = [(down, readable.get(part)) for down, part in graph.recorder_starts]
    return _print_summary(args, campaign, log, final_gap, graph.codes, parts, starts, graph.heals,
                          (log_dir / "learner.log").read_text(errors="replace"))


def _print_summary(args: argparse.Namespace, campaign: Campaign, log: StepLog, final_gap: int,
                   codes: dict[str, "int | None"], parts: list[tuple[str, "Path | None"]],
                   starts: list[tuple[int, "Path | None"]], heals: list[int], learner_log: str) -> int:
    from pv_gait.ros.bag.reading import load_run

    ok = True
    unseen = set(log.odometry) ^ set(log.vetoed)
    print(f"steps: {log.last_step}; watcher reports incomplete for {len(unseen)} steps")
    survived = sum(f.survived for f in campaign.faults)
    print(f"faults injected: {len(campaign.faults)} SIGKILLs; survived: {survived} (restarted, and the run went on)")
    ok &= survived == len(campaign.faults) == len(KILL_ORDER)
    heal_cost = args.checkpoint_every + 1  # a learner stuck in the freeze may need SIGKILL; the robot's step in flight
    print(f"graph heals: {len(heals)}" + (f" (frozen at step {', '.join(map(str, heals))} with every node alive: every "
                                          f"node and the watcher stopped and started; each may cost {heal_cost})"
                                          if heals else ""))
    allowed_total = heal_cost * sum(h < campaign.faults[0].step for h in heals) if campaign.faults else 0
    resumed = [int(m) for m in re.findall(r"resumed from .*: (\d+) transitions learned before", learner_log)]
    for i, f in enumerate(campaign.faults):
        until = campaign.faults[i + 1].step if i + 1 < len(campaign.faults) else log.last_step + 1
        healed = sum(f.step <= h < until for h in heals)
        allowed = (args.checkpoint_every if f.node == "learner" else IN_FLIGHT.get(f.node, 0)) + heal_cost * healed
        allowed_total += allowed
        lost = f.lost(log)
        within = lost is not None and 0 <= lost <= allowed
        ok &= within
        note = ""
        if f.node == "learner" and resumed and not heals:  # a heal resumes the learner too: no pairing then
            note = f"; resumed from a checkpoint of {resumed.pop(0)} transitions"
        if healed:
            note += f"; {healed} heal(s) after it"
        print(f"  {f.node:>16} killed (watcher at step {f.step:>6}): learned transitions lost {lost} "
              f"(allowed {allowed}: {'ok' if within else 'EXCEEDED'}{note})")
    tried = sum(campaign.tried.values())
    rejected = campaign.rejected_by_injection or {}
    expected = {node: sum(n for key, n in campaign.tried.items() if CONSUMERS[key] == node) for node in set(CONSUMERS.values())}
    print(f"inputs tried: {tried}; rejected: {sum(rejected.values())}; acted on: {tried - sum(rejected.values())}")
    for node in sorted(expected):
        print(f"  {node:>16}: tried {expected[node]}, rejected {rejected.get(node, 0)}")
        ok &= rejected.get(node, 0) == expected[node]
    in_flight = sum(IN_FLIGHT.get(f.node, 0) for f in campaign.faults)
    print(f"steps lost: {final_gap} learned transitions in all; allowed: {allowed_total} "
          f"({KILL_ORDER.count('learner')} learner kills x {args.checkpoint_every}, robot kills' steps in flight "
          f"{in_flight}" + (f", {len(heals)} heals x {heal_cost}" if heals else "") + "); "
          f"{'ok' if final_gap <= allowed_total else 'EXCEEDED'}")
    ok &= final_gap <= allowed_total
    recorded: set[int] = set()
    for line, readable in parts:
        print(line)
        if readable is None:
            ok = False
        else:
            recorded |= set(load_run(readable).odometry)  # the steps whose odometry is in the bag
    seen = set(log.odometry)  # the steps the watcher logged: the run's, as far as this process knows
    handed, line = _handover(campaign, seen - recorded, starts)
    print(_bag_line(seen, recorded, line))
    ok &= handed
    print("node exit codes: " + ", ".join(f"{k} {v}" for k, v in codes.items()))
    print("result: " + ("every claim holds" if ok else "SOME CLAIM FAILED"))
    return 0 if ok else 1


def _bag_line(seen: set[int], recorded: set[int], handover: str) -> str:
    """The report's line on the bag: how many of the steps the watcher logged (``seen``) it holds,
    with ``handover`` (:func:`_handover`'s account). The bag may also hold a step the watcher had
    not logged complete when it stopped (a step's odometry waits for its report, and the recorder
    is another reader; seen in CI, 2026-12-25: 5,976 steps in the bag, 5,975 logged): said after
    the account, not counted as recorded."""
    extra = recorded - seen
    return (f"bag: {len(recorded & seen)} of {len(seen)} steps recorded" + handover
            + (f"; the bag also holds {len(extra)} more, which the watcher had not logged: steps {_spans(extra)}"
               if extra else ""))


def _handover(campaign: Campaign, missing: set[int], starts: list[tuple[int, "Path | None"]]) -> tuple[bool, str]:
    """Whether the bag lost only what transient local cannot hand over, and the line that says so.

    ``starts``: for each restart of the recorder (after its kill, or in a heal), the watcher's
    step when it stopped and the readable bag part it was started again on. A restarted
    recorder is handed the last ``STEP_QOS.depth`` steps published before its reader matched.
    Lockstep runs some 250 steps/s and a recorder restart takes seconds, so on a loaded machine
    it may come back more than ``depth`` steps after its kill: then the oldest steps of its
    downtime are beyond the history (seen in CI, 2026-12-20: 368 steps). Those may be missing,
    and what it had not yet written when it was killed (``BACKLOG_SLACK``); nothing else.

    The step at which it matched is read from the part itself: its first /clock message, which
    is volatile (never handed over), so it is the robot's step when the recorder began to hear
    the robot's node. The watcher's step at that message's receive time is only a fallback: a
    loaded watcher lags the robot (by 108 steps in CI, 2026-12-25, which made a complete
    hand-over look short). ``HANDOVER_SLACK`` covers the gap between the matching of the
    robot's /clock and odometry writers (or the watcher's lag, in the fallback)."""
    from rclpy.serialization import deserialize_message

    from pv_gait.ros import contract
    from pv_gait.ros.bag.rosbag import read_messages

    depth = contract.STEP_QOS.depth
    windows, told = [], []
    for down, part in starts:
        first = next(iter(read_messages(part, {contract.ODOMETRY})), None) if part is not None else None
        if first is None:
            told.append(f"the recorder stopped at step {down} and its next part holds no odometry")
            continue
        clock = next(iter(read_messages(part, {contract.CLOCK})), None)
        back, source = None, "its first /clock"
        if clock is not None:
            try:
                back = contract.stamp_step(deserialize_message(clock.data, contract.TOPIC_TYPES[contract.CLOCK]).clock)
            except (contract.ContractError, RuntimeError, TypeError, ValueError):
                pass  # a /clock off the step grid, or not a Clock, dates nothing
        if back is None:
            back, source = campaign.step_at(first.log_time_ns), "the watcher's step at its first odometry"
        if back is None:
            told.append(f"the recorder stopped at step {down} and its next part came before the watcher's timeline")
            continue
        windows.append((down - BACKLOG_SLACK, back - depth + 1 + HANDOVER_SLACK))
        told.append(f"the recorder stopped at step {down}, received again at step {back} ({source}) and was handed "
                    f"the last {depth} steps, from {back - depth + 1}")
    restarts = "; ".join(told) or "the recorder was never restarted"
    if not missing:
        return True, f" (every step: {restarts})"
    beyond = {k for k in missing if not any(low <= k < high for low, high in windows)}
    return not beyond, (f" ({len(missing)} missing, steps {_spans(missing)}: {restarts}; "
                        + (f"steps {_spans(beyond)} were not beyond a history: LOST)" if beyond else
                           "each beyond the history a restarted recorder is handed: ok)"))


def _spans(steps: set[int]) -> str:
    """Steps as runs of consecutive numbers: ``{3, 4, 5, 9}`` -> ``"3-5, 9"``."""
    spans: list[list[int]] = []
    for step in sorted(steps):
        if spans and step == spans[-1][1] + 1:
            spans[-1][1] = step
        else:
            spans.append([step, step])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in spans)


def cmd_fault(args: argparse.Namespace) -> int:
    """``pv-gait fault``."""
    if args.inject_at >= args.steps // 2:
        raise ValueError("--inject-at must be well before the end (less than half of --steps)")
    return run_campaign(args)


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register ``fault`` on the pv-gait command line."""
    p = sub.add_parser("fault", parents=[graph_run_options("fault", stall_timeout=60.0)],
                       help="fault campaign on the node graph: bad inputs, SIGKILLs, what each cost")
    p.add_argument("--steps", type=graph_steps, default=20000, help="lockstep steps (default 20000)")
    p.add_argument("--checkpoint-every", type=positive_int, default=500, help="learner checkpoint interval (default 500)")
    p.add_argument("--inject-at", type=positive_int, default=1500, help="step of the bad-input injection (default 1500)")
    p.add_argument("--repeats", type=positive_int, default=10, help="copies of each bad input (default 10)")
    p.add_argument("--params-file", help="ROS 2 parameter file (default: config/paper.yaml)")
    p.set_defaults(func=cmd_fault)
