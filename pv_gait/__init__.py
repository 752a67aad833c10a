"""pv_gait: learning to walk with partial views (the learning side of the package).

Three wings: ``pv_gait.core`` (ROS-free: task, features, learners, runner,
Gymnasium environment, persistence, the step log), ``pv_gait.ros`` (topic
contract, nodes, bags, the graph run) and ``pv_gait.tools`` (one module per
``pv-gait`` command). Importing this package loads nothing else, so the robot
nodes that import the contract load no learner; ``import pv_gait.core.envs``
registers ``pv_gait/HexapodGait-v0`` with Gymnasium.
"""

__version__ = "0.1.0"
