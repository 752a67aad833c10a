"""``hexapod_mujoco`` node: the MuJoCo physics hexapod behind the robot side of the contract.

The same topics, types, QoS, stamps and veto semantics as ``hexapod_sim``
(docs/interfaces.md); only the robot differs: each command is executed as a
timed motion in physics (hexapod_sim.mujoco_model), and what is published is
what the robot measures (joint angles, foot contact forces, the body's pose).
Falls, should one ever happen, are reported as an ERROR status
``hexapod: fall`` on /diagnostics and end the episode.

Modes: lockstep (physics advanced per command, as fast as possible,
deterministic per seed) and realtime (one control step per step_time of
physics, paced to the wall clock like hardware).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from typing import Any

from hexapod_sim.mujoco_model import MujocoHexapod, PhysicsConfig
from hexapod_sim.sim_node import HexapodSimNode
from pv_gait.ros.node_support import Param, run_node

_DEFAULTS = PhysicsConfig()


class HexapodMujocoNode(HexapodSimNode):
    """Physics hexapod node."""

    NODE_NAME = "hexapod_mujoco"
    #: realtime: physics time = wall time
    DEFAULT_RATE = 1.0 / _DEFAULTS.step_time

    #: The physics parameters (declared with the others, before the robot is made).
    PHYSICS_PARAMETERS = (
        Param("friction", _DEFAULTS.friction, "Foot-floor sliding friction coefficient.", 0.1, 5.0),
        Param("stability_margin", _DEFAULTS.stability_margin,
              "Margin (mm) by which the centre of mass must lie inside the support polygon.", 0.0, 50.0),
        Param("swing_time", _DEFAULTS.swing_time, "Seconds of physics of the swing phase.", 0.05, 5.0),
        Param("veto", True, "Run the stability check before every command (disable only in tests)."),
    )

    @classmethod
    def parameters(cls) -> tuple[Param, ...]:
        """Those of hexapod_sim, plus the physics ones."""
        return super().parameters() + cls.PHYSICS_PARAMETERS

    def make_robot(self, rng: Any) -> MujocoHexapod:
        values = {p.name: self.get_parameter(p.name).value for p in self.PHYSICS_PARAMETERS}
        config = replace(_DEFAULTS, friction=values["friction"], stability_margin=values["stability_margin"],
                         swing_time=values["swing_time"])
        return MujocoHexapod(rng, config, veto=values["veto"])


def main(args: "list[str] | None" = None) -> int:
    """Console script ``hexapod_mujoco``."""
    return run_node(HexapodMujocoNode, args)


if __name__ == "__main__":
    sys.exit(main())
