"""The stability margin (a physical robot's safety distance) enters every stability check: the closed
form, and both checks of a motion, at its start and at its end."""

from __future__ import annotations

from hexapod_sim.model import Geometry, is_statically_stable, transition

TRIPOD_A = 0b010101  # L1, L3, R2 step


def test_the_centre_of_mass_must_lie_the_margin_inside_the_support():
    """All six feet at their neutral positions: the section at the centre line is [-70, 70] (the front
    and rear feet 70 from the centre), so margins below 70 hold and margins beyond do not."""
    assert is_statically_stable([True] * 6, [0.0] * 6, Geometry(stability_margin=60.0))
    assert not is_statically_stable([True] * 6, [0.0] * 6, Geometry(stability_margin=75.0))


def test_the_motions_start_is_checked_with_the_margin():
    """L1 in the air lands while the other five push: before the motion they support alone, with the
    section's front end at (-25 + 70 - 25) / 2 = 10; after it L1's foot adds a front end of 72.5."""
    positions, in_air = [25.0, -25.0, 0.0, -25.0, 0.0, 0.0], [True] + [False] * 5
    assert transition(positions, in_air, 0, Geometry(stability_margin=5.0)) is not None
    assert transition(positions, in_air, 0, Geometry(stability_margin=15.0)) is None


def test_the_motions_end_is_checked_with_the_margin():
    """Tripod A from all feet at 0: L2, R1 and R3 push back by 25, which leaves the section's front end
    at (-25 + 45) / 2 = 10 (it was 35 before the motion)."""
    assert transition([0.0] * 6, [False] * 6, TRIPOD_A, Geometry(stability_margin=5.0)) is not None
    assert transition([0.0] * 6, [False] * 6, TRIPOD_A, Geometry(stability_margin=15.0)) is None
