"""A physics hexapod in MuJoCo behind the same interface as the kinematic model.

ROS-free. :class:`MujocoHexapod` has what the simulator node needs of a robot
(``step``, ``reset``, ``measure``, ``positions``, ``in_air``, ``geometry``), so
the ``hexapod_mujoco`` node is the ``hexapod_sim`` node with this robot inside.
Geometry, gains and the motion of one control step are argued in docs/model.md
("The physics robot").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexapod_sim.model import (
    CONTACT_THRESHOLD,
    LEG_LEFT,
    LEG_ROW,
    LEGS,
    LIFT_UP,
    N_LEGS,
    Geometry,
    StepResult,
    leg_mask,
    transition,
)


@dataclass(frozen=True)
class PhysicsConfig:
    """Dimensions (m, kg), gains and timing of the physics robot."""

    leg_pitch: float = 0.10
    """Distance along the body between the front (rear) and middle hips."""
    hip_lateral: float = 0.04
    """Lateral distance of the hips from the centre line (body half width)."""
    reach: float = 0.025 / math.sin(0.4)
    """Horizontal hip-to-foot distance R. Chosen so that a full swing of the
    swing joint (+-0.4 rad) moves a foot 2 R sin 0.4 = 0.050 m: one tripod step
    advances the body 50 mm, the kinematic model's 50 units (1 unit = 1 mm)."""
    leg_height: float = 0.06
    """Hip-to-foot height h when the lift joint is at 0."""
    foot_radius: float = 0.008
    body_mass: float = 1.0
    leg_mass: float = 0.06
    """Mass of one leg (femur, tibia and foot)."""
    friction: float = 1.5
    """Sliding friction coefficient of feet and floor (rubber feet)."""
    impratio: float = 10.0
    """MuJoCo's frictional-to-normal impedance ratio: stiff friction, so that
    feet that should grip do not creep (elliptic friction cones)."""
    kp_swing: float = 15.0
    """Position gain of the swing (alpha) servos, N m / rad."""
    kp_lift: float = 20.0
    """Position gain of the lift (beta) servos, N m / rad."""
    damping: float = 0.3
    """Joint damping, N m s / rad: servo time constant damping / kp of 15-40 ms."""
    timestep: float = 0.004
    """Physics time step, s (implicit-fast integrator)."""
    lift_time: float = 0.1
    """Phase 1 of a control step: stepping legs lift."""
    swing_time: float = 0.4
    """Phase 2: stepping legs swing forward, supporting legs swing back (alpha-balance).
    Slow enough that stopping the body does not tip it over its support edge: the
    cosine profile's peak acceleration 2.47 x 0.05 m / T^2 stays below g x margin / height."""
    lower_time: float = 0.16
    """Phase 3: landing legs lower to the ground (long enough to carry load when it ends)."""
    press: float = 0.03
    """Feet on the ground are driven this far (rad) below the contact height, so that every
    one of them carries load through the servo's compliance (six feet on a rigid body
    would otherwise share it arbitrarily, and an unloaded foot reads as in the air)."""
    control_period: float = 0.02
    """The servo targets follow a cosine profile, updated at this period (50 Hz)."""
    settle_time: float = 0.3
    """After a new posture is set: time for the body to settle on its feet."""
    stability_margin: float = 15.0
    """Margin (mm) of the stability check: the centre of mass must lie this far inside
    the support polygon (measured along the body at its centre line)."""
    fall_tilt: float = 0.15
    """A body tilted more than this (rad) from upright has fallen (accepted supports stay below 0.03)."""
    fall_height: float = 0.045
    """A body centre lower than this (m) has fallen (standing: 0.068)."""

    def __post_init__(self) -> None:
        if not self.leg_pitch > 2 * self.reach * math.sin(0.4):
            raise ValueError("leg_pitch must exceed the full swing of a foot, or some tripods are unstable")
        for name in ("lift_time", "swing_time", "lower_time", "timestep", "reach", "leg_height"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")

    @property
    def geometry(self) -> Geometry:
        """The kinematic geometry (in mm) that the stability check and alpha-balance use."""
        half = 1000.0 * self.reach * math.sin(0.4)
        return Geometry(half_swing=half, leg_pitch=1000.0 * self.leg_pitch,
                        foot_lateral=1000.0 * (self.hip_lateral + self.reach), stability_margin=self.stability_margin)

    @property
    def step_time(self) -> float:
        """Physics time of one control step (the three phases)."""
        return self.lift_time + self.swing_time + self.lower_time

    @property
    def stand_height(self) -> float:
        """Height of the body centre with every foot on the ground and the lift joints at 0."""
        return self.leg_height + self.foot_radius


def mjcf(config: PhysicsConfig = PhysicsConfig()) -> str:
    """The MJCF model text: a box body, six 2-DOF legs with position servos, a floor."""
    c = config
    legs = []
    actuators = []
    for j, leg in enumerate(LEGS):
        side = 1.0 if LEG_LEFT[j] else -1.0
        x, y = LEG_ROW[j] * c.leg_pitch, side * c.hip_lateral
        # Axes chosen so that + alpha moves the foot forward and + beta lifts it, on both sides.
        legs.append(f"""
      <body name="{leg}_hip" pos="{x:.5f} {y:.5f} 0">
        <joint name="{leg}_alpha" axis="0 0 {-side:.0f}" range="-0.6 0.6"/>
        <geom name="{leg}_servo" type="cylinder" size="0.008 0.008" mass="0.01" contype="0"/>
        <body name="{leg}_leg">
          <joint name="{leg}_beta" axis="{side:.0f} 0 0" range="-0.3 0.9"/>
          <geom name="{leg}_femur" type="capsule" fromto="0 0 0 0 {side * c.reach:.5f} 0" size="0.005" mass="{0.5 * c.leg_mass:.4f}"/>
          <geom name="{leg}_tibia" type="capsule" fromto="0 {side * c.reach:.5f} 0 0 {side * c.reach:.5f} {-c.leg_height:.5f}" size="0.004" mass="{0.3 * c.leg_mass:.4f}"/>
          <geom name="{leg}_foot" type="sphere" pos="0 {side * c.reach:.5f} {-c.leg_height:.5f}" size="{c.foot_radius:.4f}" mass="{0.2 * c.leg_mass:.4f}" rgba="0.8 0.3 0.2 1"/>
        </body>
      </body>""")
        actuators.append(f'    <position name="{leg}_alpha_servo" joint="{leg}_alpha" kp="{c.kp_swing}" ctrlrange="-0.6 0.6"/>')
        actuators.append(f'    <position name="{leg}_beta_servo" joint="{leg}_beta" kp="{c.kp_lift}" ctrlrange="-0.3 0.9"/>')
    return f"""<mujoco model="pv_gait_hexapod">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{c.timestep}" integrator="implicitfast" cone="elliptic" impratio="{c.impratio}"/>
  <visual><headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6"/></visual>
  <default>
    <joint type="hinge" damping="{c.damping}" armature="0.0005"/>
    <!-- robot geoms collide with the floor only (contype 1, conaffinity 0) -->
    <geom contype="1" conaffinity="0" friction="{c.friction} 0.005 0.0001" condim="3" solref="{2 * c.timestep} 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1" contype="1" conaffinity="1" rgba="0.82 0.85 0.88 1"/>
    <body name="base_link" pos="0 0 {c.stand_height:.5f}">
      <freejoint name="root"/>
      <geom name="torso" type="box" size="{c.leg_pitch + 0.02:.4f} {c.hip_lateral - 0.005:.4f} 0.012" mass="{c.body_mass}" rgba="0.25 0.35 0.6 1"/>{"".join(legs)}
    </body>
  </worldbody>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
</mujoco>
"""


class MujocoHexapod:
    """Six-legged physics robot, commanded like the kinematic model.

    ## Description
    A 1 kg box body with six legs (L1 L2 L3 left, R1 R2 R3 right, front to
    rear), each with a swing joint (alpha, about the vertical; + = foot forward)
    and a lift joint (beta; + = foot up), driven by position servos; point-like
    spherical feet with friction on a flat floor.

    ## Actions
    As the kinematic model: bit j of an integer in [0, 64) makes leg ``LEGS[j]``
    step. A control step is a timed motion: stepping legs lift, then swing to the
    advanced angle (and stay in the air) while the supporting legs swing back by
    the alpha-balance rule; landing legs (in the air, told to descend) lower at
    the end. The targets come from :func:`hexapod_sim.model.transition` applied
    to the *measured* state, in joint space.

    ## Measurements
    Everything the robot reports comes from the physics: swing and lift angles
    from the joints, foot forces from the contacts (a foot carrying less than
    0.5 N is in the air), the distance walked from the body's pose.

    ## Safety
    Before executing, the commanded support set is checked for static stability
    (the kinematic model's check on the measured foot positions); an unstable
    command is vetoed and not executed. A body tilted more than ``fall_tilt`` or
    lower than ``fall_height`` has fallen: reported in the step result, and
    the robot is set upright again in a new posture.

    Args:
        rng: draws the random postures.
        config: dimensions, gains and timing.
        veto: False disables the stability check (tests of the physics only).
    """

    def __init__(self, rng: np.random.Generator, config: PhysicsConfig = PhysicsConfig(), veto: bool = True) -> None:
        import mujoco

        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self._mj = mujoco
        self.rng, self.config, self.veto = rng, config, veto
        self.geometry = config.geometry
        self.model = mujoco.MjModel.from_xml_string(mjcf(config))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._alpha_q = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_alpha")] for leg in LEGS])
        self._beta_q = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_beta")] for leg in LEGS])
        self._alpha_u = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{leg}_alpha_servo") for leg in LEGS])
        self._beta_u = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{leg}_beta_servo") for leg in LEGS])
        self._foot = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot"): j for j, leg in enumerate(LEGS)}
        self._body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base_link")
        self._force6 = np.zeros(6)
        self.physics_steps = 0
        self.max_tilt, self.min_height = 0.0, math.inf  # extremes during the last step (sampled at 50 Hz)
        self.reset()

    # -- measurements ------------------------------------------------------------------
    @property
    def alpha(self) -> np.ndarray:
        """Measured swing angles (rad), in LEGS order."""
        return self.data.qpos[self._alpha_q].copy()

    @property
    def lift(self) -> np.ndarray:
        """Measured lift angles (rad), in LEGS order."""
        return self.data.qpos[self._beta_q].copy()

    def foot_forces(self) -> np.ndarray:
        """Normal contact force on each foot (N), from the contacts of the last physics step."""
        forces = np.zeros(N_LEGS)
        d = self.data
        for i in range(d.ncon):
            con = d.contact[i]
            j = self._foot.get(con.geom1, self._foot.get(con.geom2))
            if j is not None:
                self._mj.mj_contactForce(self.model, d, i, self._force6)
                forces[j] += abs(self._force6[0])  # normal component, in the contact frame
        return forces

    def measure(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(swing angles, lift angles, foot forces) as the robot's sensors report them."""
        return self.alpha, self.lift, self.foot_forces()

    @property
    def positions(self) -> np.ndarray:
        """Measured foot advance positions in the kinematic unit (mm): R sin(alpha)."""
        return 1000.0 * self.config.reach * np.sin(self.alpha)

    @property
    def in_air(self) -> np.ndarray:
        """True for each foot that carries less than the contact threshold."""
        return self.foot_forces() < CONTACT_THRESHOLD

    @property
    def body_x(self) -> float:
        """Forward position of the body centre (m)."""
        return float(self.data.xpos[self._body][0])

    @property
    def tilt(self) -> float:
        """Angle (rad) between the body's vertical axis and the world's."""
        zz = float(self.data.xmat[self._body][8])
        return math.acos(max(-1.0, min(1.0, zz)))

    @property
    def height(self) -> float:
        """Height of the body centre (m)."""
        return float(self.data.xpos[self._body][2])

    @property
    def yaw(self) -> float:
        """Heading of the body (rad) about the vertical; 0 = straight ahead."""
        xmat = self.data.xmat[self._body]
        return math.atan2(float(xmat[3]), float(xmat[0]))

    @property
    def fallen(self) -> bool:
        """True if the body tipped over or dropped."""
        return self.tilt > self.config.fall_tilt or self.height < self.config.fall_height

    # -- motion ------------------------------------------------------------------------
    def _alpha_for(self, positions_mm: np.ndarray) -> np.ndarray:
        return np.arcsin(np.clip(np.asarray(positions_mm) / (1000.0 * self.config.reach), -1.0, 1.0))

    def _run(self, seconds: float) -> None:
        n = max(1, int(round(seconds / self.config.timestep)))
        self._mj.mj_step(self.model, self.data, nstep=n)
        self.physics_steps += n
        self.max_tilt = max(self.max_tilt, self.tilt)
        self.min_height = min(self.min_height, self.height)

    def _move(self, actuators: np.ndarray, target: np.ndarray, seconds: float) -> None:
        """Drive the servos ``actuators`` from their current targets to ``target`` along a
        cosine profile (zero velocity at both ends), over ``seconds``."""
        ctrl = self.data.ctrl
        start = ctrl[actuators].copy()
        chunks = max(1, int(round(seconds / self.config.control_period)))
        for k in range(1, chunks + 1):
            ctrl[actuators] = start + (target - start) * (1.0 - math.cos(math.pi * k / chunks)) / 2.0
            self._run(seconds / chunks)

    def reset(self, positions: "np.ndarray | list[float] | None" = None) -> None:
        """Stand the robot upright where it is, all feet down, at ``positions`` (mm) or random ones."""
        half = self.geometry.half_swing
        x = self.rng.uniform(-half, half, N_LEGS) if positions is None else np.asarray(positions, dtype=float)
        if x.shape != (N_LEGS,) or np.any(np.abs(x) > half) or not np.all(np.isfinite(x)):
            raise ValueError(f"positions must be {N_LEGS} finite numbers in [-{half}, {half}]")
        d = self.data
        body = d.qpos[:3].copy()
        d.qpos[:] = 0.0
        d.qpos[0:3] = (body[0], body[1], self.config.stand_height + 0.002)
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)  # upright, facing +x
        alpha = self._alpha_for(x)
        d.qpos[self._alpha_q] = alpha
        d.qvel[:] = 0.0
        d.ctrl[self._alpha_u] = alpha
        d.ctrl[self._beta_u] = -self.config.press
        self._mj.mj_forward(self.model, d)
        self._run(self.config.settle_time)
        self.max_tilt, self.min_height = self.tilt, self.height

    def pose(self, alpha: np.ndarray, lift: np.ndarray) -> None:
        """Put the joints at these angles, the body upright at the origin, without running
        the physics (to draw a measured configuration)."""
        d = self.data
        d.qpos[0:3] = (0.0, 0.0, self.config.stand_height)
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[self._alpha_q] = alpha
        d.qpos[self._beta_q] = lift
        self._mj.mj_forward(self.model, d)

    def plan(self, action: int, positions: "np.ndarray | None" = None,
             in_air: "np.ndarray | None" = None) -> "tuple[list[float], list[bool], float] | None":
        """The kinematic outcome of ``action`` from the measured state, or from ``positions``
        and ``in_air`` already measured (None: unstable)."""
        positions = self.positions if positions is None else positions
        in_air = self.in_air if in_air is None else in_air
        return transition(positions.tolist(), in_air.tolist(), action, self.geometry)

    def step(self, action: int) -> StepResult:
        """Check, then execute ``action`` as a timed motion; report what was measured."""
        lift = np.array(leg_mask(action))
        self.max_tilt, self.min_height = self.tilt, self.height
        positions, in_air = self.positions, self.in_air  # measured once: the check and the motion use the same state
        outcome = self.plan(action, positions, in_air)
        c = self.config
        if outcome is None and self.veto:
            self._run(c.step_time)  # a vetoed command: the robot holds its pose for the step
            return StepResult(advance=0.0, vetoed=True)
        # veto disabled and unstable: the legs move as commanded, whatever happens
        target = np.where(lift, self.geometry.half_swing, positions) if outcome is None else np.asarray(outcome[0])
        start_x = self.body_x
        landing = in_air & ~lift
        self._move(self._beta_u[lift], np.full(int(lift.sum()), LIFT_UP), c.lift_time)  # 1: stepping legs lift
        self._move(self._alpha_u, self._alpha_for(target), c.swing_time)  # 2: swing forward in the air, back on the ground
        self._move(self._beta_u[landing], np.full(int(landing.sum()), -c.press), c.lower_time)  # 3: landing legs lower
        advance = 1000.0 * (self.body_x - start_x)
        if self.fallen:
            extremes = self.max_tilt, self.min_height
            self.reset()
            self.max_tilt, self.min_height = extremes  # the step's, not the new posture's
            return StepResult(advance=advance, vetoed=False, fell=True)
        return StepResult(advance=advance, vetoed=False)
