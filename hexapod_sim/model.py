"""Kinematic model of a Genghis-like six-legged robot with alpha-balance.

Pure Python and numpy, no ROS: the simulator node, the Gymnasium environment
and the experiments all drive this one class. The modelling choices (geometry,
alpha-balance rule, landing rule, stability test) are argued in docs/model.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Leg names, in the order used by every array and by the action bits:
#: bit j of an action (value ``1 << j``) commands leg ``LEGS[j]`` to step.
LEGS: tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
N_LEGS = len(LEGS)
N_ACTIONS = 2**N_LEGS

#: The two tripods: (L1, R2, L3) and (R1, L2, R3), as action bit masks.
TRIPOD_A = (1 << 0) | (1 << 4) | (1 << 2)
TRIPOD_B = (1 << 3) | (1 << 1) | (1 << 5)

#: True for the left legs, in LEGS order.
LEG_LEFT = (True, True, True, False, False, False)
#: Row of each leg along the body: +1 front, 0 middle, -1 rear.
LEG_ROW = (1, 0, -1, 1, 0, -1)
_EPS = 1e-9
#: The legs of each side, in LEGS order (the stability test walks each side's feet).
_LEFT_LEGS = tuple(j for j in range(N_LEGS) if LEG_LEFT[j])
_RIGHT_LEGS = tuple(j for j in range(N_LEGS) if not LEG_LEFT[j])
#: leg_mask of every action, made once: the simulator asks for one at every step.
_LEG_MASKS = tuple(tuple(bool(a >> j & 1) for j in range(N_LEGS)) for a in range(N_ACTIONS))

# What a robot measures of its legs (the robot side of docs/interfaces.md).
#: Swing joint angle (rad) at the advanced limit +X of the kinematic model.
ALPHA_LIMIT = 0.4
#: Lift joint angle (rad) of a leg in the air; 0 on the ground.
LIFT_UP = 0.5
#: Newtons shared by the supporting feet of the kinematic robot.
BODY_WEIGHT = 10.0
#: A foot carrying at least this vertical force (N) is on the ground.
CONTACT_THRESHOLD = 0.5
#: The model's length unit per metre of odometry: 1 unit = 1 mm (advances and rewards are in units).
UNITS_PER_METRE = 1000.0


@dataclass(frozen=True)
class Geometry:
    """Dimensions of the robot, all in the reward's distance unit."""

    half_swing: float = 25.0
    """X: a leg's horizontal position lies in [-X, +X]; a full swing 2X = 50."""
    leg_pitch: float = 70.0
    """Distance along the body between the front (rear) and middle mounting
    points. Must exceed 2X so that every tripod is stable in every posture."""
    foot_lateral: float = 40.0
    """Lateral distance of every foot from the body's centre line."""
    stability_margin: float = 0.0
    """How far (along the body axis, at the centre line) the centre of mass must lie
    inside the support polygon. 0 for the kinematic model (strictly inside); a
    physical robot needs a margin against dynamics and foot placement errors."""

    def __post_init__(self) -> None:
        if not (self.half_swing > 0 and self.foot_lateral > 0):
            raise ValueError("half_swing and foot_lateral must be positive")
        if self.stability_margin < 0:
            raise ValueError("stability_margin must be >= 0")
        if not self.leg_pitch > 2 * self.half_swing:
            raise ValueError(
                f"leg_pitch ({self.leg_pitch}) must exceed the full swing "
                f"2*half_swing ({2 * self.half_swing}) or some tripods are unstable"
            )


def leg_mask(action: int) -> tuple[bool, ...]:
    """The per-leg step commands encoded in ``action`` (True = step)."""
    if not 0 <= action < N_ACTIONS:
        raise ValueError(f"action must be in [0, {N_ACTIONS}), got {action!r}")
    return _LEG_MASKS[action]


def action_from_legs(stepping: "list[str] | tuple[str, ...] | set[str]") -> int:
    """The action whose stepping legs are the named ones (others descend)."""
    unknown = set(stepping) - set(LEGS)
    if unknown:
        raise ValueError(f"unknown leg names: {sorted(unknown)}; legs are {LEGS}")
    return sum(1 << LEGS.index(name) for name in stepping)


