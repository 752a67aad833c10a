"""Test isolation for the ROS tests: a private ROS domain, localhost-only discovery, a writable log dir.

Set at import, before any test initialises rclpy, and inherited by every node
process a test starts.
"""

import os
import tempfile

# A domain of our own in 0..101, derived from the pid so parallel runs differ.
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", os.path.join(tempfile.gettempdir(), f"pv_gait_test_ros_log_{os.getuid()}"))
