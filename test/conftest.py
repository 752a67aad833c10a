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


def _remove_stale_fastdds_shm() -> None:
    """Killed Fast DDS processes leave shared-memory segments in /dev/shm; remove those whose
    lock file no live process holds (a segment in use keeps its lock), so stale ports do not
    slow down discovery in later tests."""
    import fcntl
    import glob

    for lock in glob.glob("/dev/shm/fastrtps_*_el"):
        try:
            fd = os.open(lock, os.O_RDWR)
        except OSError:
            continue
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue  # held: in use
        else:
            base = lock[: -len("_el")]
            for path in (base, lock, "/dev/shm/sem." + os.path.basename(base) + "_mutex"):
                try:
                    os.unlink(path)
                except OSError:
                    pass
        finally:
            os.close(fd)


_remove_stale_fastdds_shm()
