"""Robot side of pv_gait: the kinematic and MuJoCo hexapod models (ROS-free) and the two robot nodes
(``hexapod_sim``, ``hexapod_mujoco``), which import only the topic contract and node support."""

from hexapod_sim.model import LEGS, Geometry, HexapodModel, StepResult, is_statically_stable, transition

__all__ = ["LEGS", "Geometry", "HexapodModel", "StepResult", "is_statically_stable", "transition"]