def describe_action(action: int) -> str:
    """Human-readable action, e.g. ``'step (L1,L3,R2)'`` or ``'all descend'``."""
    legs = [name for name, up in zip(LEGS, leg_mask(action)) if up]
    return f"step ({','.join(sorted(legs))})" if legs else "all descend"


def is_statically_stable(
    support: "tuple[bool, ...] | list[bool] | np.ndarray",
    positions: "tuple[float, ...] | list[float] | np.ndarray",
    geometry: Geometry = Geometry(),
) -> bool:
    """True if the centre of mass lies strictly inside the support polygon.

    The centre of mass is at the body centre (0, 0). Every foot stands at
    ``(row * leg_pitch + position, +-foot_lateral)``, so the support polygon is
    the convex hull of points on the two lines y = +W and y = -W. Its section at
    y = 0 is the interval [(l_min + r_min) / 2, (l_max + r_max) / 2], where l and
    r are the foot abscissae on each side, and the hull has an interior only if
    both sides carry a foot. Hence the closed form below (docs/model.md).
    """
    pitch = geometry.leg_pitch
    left = [LEG_ROW[j] * pitch + positions[j] for j in _LEFT_LEGS if support[j]]  # foot abscissae
    right = [LEG_ROW[j] * pitch + positions[j] for j in _RIGHT_LEGS if support[j]]
    if not left or not right:
        return False
    margin = 2.0 * geometry.stability_margin + _EPS  # the section's ends are half these sums
    return min(left) + min(right) < -margin and max(left) + max(right) > margin


def transition(
    positions: "list[float] | tuple[float, ...]",
    in_air: "list[bool] | tuple[bool, ...]",
    action: int,
    geometry: Geometry = Geometry(),
) -> "tuple[list[float], list[bool], float] | None":
    """The robot's motion for one command: (new positions, new in-air flags, advance),
    or None if the command fails the stability check. A pure function.

    Stepping legs end in the air at +X. Supporting legs (on the ground and told
    to descend) move back together by d, the alpha-balance amount that makes
    the six positions sum to zero, clipped to their joint limits; the body
    advances by d. A leg in the air told to descend lands at the end of the
    step, where it is. Stability is checked on the supporting feet at the start
    of the motion and on all feet on the ground at its end; since the support
    moves rigidly, the centre of mass stays inside it in between as well.
    """
    lift = leg_mask(action)
    half = geometry.half_swing
    x, air = positions, in_air
    support = [not up and not step for up, step in zip(air, lift)]
    if not is_statically_stable(support, x, geometry):
        return None
    supporting = [xj for xj, s in zip(x, support) if s]
    # Alpha-balance: one common backward move d of the supporting legs makes
    # the six positions sum to zero, within the supporting legs' limits.
    # (The others end where they are, stepping legs at +X; summed in leg order.)
    balance = sum([half if step else xj for xj, step, s in zip(x, lift, support) if not s]) + sum(supporting)
    d = balance / len(supporting)
    d = min(max(d, max(supporting) - half), min(supporting) + half)
    new_x = [xj - d if s else half if step else xj for xj, step, s in zip(x, lift, support)]
    new_air = list(lift)
    if not is_statically_stable([not up for up in new_air], new_x, geometry):
        return None
    return new_x, new_air, d


@dataclass(frozen=True)
class StepResult:
    """What the robot reports after a command: all a real robot can measure."""

    advance: float
    """Distance the body moved forward (0 when vetoed)."""
    vetoed: bool
    """True if the command failed the stability check and was not executed."""
    fell: bool = False
    """True if the body tipped over or dropped (never for the kinematic model)."""


