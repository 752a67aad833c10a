"""The topic contract between the robot side and the learning side.

Every topic name, message type, QoS profile, message builder and parser of the
pv_gait graph lives here; nodes import them and write no topic string or QoS
literal of their own. docs/interfaces.md is the human-readable version of this
module. Only standard messages from ROS 2 common interfaces are used.

Step attribution: every per-step message carries ``header.stamp`` = step index
x ``STEP_PERIOD`` (0.1 s of sim time from the start of the run), so a
subscriber knows which control step a message belongs to whatever the order,
duplication or delay of arrival. Parsers return that step index.

Parsers validate everything and raise :class:`ContractError` with a message
saying what is wrong; handlers count and report such messages and never act on
them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hexapod_sim.model import (  # noqa: F401  (the measurement constants are part of the contract)
    ALPHA_LIMIT,
    BODY_WEIGHT,
    CONTACT_THRESHOLD,
    LEGS,
    LIFT_UP,
    N_LEGS,
    UNITS_PER_METRE,
    Geometry,
    kinematic_measurement,
)

# -- names and types -------------------------------------------------------------

JOINT_STATES = "/hexapod/joint_states"  # robot -> : sensor_msgs/JointState
ODOMETRY = "/hexapod/odom"  # robot -> : nav_msgs/Odometry
STABILITY = "/hexapod/stability"  # robot -> : diagnostic_msgs/DiagnosticArray
LEG_COMMANDS = "/hexapod/leg_commands"  # learner -> robot : sensor_msgs/JointState
FEATURES = "/hexapod/features"  # feature detector -> learner : sensor_msgs/JointState
CLOCK = "/clock"  # robot (lockstep) -> : rosgraph_msgs/Clock
DIAGNOSTICS = "/diagnostics"  # every node -> : diagnostic_msgs/DiagnosticArray (input problems)
MARKERS = "/hexapod/markers"  # robot -> viewers : visualization_msgs/MarkerArray (at marker_rate, odom frame)
POSE = "/hexapod/pose"  # robot -> viewers : geometry_msgs/PoseStamped (the body, with the markers)

#: Every topic of the contract with its message type (used by recorder and replay).
TOPIC_TYPES: dict[str, type] = {
    JOINT_STATES: JointState,
    ODOMETRY: Odometry,
    STABILITY: DiagnosticArray,
    LEG_COMMANDS: JointState,
    FEATURES: JointState,
    CLOCK: Clock,
    DIAGNOSTICS: DiagnosticArray,
    MARKERS: MarkerArray,
    POSE: PoseStamped,
}

# -- QoS -------------------------------------------------------------------------

#: Per-step topics: reliable (a lost message would stall lockstep), offered transient local
#: with a history of 1000: a subscriber outside the loop (recorder, watcher) that matches
#: late -- a recorder restarted in the middle of a run -- is handed the last 1000 messages,
#: so a restart of up to 1000 steps loses nothing, and one that falls behind by up to 1000
#: messages loses none. The nodes of the loop read them volatile (see reader_qos): a
#: restarted node acts on the current step only and never receives old ones.
STEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: /clock: reliable, depth 1; compatible with rclpy's best-effort time source.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: Markers and pose: for viewers, at a wall-clock rate off the lockstep path. Reliable
#: (RViz's and Foxglove's default readers are reliable), depth 10: a slow viewer skips frames.
VIEW_QOS = DIAGNOSTICS_QOS

#: Commands: the same. The learner is started last (in lockstep nothing moves without it),
#: so a watcher or the recorder may discover its writer only after the first commands are
#: out -- on a loaded machine that took 230 steps once; the transient-local history hands
#: them over. The robot reads them volatile, so a restarted robot never receives old commands.
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Reader history of subscribers that watch a whole run (bringup's watcher, the
#: recorder, the fault campaign, soaks), asked for so that a watcher that falls behind on a
#: loaded machine loses nothing (DDS keeps receiving while Python is busy). Fast DDS keeps
#: fewer: some 5,000 samples per reader (measured, docs/reliability.md), about 20 s of lockstep.
MONITOR_DEPTH = 100_000

#: The QoS each topic is offered with (publishers).
TOPIC_QOS: dict[str, QoSProfile] = {name: STEP_QOS for name in TOPIC_TYPES}
TOPIC_QOS[LEG_COMMANDS] = COMMAND_QOS
TOPIC_QOS[CLOCK] = CLOCK_QOS
TOPIC_QOS[DIAGNOSTICS] = DIAGNOSTICS_QOS
TOPIC_QOS[MARKERS] = VIEW_QOS
TOPIC_QOS[POSE] = VIEW_QOS


def reader_qos(topic: str, monitor: bool = False) -> QoSProfile:
    """The QoS a subscriber of ``topic`` requests: the offered reliability, volatile
    for the nodes of the loop (they act on the current step only), and for a
    ``monitor`` the deep history of MONITOR_DEPTH and the offered durability, so that
    it also receives what was published before it matched."""
    offered = TOPIC_QOS[topic]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=MONITOR_DEPTH if monitor else offered.depth,
                      reliability=offered.reliability,
                      durability=offered.durability if monitor else DurabilityPolicy.VOLATILE)


# -- units -------------------------------------------------------------------------

STEP_PERIOD_NS = 100_000_000
"""Sim time of one control step: 0.1 s."""
ALPHA_JOINTS = tuple(f"{leg}_alpha" for leg in LEGS)
LIFT_JOINTS = tuple(f"{leg}_beta" for leg in LEGS)
JOINTS = ALPHA_JOINTS + LIFT_JOINTS


#: What can be wrong with a message, one word each: the categories under which nodes count
#: and report rejected inputs (/diagnostics), so that the report has a fixed size however
#: many different bad values arrive.
REJECTION_CATEGORIES = ("stamp", "not finite", "names", "lengths", "out of range", "values", "layout",
                        "stability format", "foreign run")


class ContractError(ValueError):
    """A message that does not satisfy the contract; ``category`` is one of REJECTION_CATEGORIES."""

    def __init__(self, message: str, category: str = "values") -> None:
        super().__init__(message)
        if category not in REJECTION_CATEGORIES:
            raise ValueError(f"unknown rejection category {category!r}")
        self.category = category


# -- step stamps ---------------------------------------------------------------------

def step_stamp(step: int) -> Time:
    """header.stamp of control step ``step``."""
    stamp = Time()
    _stamp(stamp, step)
    return stamp


def _stamp(stamp: Time, step: int) -> None:
    """Set an existing header.stamp to control step ``step`` (a reused message)."""
    if step < 0:
        raise ContractError(f"step must be >= 0, got {step}", "stamp")
    ns = step * STEP_PERIOD_NS
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


def stamp_step(stamp: Time) -> int:
    """Control step of a header.stamp; ContractError if it is not on the step grid."""
    ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    if stamp.sec < 0 or ns % STEP_PERIOD_NS:
        raise ContractError(f"stamp {stamp.sec}.{stamp.nanosec:09d} is not a multiple of the step period",
                            "stamp")
    return ns // STEP_PERIOD_NS


def clock_msg(step: int, out: "Clock | None" = None) -> Clock:
    """/clock message of step ``step`` (``out``: as for joint_states_msg)."""
    msg = out if out is not None else Clock()
    _stamp(msg.clock, step)
    return msg


def _finite(values: "list[float] | np.ndarray", what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if not np.isfinite(arr).all():
        raise ContractError(f"{what} contains NaN or infinity", "not finite")
    return arr


def _by_name(msg: JointState, names: tuple[str, ...], what: str) -> np.ndarray:
    """Positions of ``msg`` reordered to ``names``; every name exactly once."""
    got = list(msg.name)
    if got == list(names):  # the usual case, the contract's own order: nothing to reorder
        if len(msg.position) != len(got):
            raise ContractError(f"{what}: {len(got)} names but {len(msg.position)} positions", "lengths")
        return _finite(msg.position, f"{what} positions")
    if len(got) != len(set(got)):
        raise ContractError(f"{what}: duplicate names", "names")
    if set(got) != set(names):
        missing, unknown = sorted(set(names) - set(got)), sorted(set(got) - set(names))
        raise ContractError(f"{what}: missing names {missing}, unknown names {unknown}", "names")
    if len(msg.position) != len(got):
        raise ContractError(f"{what}: {len(got)} names but {len(msg.position)} positions", "lengths")
    pos = _finite(msg.position, f"{what} positions")
    order = [got.index(n) for n in names]
    return pos[order]


# -- robot side: leg states ------------------------------------------------------------

@dataclass(frozen=True)
class LegStates:
    """What the robot measures of its legs at one step."""

    step: int
    alpha: np.ndarray  # swing angle per leg (rad), + = foot forward
    lift: np.ndarray  # lift angle per leg (rad)
    foot_force: np.ndarray  # vertical foot force per leg (N)

    @property
    def in_air(self) -> np.ndarray:
        """True for each foot that carries less than CONTACT_THRESHOLD."""
        return self.foot_force < CONTACT_THRESHOLD


def _joint_state(out: "JointState | None", step: int, frame_id: str, names: tuple[str, ...]) -> JointState:
    """``out`` (or a new JointState naming ``names``) with frame ``frame_id`` and the stamp of
    ``step``: the part every JointState builder of the contract shares; the caller fills in
    the values."""
    msg = out
    if msg is None:
        msg = JointState()
        msg.name = list(names)
    msg.header.frame_id = frame_id
    _stamp(msg.header.stamp, step)
    return msg


def joint_states_msg(step: int, alpha: np.ndarray, lift: np.ndarray, foot_force: np.ndarray,
                     out: "JointState | None" = None) -> JointState:
    """JointState of the 12 joints: positions (rad), effort of the lift joints = foot force (N).

    ``out``: a message made by this function before, filled in again (a publisher's own
    message: publish copies it, so the next step may reuse it; saves the construction)."""
    msg = _joint_state(out, step, "base_link", JOINTS)
    msg.position = np.concatenate([alpha, lift]).astype(float).tolist()
    msg.effort = [0.0] * N_LEGS + np.asarray(foot_force, dtype=float).tolist()
    return msg


def parse_joint_states(msg: JointState) -> LegStates:
    """LegStates from a JointState; ContractError if names, lengths or values are off."""
    pos = _by_name(msg, JOINTS, "joint_states")
    if len(msg.effort) != len(msg.name):
        raise ContractError(f"joint_states: {len(msg.name)} names but {len(msg.effort)} efforts", "lengths")
    effort = _finite(msg.effort, "joint_states efforts")
    got = list(msg.name)
    if got != list(JOINTS):
        effort = effort[[got.index(n) for n in JOINTS]]
    alpha, lift, force = pos[:N_LEGS], pos[N_LEGS:], effort[N_LEGS:]
    if (np.abs(alpha) > ALPHA_LIMIT * 1.5).any():
        raise ContractError(f"joint_states: swing angle out of range (|alpha| <= {1.5 * ALPHA_LIMIT} rad): "
                            f"{alpha.tolist()}", "out of range")
    if (force < 0).any():
        raise ContractError("joint_states: negative foot force", "out of range")
    return LegStates(stamp_step(msg.header.stamp), alpha, lift, force)


def model_joint_states(step: int, positions: np.ndarray, in_air: np.ndarray, geometry: Geometry = Geometry()) -> JointState:
    """What the kinematic robot publishes for its state (hexapod_sim.model.kinematic_measurement)."""
    return joint_states_msg(step, *kinematic_measurement(positions, in_air, geometry))


# -- robot side: odometry and stability ---------------------------------------------------

def odometry_msg(step: int, distance_m: float, out: "Odometry | None" = None) -> Odometry:
    """Body pose: x = distance walked (m) in the odom frame (``out``: as for joint_states_msg)."""
    msg = out
    if msg is None:
        msg = Odometry()
        msg.header.frame_id = "odom"
        msg.child_frame_id = "base_link"
        msg.pose.pose.orientation.w = 1.0
    _stamp(msg.header.stamp, step)
    msg.pose.pose.position.x = float(distance_m)
    return msg


def parse_odometry(msg: Odometry) -> tuple[int, float]:
    """(step, distance walked in m)."""
    x = msg.pose.pose.position.x
    if not math.isfinite(x):
        raise ContractError("odometry: position is NaN or infinite", "not finite")
    return stamp_step(msg.header.stamp), float(x)


STABILITY_NAME = "hexapod: stability"


@dataclass(frozen=True)
class Stability:
    """The robot's report at a step on the command that led to it."""

    step: int
    vetoed: bool  # the command for step - 1 failed the stability check and was not executed
    episode_start: bool  # the robot was put in a new posture: no transition into this step
    run: str = ""  # the robot's run id ("" from a bridge that sends none)
    level: int = 0  # the status level: OK (0) for a stable step, WARN (1) for a veto


