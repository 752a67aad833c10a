"""Robot side of pv_gait: the kinematic hexapod model (ROS-free) and, later, its ROS nodes."""

from hexapod_sim.model import LEGS, Geometry, HexapodModel, StepResult, is_statically_stable, transition

__all__ = ["LEGS", "Geometry", "HexapodModel", "StepResult", "is_statically_stable", "transition"]
