"""Report helpers of the commands: markdown tables and the versions behind the numbers."""

from __future__ import annotations

import platform
import subprocess
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pv_gait import __version__


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]], align: "Sequence[str] | None" = None) -> list[str]:
    """The lines of a markdown table; ``align`` per column: "l" (default) or "r"."""
    align = align or ["l"] * len(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---:" if a == "r" else "---" for a in align) + "|"]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


def software_versions() -> dict[str, str]:
    """Versions of what produced the numbers, and where: the CPU and its vector extensions
    (numpy's and torch's kernels round differently on AVX2 and AVX-512) and the source tree
    (commit, and whether it had uncommitted changes)."""
    import matplotlib

    return {"pv_gait": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "matplotlib": matplotlib.__version__, "machine": platform.machine(), "system": platform.system(),
            **cpu_description(), **source_tree()}


def cpu_description(cpuinfo: "Path" = Path("/proc/cpuinfo")) -> dict[str, str]:
    """The CPU model and the widest vector extensions numpy dispatches to ("unknown" off Linux)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return {"cpu": "unknown", "cpu_vector": "unknown"}
    fields = {key.strip(): value.strip() for key, value in (line.split(":", 1) for line in text.splitlines() if ":" in line)}
    flags = set(fields.get("flags", "").split())
    vector = [name for name in ("avx512f", "avx2", "avx", "sse4_2") if name in flags]
    return {"cpu": fields.get("model name", "unknown"), "cpu_vector": vector[0] if vector else "none"}


def made_on(versions: dict[str, Any]) -> str:
    """One sentence on where numbers were made, from :func:`software_versions` or a record with the
    same keys (records written before they were kept say so)."""
    if "cpu_vector" not in versions:
        return "Made before the CPU's vector extensions and the source tree were recorded."
    commit = versions["git_commit"][:7] if versions["git_commit"] != "unknown" else "an unknown commit"
    tree = "with uncommitted changes" if versions["git_tree"] == "dirty" else f"{versions['git_tree']} tree"
    return f"Made on {versions['cpu']} ({versions['cpu_vector']}), from {commit} ({tree})."


def source_tree(root: "Path | None" = None) -> dict[str, str]:
    """The git commit of the source tree and "clean" or "dirty" ("unknown" for an installed copy)."""
    root = root or Path(__file__).resolve().parents[2]

    def git(*args: str) -> "str | None":
        try:
            done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {"git_commit": "unknown", "git_tree": "unknown"}
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"git_commit": commit.strip(), "git_tree": "unknown" if status is None else ("dirty" if status.strip() else "clean")}