def new_run_id() -> str:
    """A run id for a robot that starts a run: the start time in ns, hex (not a random draw:
    the run's randomness all comes from its seeded streams)."""
    return f"{time.time_ns():x}"


def started_later(run: str, than: str) -> bool:
    """True unless ``run`` is a run id of new_run_id that started before ``than`` (one of them
    too): a replay of an older run never qualifies, a robot that started afresh does; ids of
    another form (a bridge's own) always qualify."""
    try:
        return int(run, 16) > int(than, 16)
    except ValueError:
        return True


def run_verdict(followed: "str | None", run: str, silent_s: float, timeout_s: float) -> str:
    """What a node following the robot run ``followed`` makes of a report of run ``run``:
    "ours" (the run followed, or none followed yet), "switch" (the run followed has been
    silent for ``timeout_s`` and ``run`` started later: a robot started afresh) or "foreign"
    (a replay, a second robot: ignored). The learner, the feature detector and the bringup
    watcher all decide with it."""
    if followed is None or run == followed:
        return "ours"
    return "switch" if silent_s >= timeout_s and started_later(run, followed) else "foreign"


def stability_msg(step: int, vetoed: bool, episode_start: bool = False,
                  out: "DiagnosticArray | None" = None, run: str = "") -> DiagnosticArray:
    """DiagnosticArray with one status: OK when stable, WARN when the command was vetoed;
    values step, vetoed, episode_start and, if given, run (the robot's run id, by which the
    learning side tells its robot's steps from those of a replay or a second robot).
    ``out``: as for joint_states_msg."""
    msg = out
    if msg is None:
        status = DiagnosticStatus(name=STABILITY_NAME, hardware_id="hexapod")
        status.values = [KeyValue(key="step"), KeyValue(key="vetoed"), KeyValue(key="episode_start")]
        if run:
            status.values.append(KeyValue(key="run"))
        msg = DiagnosticArray()
        msg.status = [status]
    status = msg.status[0]
    status.level = DiagnosticStatus.WARN if vetoed else DiagnosticStatus.OK
    status.message = "command vetoed: support unstable, not executed" if vetoed else "stable"
    for kv, value in zip(status.values, (str(step), "true" if vetoed else "false", "true" if episode_start else "false",
                                         run)):
        kv.value = value
    _stamp(msg.header.stamp, step)
    return msg


