"""What a report records about where its numbers were made: CPU, vector extensions, source tree."""

from __future__ import annotations

import subprocess

from pv_gait.tools.report import cpu_description, software_versions, source_tree


def test_the_cpu_model_and_its_widest_vector_extension_are_read_from_cpuinfo(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Example CPU 9000\nflags\t\t: fpu sse4_2 avx avx2 fma\n\n"
                    "processor\t: 1\nmodel name\t: Example CPU 9000\nflags\t\t: fpu sse4_2 avx avx2 fma\n")
    assert cpu_description(info) == {"cpu": "Example CPU 9000", "cpu_vector": "avx2"}
    info.write_text("model name\t: Wide\nflags\t\t: avx2 avx512f avx512bw\n")
    assert cpu_description(info)["cpu_vector"] == "avx512f"
    assert cpu_description(tmp_path / "missing") == {"cpu": "unknown", "cpu_vector": "unknown"}


def test_the_source_tree_is_named_by_commit_and_said_dirty_when_a_tracked_file_changed(tmp_path):
    assert source_tree(tmp_path) == {"git_commit": "unknown", "git_tree": "unknown"}  # not a repository
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@example.org"]
    subprocess.run([*git, "init", "-q"], check=True)
    (tmp_path / "a.py").write_text("x = 1\n")
    subprocess.run([*git, "add", "a.py"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "one"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    assert source_tree(tmp_path) == {"git_commit": head, "git_tree": "clean"}
    (tmp_path / "untracked.txt").write_text("scratch")  # untracked files do not make the numbers
    assert source_tree(tmp_path)["git_tree"] == "clean"
    (tmp_path / "a.py").write_text("x = 2\n")
    assert source_tree(tmp_path) == {"git_commit": head, "git_tree": "dirty"}


def test_every_report_carries_the_cpu_and_the_tree():
    versions = software_versions()
    assert {"cpu", "cpu_vector", "git_commit", "git_tree"} <= set(versions)
