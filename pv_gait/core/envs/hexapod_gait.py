"""The gait task as a Gymnasium environment, over the one task implementation.

The environment wraps :class:`pv_gait.core.task.GaitTask`; the in-process runner
(and so every experiment and benchmark) drives this environment, so there is
one implementation of the task for Gymnasium users and for pv_gait alike.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hexapod_sim.model import LEG_LEFT, LEG_ROW, LEGS, N_ACTIONS, N_LEGS, describe_action
from pv_gait.core.features import N_LEG_FEATURES, feature_names
from pv_gait.core.learners.base import check_action
from pv_gait.core.seeding import spawn_rngs
from pv_gait.core.task import GaitTask, TaskConfig

#: Foot drawing of the rgb_array render: pixels per distance unit and margins.
_SCALE = 2
_MARGIN = 20
_FOOT = 6


class HexapodGaitEnv(gym.Env):
    """Learning to walk a Genghis-like six-legged robot (Section 4 of the paper).

    ## Description
    A kinematic hexapod with alpha-balance (``hexapod_sim.model.HexapodModel``,
    docs/model.md): each leg is on the ground or in the air and has a horizontal
    position in [-25, 25]. Every control step the agent tells each leg to step
    (lift and swing forward) or to descend; the legs on the ground push the body
    forward. The agent sees the robot only through binary feature detectors.

    ## Action Space
    ``Discrete(64)``. Bit j of the action (value ``1 << j``) makes leg
    ``LEGS[j]`` step, with ``LEGS = (L1, L2, L3, R1, R2, R3)`` (left legs front
    to rear, then right legs); a clear bit makes it descend. The tripod gait
    is 21 (step L1, L3, R2), 0 (all descend), 42 (step L2, R1, R3), 0, ...

    ## Observation Space
    ``MultiBinary(24 + K)``, int8: On_the_air(x), On_the_ground(x), Advanced(x),
    Behind(x) for the six legs in ``LEGS`` order (indices 0-5, 6-11, 12-17,
    18-23), then K irrelevant features ``Random(1..K)``, each 1 with probability
    ``irrelevant_rate`` at every step. Names: ``env.unwrapped.feature_names``.

    ## Rewards
    The distance the body advanced (a full tripod step earns 50), or -50 when
    the command would make the robot unstable: such a command is vetoed and
    nothing moves. The best long-run average is 25 (tripod: 50, 0, 50, 0, ...).

    ## Starting State
    All legs on the ground at independent uniform positions in [-25, 25].

    ## Episode End
    Never terminates (the robot cannot fall). Truncation by ``max_episode_steps``
    (200 when made with ``gymnasium.make``), after which ``reset()`` draws a new
    posture, as the experiments do. The last observation of an episode and the
    first of the next share one draw of the irrelevant features, so that every
    control step draws them once, as the ROS graph does (docs/algorithm.md).

    ## Arguments
    - ``n_irrelevant``: K, irrelevant features appended to the 24 (default 0).
    - ``irrelevant_rate``: probability that an irrelevant feature is 1 (0.5).
    - ``render_mode``: ``None``, ``"ansi"`` (text) or ``"rgb_array"`` (top view).

    ``reset(seed=s)`` splits ``s`` into the robot and feature streams exactly
    as every pv_gait run does (``pv_gait.core.seeding.spawn_rngs``), so the same
    seed gives the same postures and features as the experiments and the nodes.
    ``info`` carries ``vetoed`` (bool) and ``advance`` (float) after each step.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        n_irrelevant: int = 0,
        irrelevant_rate: float = 0.5,
        render_mode: "str | None" = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        # Episodes are cut by max_episode_steps (TimeLimit), not by the task.
        self.task_config = TaskConfig(n_irrelevant=n_irrelevant, irrelevant_rate=irrelevant_rate, reset_every=0)
        self.render_mode = render_mode
        self.observation_space = spaces.MultiBinary(N_LEG_FEATURES + n_irrelevant)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.task: "GaitTask | None" = None
        self._last_action: "int | None" = None
        self._last_reward = 0.0
        self._draw_state: "dict | None" = None  # feature RNG state before the last step's draw

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Name of each observation entry."""
        return feature_names(self.task_config.n_irrelevant)

    def reset(self, *, seed: "int | None" = None, options: "dict[str, Any] | None" = None) -> tuple[np.ndarray, dict]:
        """New random posture. With ``seed`` (or on the first call) the random streams are (re)made."""
        super().reset(seed=seed)
        if seed is not None or self.task is None:
            # Without a seed, Gymnasium's own seeding draws one: still reproducible via np_random.
            base = seed if seed is not None else int(self.np_random.integers(2**63))
            rngs = spawn_rngs(base)
            self.task = GaitTask(rngs["robot"], rngs["features"], self.task_config)
            features = self.task.observe()
        else:
            if self._draw_state is not None:
                # The new posture takes the draw of the state it replaces (see Episode End).
                self.task.detector.rng.bit_generator.state = self._draw_state
            features = self.task.reset()
        self._draw_state = None
        self._last_action, self._last_reward = None, 0.0
        return features.view(np.int8), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Execute one joint command; see the class docstring for the reward."""
        if self.task is None:
            raise RuntimeError("call reset() before step()")
        action = check_action(action, N_ACTIONS)  # (Discrete.contains is 10x slower)
        r, result = self.task.step(action)
        self._last_action, self._last_reward = action, r
        if self.task_config.n_irrelevant:
            self._draw_state = self.task.detector.rng.bit_generator.state
        features = self.task.observe()
        return features.view(np.int8), r, False, False, {"vetoed": result.vetoed, "advance": result.advance}

    # -- rendering ---------------------------------------------------------
    def render(self) -> "str | np.ndarray | None":
        """Text lines (``ansi``) or an RGB top view (``rgb_array``) of the legs."""
        if self.task is None or self.render_mode is None:
            return None
        if self.render_mode == "ansi":
            return self._render_text()
        return self._render_rgb()

    def _render_text(self) -> str:
        robot = self.task.robot  # type: ignore[union-attr]
        head = "start" if self._last_action is None else f"{describe_action(self._last_action)}: reward {self._last_reward:+.1f}"
        lines = [head]
        for row in range(3):
            left, right = row, row + 3
            lines.append(f"{self._leg_text(left, robot)}   {self._leg_text(right, robot)}")
        return "\n".join(lines) + "\n"

    @staticmethod
    def _leg_text(j: int, robot: Any) -> str:
        state = "air   " if robot.in_air[j] else "ground"
        return f"{LEGS[j]} {state} {robot.positions[j]:+6.1f}"

    def _render_rgb(self) -> np.ndarray:
        """Top view, front to the right: body grey, feet on the ground dark, in the air hollow red."""
        robot = self.task.robot  # type: ignore[union-attr]
        g = robot.geometry
        length = 2 * (g.leg_pitch + g.half_swing)
        width = 2 * g.foot_lateral
        h, w = int(width * _SCALE) + 2 * _MARGIN, int(length * _SCALE) + 2 * _MARGIN
        img = np.full((h, w, 3), 255, dtype=np.uint8)

        def pixel(x: float, y: float) -> tuple[int, int]:
            return int(round(h / 2 - y * _SCALE)), int(round(w / 2 + x * _SCALE))

        top, left = pixel(-g.leg_pitch, g.foot_lateral / 2)
        bottom, right = pixel(g.leg_pitch, -g.foot_lateral / 2)
        img[top:bottom, left:right] = (170, 170, 170)
        for j in range(N_LEGS):
            side = 1 if LEG_LEFT[j] else -1
            r, c = pixel(LEG_ROW[j] * g.leg_pitch + robot.positions[j], side * g.foot_lateral)
            patch = img[r - _FOOT : r + _FOOT + 1, c - _FOOT : c + _FOOT + 1]
            if robot.in_air[j]:
                patch[:] = (220, 40, 40)
                patch[2:-2, 2:-2] = 255
            else:
                patch[:] = (30, 30, 30)
        return img