def parse_stability(msg: DiagnosticArray) -> Stability:
    """Stability from a DiagnosticArray with the stability status."""
    statuses = [s for s in msg.status if s.name == STABILITY_NAME]
    if len(statuses) != 1:
        raise ContractError(f"stability: expected one status named {STABILITY_NAME!r}, got {len(statuses)}",
                            "stability format")
    values = {kv.key: kv.value for kv in statuses[0].values}
    step = stamp_step(msg.header.stamp)
    flags = {}
    for key in ("vetoed", "episode_start"):
        if values.get(key) not in ("true", "false"):
            raise ContractError(f"stability: value {key!r} must be 'true' or 'false', got {values.get(key)!r}",
                                "stability format")
        flags[key] = values[key] == "true"
    if values.get("step") != str(step):
        raise ContractError(f"stability: value 'step' {values.get('step')!r} disagrees with the stamp (step {step})",
                            "stability format")
    return Stability(step, flags["vetoed"], flags["episode_start"], values.get("run", ""), int.from_bytes(
        statuses[0].level, "little") if isinstance(statuses[0].level, bytes) else int(statuses[0].level))


FALL_NAME = "hexapod: fall"


def fall_msg(step: int, action: int) -> DiagnosticArray:
    """/diagnostics ERROR: the body tipped over or dropped after the command of ``step``."""
    status = DiagnosticStatus(name=FALL_NAME, hardware_id="hexapod", level=DiagnosticStatus.ERROR,
                              message="the robot fell; set upright in a new posture")
    status.values = [KeyValue(key="step", value=str(step)), KeyValue(key="command", value=str(action))]
    msg = DiagnosticArray()
    msg.header.stamp = step_stamp(step)
    msg.status = [status]
    return msg


