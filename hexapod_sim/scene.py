"""Where the robot's body, legs and feet are: the geometry a viewer draws.

Pure Python and numpy, no ROS. The robot nodes turn a :class:`Scene` into
``visualization_msgs/MarkerArray`` (pv_gait.ros.contract.markers_msg) and
``pv-gait analyze`` draws it into an animation, both from what the robot
*measures* (swing angles, foot forces, odometry), so a bridge to another robot
gets the same picture. Coordinates are metres in the odometry frame: x forward
(the distance walked), y to the left, z up; the centre of mass is the body
centre, as in the stability test (docs/model.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexapod_sim.model import ALPHA_LIMIT, CONTACT_THRESHOLD, LEG_LEFT, LEG_ROW, N_LEGS, UNITS_PER_METRE, Geometry

#: Height of the body above the floor (m) and of a foot in the air, for drawing only.
BODY_HEIGHT = 0.03
FOOT_LIFT = 0.015


@dataclass(frozen=True)
class Scene:
    """The robot at one step, in metres in the odometry frame."""

    body: np.ndarray
    """(x, y, z) of the body centre; the centre of mass projects to (x, y, 0)."""
    hips: np.ndarray
    """(6, 3) mounting point of each leg on the body, in LEGS order."""
    feet: np.ndarray
    """(6, 3) foot positions; z = 0 on the floor, FOOT_LIFT in the air."""
    on_ground: np.ndarray
    """(6,) True for a supporting foot (foot force >= CONTACT_THRESHOLD)."""
    support: np.ndarray
    """(k, 2) vertices of the support polygon (convex hull of the supporting feet on the
    floor), counter-clockwise; k < 3 when the support has no interior."""

    @property
    def com_inside(self) -> bool:
        """True if the centre of mass lies strictly inside the support polygon."""
        return point_in_polygon(self.body[:2], self.support)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2-D points, counter-clockwise (Andrew's monotone chain);
    collinear points on an edge are left out, so every vertex is one of the points."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float).reshape(-1, 2)})
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def point_in_polygon(point: np.ndarray, polygon: np.ndarray, eps: float = 1e-12) -> bool:
    """True if ``point`` lies strictly inside the convex, counter-clockwise ``polygon``."""
    poly = np.asarray(polygon, dtype=float)
    if len(poly) < 3:
        return False
    edges = np.roll(poly, -1, axis=0) - poly
    rel = np.asarray(point, dtype=float) - poly
    return bool(np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] > eps))


def scene(alpha: np.ndarray, foot_force: np.ndarray, distance_m: float, geometry: Geometry = Geometry()) -> Scene:
    """The Scene of a measurement: swing angles (rad), foot forces (N) and the odometry (m).

    A swing angle alpha puts the foot alpha / ALPHA_LIMIT x half_swing ahead of its
    neutral position (the kinematic robot's own measurement model, inverted)."""
    alpha, force = np.asarray(alpha, dtype=float), np.asarray(foot_force, dtype=float)
    if alpha.shape != (N_LEGS,) or force.shape != (N_LEGS,):
        raise ValueError(f"need {N_LEGS} swing angles and {N_LEGS} foot forces")
    scale = 1.0 / UNITS_PER_METRE
    row = np.array(LEG_ROW, dtype=float) * geometry.leg_pitch
    side = np.where(LEG_LEFT, 1.0, -1.0)
    on_ground = force >= CONTACT_THRESHOLD
    foot_x = distance_m + (row + alpha / ALPHA_LIMIT * geometry.half_swing) * scale
    foot_y = side * geometry.foot_lateral * scale
    feet = np.column_stack([foot_x, foot_y, np.where(on_ground, 0.0, FOOT_LIFT)])
    hips = np.column_stack([distance_m + row * scale, foot_y / 2, np.full(N_LEGS, BODY_HEIGHT)])
    support = convex_hull(feet[on_ground, :2])
    return Scene(np.array([distance_m, 0.0, BODY_HEIGHT]), hips, feet, on_ground, support)
