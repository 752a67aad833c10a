"""The ROS-free core: task, features, reward, seeding, learners, runner, Gymnasium
environment, persistence, parameters, statistics, gait description, inspection and
the step log. Nothing in it imports rclpy, a ROS message or ``pv_gait.tools``."""