# -- learning side: commands and features ------------------------------------------------

_LEG_BITS = 1 << np.arange(N_LEGS)


#: Distance (m) no walking robot covers in one 0.1 s step: odometry beyond it is implausible
#: (millimetres sent as metres, a reset odometry), and the learner says so.
MAX_STEP_DISTANCE_M = 0.5

#: header.frame_id of a command that names the robot run it answers: "run:<id>".
RUN_PREFIX = "run:"


def command_msg(step: int, action: int, out: "JointState | None" = None, run: str = "") -> JointState:
    """Per-leg commands answering the observation of ``step``: position 1 = step, 0 = descend.
    ``run``: the run id of the robot's reports answered, carried as header.frame_id
    ``run:<id>`` so that a robot executes no command meant for another run (a replay, a
    second robot); without it frame_id is "base_link". ``out``: as for joint_states_msg."""
    msg = _joint_state(out, step, RUN_PREFIX + run if run else "base_link", LEGS)
    msg.position = [float(action >> j & 1) for j in range(N_LEGS)]
    return msg


def command_run(msg: JointState) -> str:
    """The run id a command answers ("" if it names none)."""
    frame = msg.header.frame_id
    return frame[len(RUN_PREFIX):] if frame.startswith(RUN_PREFIX) else ""


