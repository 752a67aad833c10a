"""Offscreen snapshots of the MuJoCo hexapod in a measured configuration (for run analyses).

Needs an offscreen OpenGL: EGL (set by default here) or OSMesa through
MUJOCO_GL. Where none is available, :func:`snapshot` says why instead of
drawing; nothing else depends on rendering.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")  # read by mujoco when it is first imported


def snapshot(alpha: np.ndarray, lift: np.ndarray, path: "str | Path", size: tuple[int, int] = (360, 480)) -> "str | None":
    """Render the robot with these joint angles (at the origin, where the floor is drawn) into
    a PNG. Returns None on success, else why it could not render."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import mujoco

        from hexapod_sim.mujoco_model import MujocoHexapod

        robot = MujocoHexapod(np.random.default_rng(0))
        robot.pose(alpha, lift)
        camera = mujoco.MjvCamera()
        camera.lookat[:] = (0.0, 0.0, 0.04)
        camera.distance, camera.azimuth, camera.elevation = 0.55, 140.0, -25.0
        with mujoco.Renderer(robot.model, *size) as renderer:
            renderer.update_scene(robot.data, camera=camera)
            image = renderer.render()
        plt.imsave(str(path), image)
        return None
    except Exception as exc:  # no GL context, no display, no EGL device ...
        return f"{type(exc).__name__}: {exc}"
