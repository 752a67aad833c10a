"""Binary feature detectors of the paper (Section 4.1), plus irrelevant random ones.

ROS-free. The layout of the feature vector is fixed by :func:`feature_names`:
the four kinds of the paper, each over the six legs in ``LEGS`` order, then the
``n_irrelevant`` random features. Everything that exchanges feature vectors
(learners, nodes, bags) relies on these names.
"""

from __future__ import annotations

import numpy as np

from hexapod_sim.model import LEGS, N_LEGS

FEATURE_KINDS: tuple[str, ...] = ("On_the_air", "On_the_ground", "Advanced", "Behind")
N_LEG_FEATURES = len(FEATURE_KINDS) * N_LEGS


def feature_names(n_irrelevant: int = 0) -> tuple[str, ...]:
    """Names of the features, e.g. ``'Advanced(L1)'`` and ``'Random(3)'``."""
    if n_irrelevant < 0:
        raise ValueError(f"n_irrelevant must be >= 0, got {n_irrelevant}")
    legs = tuple(f"{kind}({leg})" for kind in FEATURE_KINDS for leg in LEGS)
    return legs + tuple(f"Random({k})" for k in range(1, n_irrelevant + 1))


class FeatureDetector:
    """Turns the robot's leg states into the binary feature vector.

    On_the_air(x) is active when leg x is in the air and On_the_ground(x) when
    it is not; Advanced(x) when the leg is ahead of its neutral position
    (position > 0) and Behind(x) when it is not. The ``n_irrelevant`` extra
    features are each active with probability ``irrelevant_rate`` at every
    detection, independently of everything else.

    Args:
        rng: source of the irrelevant features' draws.
        n_irrelevant: number K of irrelevant random features.
        irrelevant_rate: probability that an irrelevant feature is active.
    """

    def __init__(self, rng: np.random.Generator, n_irrelevant: int = 0, irrelevant_rate: float = 0.5) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        if not 0.0 <= irrelevant_rate <= 1.0:
            raise ValueError(f"irrelevant_rate must be in [0, 1], got {irrelevant_rate}")
        self.names = feature_names(n_irrelevant)
        self.n_irrelevant = n_irrelevant
        self.irrelevant_rate = irrelevant_rate
        self.rng = rng
        self._out = np.zeros(len(self.names), dtype=bool)

    @property
    def n_features(self) -> int:
        """Length of the feature vector, 24 + K."""
        return len(self.names)

    def detect(self, in_air: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """The feature vector (a new bool array) for one robot state."""
        in_air = np.asarray(in_air, dtype=bool)
        positions = np.asarray(positions, dtype=float)
        if in_air.shape != (N_LEGS,) or positions.shape != (N_LEGS,):
            raise ValueError(f"expected {N_LEGS} leg states, got {in_air.shape} and {positions.shape}")
        if not np.isfinite(positions).all():  # (the method: np.all's dispatch costs more than the test)
            raise ValueError("leg positions must be finite")
        out = self._out
        advanced = positions > 0.0
        out[0:6] = in_air
        out[6:12] = ~in_air
        out[12:18] = advanced
        out[18:24] = ~advanced
        if self.n_irrelevant:
            out[24:] = self.rng.random(self.n_irrelevant) < self.irrelevant_rate
        return out.copy()