def kinematic_measurement(positions: np.ndarray, in_air: np.ndarray,
                          geometry: Geometry = Geometry()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(swing angles, lift angles, foot forces) that the kinematic robot reports for its state:
    angles proportional to the positions, the weight shared by the feet on the ground."""
    positions, in_air = np.asarray(positions, dtype=float), np.asarray(in_air, dtype=bool)
    alpha = positions / geometry.half_swing * ALPHA_LIMIT
    lift = np.where(in_air, LIFT_UP, 0.0)
    on_ground = ~in_air
    force = np.where(on_ground, BODY_WEIGHT / max(1, int(on_ground.sum())), 0.0)
    return alpha, lift, force


class HexapodModel:
    """Six-legged robot with two degrees of freedom per leg and alpha-balance.

    ## Description
    Legs L1 L2 L3 (left, front to rear) and R1 R2 R3 (right). Each leg is
    either on the ground or in the air (vertical degree of freedom) and has a
    horizontal advance position in [-X, +X] around its neutral point (X = 25).
    A leg in the air is always at +X (it got there by stepping).

    ## Actions
    An integer in [0, 64): bit j set means leg ``LEGS[j]`` *steps* (leaves the
    ground and moves to +X), bit clear means it *descends* (stays on, or comes
    back to, the ground). A leg that starts the control step in the air and is
    told to descend touches down at the end of the step: it neither supports
    nor propels during it.

    ## Dynamics (alpha-balance)
    Supporting legs (on the ground and told to descend) all move backward by
    the same amount d so that, after the step, the six positions sum to zero;
    d is limited by the supporting legs' joint limits. The body advances by d.

    ## Stability
    The command is executed only if the centre of mass lies strictly inside
    the support polygon at the start of the motion (supporting feet) and at its
    end (supporting plus landing feet). Otherwise it is vetoed: nothing moves,
    and ``StepResult.vetoed`` is True. The robot never falls.

    ## Starting state
    All legs on the ground, each at an independent uniform random position in
    [-X, +X] drawn from the ``rng`` passed in (always stable, see docs/model.md).

    Args:
        rng: source of every random draw (initial postures).
        geometry: robot dimensions.
    """

    def __init__(self, rng: np.random.Generator, geometry: Geometry = Geometry()) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self.rng = rng
        self.geometry = geometry
        self._x: list[float] = [0.0] * N_LEGS
        self._air: list[bool] = [False] * N_LEGS
        self.reset()

    # -- state -----------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """Horizontal advance position of each leg (copy), in LEGS order."""
        return np.array(self._x)

    @property
    def in_air(self) -> np.ndarray:
        """True for each leg that is in the air (copy), in LEGS order."""
        return np.array(self._air)

    def reset(self, positions: "np.ndarray | list[float] | None" = None) -> None:
        """All legs on the ground, at ``positions`` or at random ones."""
        half = self.geometry.half_swing
        if positions is None:
            self._x = [float(v) for v in self.rng.uniform(-half, half, N_LEGS)]
        else:
            values = np.asarray(positions, dtype=float)
            if values.shape != (N_LEGS,) or not np.all(np.isfinite(values)):
                raise ValueError(f"positions must be {N_LEGS} finite numbers, got {positions!r}")
            if np.any(np.abs(values) > half):
                raise ValueError(f"positions must lie in [-{half}, {half}], got {values.tolist()}")
            self._x = [float(v) for v in values]
        self._air = [False] * N_LEGS

    def set_state(self, positions: "np.ndarray | list[float]", in_air: "np.ndarray | list[bool]") -> None:
        """Put the robot in an arbitrary state; refuses unreachable or unstable ones."""
        self.reset(positions)
        air = [bool(v) for v in in_air]
        if len(air) != N_LEGS:
            raise ValueError(f"in_air must have {N_LEGS} entries")
        if any(up and x != self.geometry.half_swing for up, x in zip(air, self._x)):
            raise ValueError("a leg in the air must be at the advanced limit +X")
        if not is_statically_stable([not up for up in air], self._x, self.geometry):
            raise ValueError("the legs on the ground do not support the body")
        self._air = air

    def measure(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(swing angles, lift angles, foot forces) as the robot's sensors report them."""
        return kinematic_measurement(self.positions, self.in_air, self.geometry)

    # -- dynamics --------------------------------------------------------
    def plan(self, action: int) -> "tuple[list[float], list[bool], float] | None":
        """Outcome of ``action`` from the current state, without executing it (see :func:`transition`)."""
        return transition(self._x, self._air, action, self.geometry)

    def step(self, action: int) -> StepResult:
        """Execute ``action`` if it is stable; see the class docstring."""
        outcome = self.plan(action)
        if outcome is None:
            return StepResult(advance=0.0, vetoed=True)
        self._x, self._air, advance = outcome
        return StepResult(advance=advance, vetoed=False)
