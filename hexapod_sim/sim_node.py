"""``hexapod_sim`` node: the kinematic hexapod behind the robot side of the contract.

Publishes, for every control step k (header.stamp = k x 0.1 s): the 12 joint
states, the body odometry, the stability report on the command that led to
step k, and /clock. Executes the per-leg command for the current step only,
after the stability check; an unstable command is not executed and is
reported as vetoed. All physics lives in hexapod_sim.model; this node only
translates messages.

Modes:
- lockstep (default): step k + 1 is computed when the command for step k
  arrives, as fast as messages flow. If none arrives within
  ``resend_timeout`` the observation of step k is published again, so a
  (re)started learner resynchronises; a step is never executed twice.
- realtime: a timer at ``control_rate`` executes the latest command for the
  current step, or "all descend" (always stable) if none came in time.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from rclpy.node import Node

from hexapod_sim.model import Geometry, HexapodModel
from hexapod_sim.scene import scene
from pv_gait.ros import contract
from pv_gait.ros.node_support import (InputMonitor, Param, check_writable_file, declare_all, publisher, rng_streams,
                                      run_node, subscription, warn_once)


class HexapodSimNode(Node):
    """The robot side of the contract around a robot model: the kinematic one here.

    Subclasses put another robot behind the same topics by overriding
    ``NODE_NAME``, ``DEFAULT_RATE`` and :meth:`make_robot` (hexapod_sim.mujoco_node).
    """

    NODE_NAME = "hexapod_sim"
    #: The loop topics it publishes (a container delivers them in process, pv_gait.ros.intra_process).
    STEP_OUTPUTS = (contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY)
    #: realtime mode: control steps per second
    DEFAULT_RATE = 10.0

    @classmethod
    def parameters(cls) -> tuple[Param, ...]:
        """Every parameter of the node (declared by the constructor, listed by --help)."""
        return (
            Param("seed", 0, "Seed of the initial postures (same stream as the in-process runs).", 0, 2**31 - 1),
            Param("mode", "lockstep", "Stepping mode.", choices=("lockstep", "realtime")),
            Param("control_rate", cls.DEFAULT_RATE, "Control steps per second in realtime mode.", 0.01, 1000.0),
            Param("resend_timeout", 0.5, "Lockstep: seconds without a command before the current step is published "
                  "again.", 0.01, 60.0),
            Param("reset_every", 200, "New random posture after every this many steps (0: never).", 0, 10**9),
            Param("max_steps", 0, "Stop executing commands after this many steps (0: no limit).", 0, 10**12),
            Param("state_file", "", "File to keep the step counter and odometry in, to survive a restart; "
                  "empty: none."),
            Param("state_every", 100, "Save the state file every this many steps.", 1, 10**9),
            Param("marker_rate", 10.0, "Markers and pose for viewers (/hexapod/markers, /hexapod/pose) per second of "
                  "wall time, off the stepping path; 0: none.", 0.0, 100.0),
            Param("marker_frame", "odom", "Frame of the markers: odom (the robot walks through it) or base_link (the "
                  "robot stays put: viewers without TF).", choices=contract.MARKER_FRAMES),
        )

    def make_robot(self, rng: Any) -> Any:
        """The robot model: anything with step(action) -> StepResult, reset(), measure()."""
        return HexapodModel(rng)

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(self.NODE_NAME, **node_kwargs)
        values = declare_all(self, self.parameters())
        seed, rate, timeout, state_file = (values[k] for k in ("seed", "control_rate", "resend_timeout", "state_file"))
        self.mode, self.reset_every, self.max_steps = values["mode"], values["reset_every"], values["max_steps"]
        self.state_every, self.marker_frame = values["state_every"], values["marker_frame"]
        marker_rate = values["marker_rate"]
        if state_file:
            check_writable_file(state_file, "state_file")

        self.robot = self.make_robot(rng_streams(seed)["robot"])
        self.step = 0
        self.distance_m = 0.0
        self.state_file = Path(state_file) if state_file else None
        self.restarted = False
        self.run = contract.new_run_id()  # a restart from the state file continues the saved run
        if self.state_file is not None:
            if self.state_file.exists():
                self._restore_state()
            self._save_state()  # at once: a restart before the first periodic save keeps the run and its numbering
        self.vetoed = False
        self.episode_start = True
        self.executed = 0
        self.vetoes = 0
        self.falls = 0
        self.resends = 0
        self.monitor = InputMonitor(self)
        self._pending: "int | None" = None  # realtime: latest command for the current step
        self._out: dict[str, Any] = {}

        self.pub_joints = publisher(self, contract.JOINT_STATES)
        self.pub_odom = publisher(self, contract.ODOMETRY)
        self.pub_stability = publisher(self, contract.STABILITY)
        self.pub_clock = publisher(self, contract.CLOCK)
        self.pub_diagnostics = publisher(self, contract.DIAGNOSTICS)
        subscription(self, contract.LEG_COMMANDS, self.on_command, losses=self.monitor)
        self.monitor.expect([contract.LEG_COMMANDS], quiet=lambda: self.finished)
        if marker_rate > 0:
            self.pub_markers = publisher(self, contract.MARKERS)
            self.pub_pose = publisher(self, contract.POSE)
            self.create_timer(1.0 / marker_rate, self.publish_markers)
        self._last_publish = time.monotonic()
        if self.mode == "lockstep":
            self._timeout = timeout
            self.create_timer(min(timeout, 0.1), self.on_resend_timer)
        else:
            self.create_timer(1.0 / rate, self.on_control_tick)
        self.publish_state()
        self.get_logger().info(f"{self.NODE_NAME} ready: {self.mode} mode, seed {seed}, new posture every "
                               f"{self.reset_every} steps, run {self.run}")

    def _restore_state(self) -> None:
        """After a restart: continue the step numbering above every step published before
        (saved every state_every steps), as a new episode (the posture was lost)."""
        try:
            saved = json.loads(self.state_file.read_text())
            step, distance = int(saved["step"]), float(saved["distance_m"])
            self.run = str(saved.get("run", self.run))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"state file {self.state_file} is unreadable ({exc}); remove it to start afresh") from None
        self.step = step + self.state_every + 1
        self.distance_m = distance
        self.restarted = True
        self.get_logger().warning(f"restarted: continuing at step {self.step} (state saved at step {step}), new posture")

    def _save_state(self) -> None:
        tmp = self.state_file.with_name(self.state_file.name + ".tmp")
        tmp.write_text(json.dumps({"step": self.step, "distance_m": self.distance_m, "run": self.run}))
        tmp.replace(self.state_file)

    @property
    def finished(self) -> bool:
        """True once max_steps commands were executed."""
        return bool(self.max_steps) and self.step >= self.max_steps

    def publish_state(self) -> None:
        """Publish everything the robot measures at the current step."""
        out = self._out  # this node's messages, filled in again every step (publish copies them)
        out["clock"] = contract.clock_msg(self.step, out.get("clock"))
        out["joints"] = contract.joint_states_msg(self.step, *self.robot.measure(), out=out.get("joints"))
        out["odom"] = contract.odometry_msg(self.step, self.distance_m, out.get("odom"))
        out["stability"] = contract.stability_msg(self.step, self.vetoed, self.episode_start, out.get("stability"),
                                                  self.run)
        self.pub_clock.publish(out["clock"])
        self.pub_joints.publish(out["joints"])
        self.pub_odom.publish(out["odom"])
        self.pub_stability.publish(out["stability"])
        self._last_publish = time.monotonic()

    def publish_markers(self) -> None:
        """What a viewer shows of the current step (markers and pose, pv_gait.ros.contract)."""
        alpha, _lift, force = self.robot.measure()
        body_x = self.distance_m if self.marker_frame == "odom" else 0.0
        view = scene(alpha, force, body_x, getattr(self.robot, "geometry", Geometry()))
        self.pub_markers.publish(contract.markers_msg(self.step, view, self.vetoed, self.marker_frame))
        self.pub_pose.publish(contract.pose_msg(self.step, self.distance_m))

    def execute(self, action: int) -> None:
        """Run one control step with ``action`` and publish the new state."""
        result = self.robot.step(action)  # the model vetoes unstable commands itself
        self.executed += 1
        self.vetoes += result.vetoed
        if result.fell:  # a physical robot only; it was set upright in a new posture
            self.falls += 1
            self.get_logger().error(f"the robot fell at step {self.step} (command {action}); new posture")
            self.pub_diagnostics.publish(contract.fall_msg(self.step, action))
        self.distance_m += result.advance / contract.UNITS_PER_METRE
        self.vetoed = result.vetoed
        self.step += 1
        self.episode_start = bool(self.reset_every) and self.step % self.reset_every == 0
        if result.fell:
            self.episode_start = True  # the posture was renewed by the robot itself
        elif self.episode_start:
            self.robot.reset()
        if self.state_file is not None and self.step % self.state_every == 0:
            self._save_state()
        self.publish_state()

    def on_command(self, msg) -> None:
        """A per-leg command: executed only if it is valid and for the current step."""
        try:
            step, action = contract.parse_command(msg)
        except contract.ContractError as exc:
            self.monitor.reject(contract.LEG_COMMANDS, exc)
            return
        run = contract.command_run(msg)
        if run and run != self.run:  # meant for another run: a replay, or a learner of another robot
            self.monitor.reject(contract.LEG_COMMANDS, contract.ContractError(
                f"leg_commands: for run {run!r}, this robot's run is {self.run!r}", "foreign run"))
            return
        if step != self.step:
            self.monitor.reject(contract.LEG_COMMANDS, "stale step" if step < self.step else "future step")
            return
        if self.finished:
            warn_once(self, "finished", f"max_steps {self.max_steps} reached at step {self.step}: no more commands are "
                      "executed (the node keeps publishing nothing new; stop it with Ctrl-C)")
            return
        self.monitor.accept()
        if self.mode == "lockstep":
            self.execute(action)
        else:
            self._pending = action

    def closing_report(self) -> str:
        """The closing line of the node (pv_gait.ros.node_support.run_node)."""
        return (f"stopped at step {self.step}: {self.executed} commands, {self.vetoes} vetoed, {self.falls} falls, "
                f"{self.resends} re-sends, {sum(self.monitor.rejected.values())} inputs rejected")

    def on_resend_timer(self) -> None:
        """Lockstep: publish the current step again if the graph went quiet."""
        if not self.finished and time.monotonic() - self._last_publish >= self._timeout:
            self.resends += 1
            self.publish_state()

    def on_control_tick(self) -> None:
        """Realtime: execute the command received for this step, or all descend."""
        if self.finished:
            return
        action, self._pending = self._pending, None
        if action is None:
            self.monitor.reject(contract.LEG_COMMANDS, "missed deadline")  # no command in time: all descend
            action = 0
        self.execute(action)


def main(args: "list[str] | None" = None) -> int:
    """Console script ``hexapod_sim``."""
    return run_node(HexapodSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
