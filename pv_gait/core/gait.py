"""Reading a gait off a sequence of executed actions."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from hexapod_sim.model import describe_action


def stepping_sets(actions: np.ndarray, vetoed: "np.ndarray | None" = None) -> Counter[str]:
    """How often each set of stepping legs was executed (vetoed and empty commands left out)."""
    acts = np.asarray(actions, dtype=np.int64)
    keep = acts != 0
    if vetoed is not None:
        keep &= ~np.asarray(vetoed, dtype=bool)
    return Counter(describe_action(int(a)) for a in acts[keep])


def dominant_pattern(actions: np.ndarray, vetoed: "np.ndarray | None" = None, top: int = 2) -> list[tuple[str, float]]:
    """The ``top`` most frequent stepping sets with their share of the stepping commands."""
    counts = stepping_sets(actions, vetoed)
    total = sum(counts.values())
    return [(name, n / total) for name, n in counts.most_common(top)] if total else []


def describe_pattern(pattern: "Iterable[Sequence[Any]]") -> str:
    """A dominant pattern, pairs (name, share), as text: ``step (L1,L3,R2) 51%, step (L2,R1,R3) 49%`` (empty if none)."""
    return ", ".join(f"{name} {share:.0%}" for name, share in pattern)


def is_tripod_gait(actions: np.ndarray, vetoed: "np.ndarray | None" = None, share: float = 0.8) -> bool:
    """True if the two tripods make up at least ``share`` of the stepping commands."""
    counts = stepping_sets(actions, vetoed)
    total = sum(counts.values())
    tripods = counts["step (L1,L3,R2)"] + counts["step (L2,R1,R3)"]
    return total > 0 and tripods / total >= share
