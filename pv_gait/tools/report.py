"""Report helpers of the commands: markdown tables and the versions behind the numbers."""

from __future__ import annotations

import platform
from collections.abc import Iterable, Sequence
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
    """Versions of what produced the numbers."""
    import matplotlib


    return {"pv_gait": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "matplotlib": matplotlib.__version__, "machine": platform.machine(), "system": platform.system()}
