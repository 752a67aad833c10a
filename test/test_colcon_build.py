"""The package builds with colcon into the install layout that `ros2 run pv_gait <exe>` relies on."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros  # DDS traffic or node processes: not in `make test-fast`

ROOT = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).parent / "colcon"
EXECUTABLES = ("hexapod_sim", "feature_detector", "learner", "pv-gait")


@pytest.mark.skipif(not COLCON.exists(), reason="colcon is installed by the test extra (pip install -e '.[test]')")
def test_colcon_build_installs_every_executable_under_lib_pv_gait(tmp_path):
    src = tmp_path / "src" / "pv_gait"
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for name in files:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    build = subprocess.run([str(COLCON), "build", "--base-paths", "src"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    install = tmp_path / "install" / "pv_gait"
    assert (install / "share" / "ament_index" / "resource_index" / "packages" / "pv_gait").exists()
    assert (install / "share" / "pv_gait" / "package.xml").exists()
    assert {p.name for p in (install / "share" / "pv_gait" / "config").glob("*.yaml")} == {"paper.yaml", "irrelevant_features.yaml"}
    env = dict(os.environ, AMENT_PREFIX_PATH=str(install))
    for exe in EXECUTABLES:
        path = install / "lib" / "pv_gait" / exe
        assert path.exists(), f"missing {path}"
        run = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path)
        assert run.returncode == 0, run.stderr
        assert "usage:" in run.stdout