def parse_command(msg: JointState) -> tuple[int, int]:
    """(step, action) of a command; ContractError unless every leg gets exactly 0 or 1."""
    pos = _by_name(msg, LEGS, "leg_commands")
    step = pos == 1.0
    if not (step | (pos == 0.0)).all():
        raise ContractError(f"leg_commands: every position must be 0 (descend) or 1 (step), got {pos.tolist()}",
                            "values")
    return stamp_step(msg.header.stamp), int(step @ _LEG_BITS)


def features_msg(step: int, names: tuple[str, ...], values: np.ndarray, out: "JointState | None" = None) -> JointState:
    """The binary feature vector of ``step``, self-describing: name = feature names, position = 0/1
    (``out``: a message of the same ``names`` made by this function, as for joint_states_msg)."""
    msg = _joint_state(out, step, "features", names)
    msg.position = np.asarray(values, dtype=float).tolist()
    return msg


def parse_features(msg: JointState, names: tuple[str, ...]) -> tuple[int, np.ndarray]:
    """(step, bool vector in the order of ``names``); ContractError if the layout differs."""
    if tuple(msg.name) != tuple(names):
        first = next((k for k, (a, b) in enumerate(zip(msg.name, names)) if a != b), min(len(msg.name), len(names)))
        raise ContractError(f"features: layout does not match the learner's {len(names)} features "
                            f"(got {len(msg.name)} names, first difference at {first})", "layout")
    pos = _finite(msg.position, "features")
    if len(pos) != len(names) or not np.all((pos == 0.0) | (pos == 1.0)):
        raise ContractError("features: values must be 0 or 1, one per name", "values")
    return stamp_step(msg.header.stamp), pos == 1.0


# -- robot side: what a viewer shows -------------------------------------------------------

