"""The ``pv-gait`` command line: one module per command over the core and the ROS wing."""
