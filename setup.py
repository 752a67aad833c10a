"""ament_python package pv_gait: the learning side (pv_gait) and the robot side (hexapod_sim)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "pv_gait"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Learning to walk with partial views: a ROS 2 hexapod gait learner",
    license="Apache-2.0",
    python_requires=">=3.10",
    packages=find_packages(include=["pv_gait", "pv_gait.*", "hexapod_sim", "hexapod_sim.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
    ],
    # Declared once here; package.xml names the same dependencies for rosdep.
    install_requires=[
        "ros-jazzy-rclpy[fastrtps]",  # rclpy and Fast DDS, from PyPI wheels (no system ROS)
        "ros-jazzy-common-interfaces",  # std/sensor/nav/diagnostic/rosgraph messages
        "numpy>=1.26",  # learner state and vectorised updates
        "numba>=0.60",  # the compiled hot path of the pr learner (3x its steps/s; docs/benchmarks.md)
        "mcap>=1.1",  # bag container (rosbag2's storage format)
        "matplotlib>=3.7",  # figures of the experiments and bag analysis
        "tqdm>=4.60",  # progress bars of long runs
        "PyYAML>=6",  # parameter files in config/
        "gymnasium>=1.0",  # the task as a standard RL environment (pv_gait/HexapodGait-v0)
        "mujoco>=3.1",  # the physics hexapod behind the hexapod_mujoco bridge node (CPU, headless)
    ],
    extras_require={
        # colcon: the suite builds the package the way a ROS workspace does;
        # rosbags and mcap-ros2-support: independent readers check the recorded bags;
        # import-linter: the layering contracts of .importlinter (test/test_layout.py).
        "test": ["pytest>=7", "hypothesis>=6", "colcon-common-extensions>=0.3", "rosbags>=0.10",
                 "mcap-ros2-support>=0.5", "import-linter>=2.1",
                 # `pv-gait tune` of the learners that need no torch (pr) is tested in CI.
                 "optuna>=4"],
        # The learners people would pick instead, for `pv-gait compare` only.
        # torch is pinned to the CPU build on disk; setuptools stays below 80
        # because torch pulls in the newest one and colcon-core requires <80.
        # `make mutate`: mutmut runs each mutant of the core against the tests that cover it (fork per
        # mutant, results kept per function); pinned because scripts/mutation_report.py reads its results.
        "mutate": ["mutmut==3.10.0"],
        "peers": ["torch==2.13.0", "stable-baselines3>=2.3", "xcsf>=1.4", "optuna>=4", "setuptools<80"],
    },
    entry_points={
        "console_scripts": [
            "pv-gait = pv_gait.tools.cli:main",
            "hexapod_sim = hexapod_sim.sim_node:main",
            "hexapod_mujoco = hexapod_sim.mujoco_node:main",
            "feature_detector = pv_gait.ros.feature_detector_node:main",
            "learner = pv_gait.ros.learner_node:main",
            "recorder = pv_gait.ros.recorder_node:main",
            "pv_gait_container = pv_gait.ros.container:main",
        ],
    },
)