#: Marker namespaces of /hexapod/markers; each keeps its ids, so a viewer updates them in place.
MARKER_NAMESPACES = ("body", "legs", "feet", "support", "com", "veto")
_STANCE, _SWING = ColorRGBA(r=0.1, g=0.6, b=0.2, a=1.0), ColorRGBA(r=1.0, g=0.55, b=0.0, a=1.0)
_BODY, _SUPPORT = ColorRGBA(r=0.4, g=0.4, b=0.45, a=0.8), ColorRGBA(r=0.1, g=0.3, b=0.9, a=1.0)
_INSIDE, _OUTSIDE = ColorRGBA(r=0.0, g=0.8, b=0.0, a=1.0), ColorRGBA(r=0.9, g=0.0, b=0.0, a=1.0)


#: Frames the markers can be drawn in: the odometry frame (the robot walks through it) or
#: the body frame (the robot stays put, for viewers without TF to follow it).
MARKER_FRAMES = ("odom", "base_link")


def _marker(step: int, frame: str, ns: str, ident: int, kind: int, scale: tuple[float, float, float],
            color: ColorRGBA) -> Marker:
    m = Marker()
    m.header.stamp = step_stamp(step)
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, ident, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color = color
    m.frame_locked = False
    return m


def _point(xyz: "np.ndarray | tuple[float, float, float]") -> Point:
    return Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def markers_msg(step: int, scene, vetoed: bool, frame: str = "odom") -> MarkerArray:
    """The robot at ``step`` (a hexapod_sim.scene.Scene, in ``frame``) as six markers:
    body (cube), legs (a line list, hip to foot, green in stance and orange in swing,
    per-vertex colours), feet (a sphere list in LEGS order, same colours), support
    polygon (blue closed line on the floor, its vertices = the extreme supporting
    feet), centre of mass (sphere on the floor, green inside the support, red
    outside) and, if the command for step - 1 was vetoed, a red text (else DELETE)."""
    body = _marker(step, frame, "body", 0, Marker.CUBE, (0.17, 0.04, 0.015), _BODY)
    body.pose.position = _point(scene.body)
    colors = [_STANCE if on else _SWING for on in scene.on_ground]
    legs = _marker(step, frame, "legs", 0, Marker.LINE_LIST, (0.004, 0.0, 0.0), _STANCE)
    legs.points = [_point(p) for hip, foot in zip(scene.hips, scene.feet) for p in (hip, foot)]
    legs.colors = [c for c in colors for _ in (0, 1)]
    feet = _marker(step, frame, "feet", 0, Marker.SPHERE_LIST, (0.01, 0.01, 0.01), _STANCE)
    feet.points = [_point(p) for p in scene.feet]
    feet.colors = colors
    support = _marker(step, frame, "support", 0, Marker.LINE_STRIP, (0.003, 0.0, 0.0), _SUPPORT)
    vertices = [(x, y, 0.0) for x, y in scene.support]
    support.points = [_point(v) for v in vertices + vertices[:1]]
    com = _marker(step, frame, "com", 0, Marker.SPHERE, (0.012, 0.012, 0.012),
                  _INSIDE if scene.com_inside else _OUTSIDE)
    com.pose.position = _point((scene.body[0], scene.body[1], 0.0))
    veto = _marker(step, frame, "veto", 0, Marker.TEXT_VIEW_FACING, (0.0, 0.0, 0.03), _OUTSIDE)
    veto.pose.position = _point((scene.body[0], scene.body[1], scene.body[2] + 0.05))
    veto.text = "command vetoed"
    veto.action = Marker.ADD if vetoed else Marker.DELETE
    return MarkerArray(markers=[body, legs, feet, support, com, veto])


def pose_msg(step: int, distance_m: float) -> PoseStamped:
    """The body pose of ``step`` in the odom frame (x = distance walked)."""
    msg = PoseStamped()
    msg.header.stamp = step_stamp(step)
    msg.header.frame_id = "odom"
    msg.pose.position.x = float(distance_m)
    msg.pose.orientation.w = 1.0
    return msg
