"""One seed, several independent random streams.

Every random draw in pv_gait comes from a numpy Generator passed in. A run's
single integer seed is split with SeedSequence.spawn so that the robot's
postures, the irrelevant features and the learner's choices are independent
streams: changing one component's consumption never shifts another's draws.
"""

from __future__ import annotations

import numpy as np

STREAMS: tuple[str, ...] = ("robot", "features", "learner")


def spawn_rngs(seed: int) -> dict[str, np.random.Generator]:
    """Independent Generators named after ``STREAMS``, all derived from ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return {name: np.random.default_rng(child) for name, child in zip(STREAMS, children)}
