"""find_action, the search of an action a partial rule wins, where its counting argument decides
alone: the answer is valid, and the default's orders are kept wherever the clauses allow."""

from __future__ import annotations

import numpy as np

from pv_gait.core.learners.partial_rules import find_action


def random_case(rng: np.random.Generator) -> tuple[int, int, int, list[tuple[int, int]], int, list[int]]:
    """A command over 0-2 of 6 legs and a few clauses on the others, whose covered counts sum to less
    than the candidates (so the counting walk decides), with the default covered (so it must walk).
    Returns (care, val, default, clauses, the legs the clauses name, the valid actions)."""
    legs = 6
    while True:
        care = int(rng.integers(0, 1 << legs)) & int(rng.integers(0, 1 << legs)) & int(rng.integers(0, 1 << legs))
        val = int(rng.integers(0, 1 << legs)) & care
        default = int(rng.integers(0, 1 << legs))
        clauses = []
        for _ in range(int(rng.integers(1, 5))):
            r = int(rng.integers(1, 1 << legs)) & ~care
            if r and r.bit_count() >= 2:
                # half the clauses cover the default's orders on their legs
                v = (default & r) if rng.random() < 0.5 else int(rng.integers(0, 1 << legs)) & r
                clauses.append((r, v))
        span = 0
        for r, _ in clauses:
            span |= r
        free = span.bit_count()
        bits = (val & care) | (default & ~care)
        covered = any((bits & r) == v for r, v in clauses)
        if clauses and covered and sum(2.0 ** (free - r.bit_count()) for r, _ in clauses) < 2.0 ** free:
            ok = [x for x in range(1 << legs) if (x & care) == val and all((x & r) != v for r, v in clauses)]
            return care, val, default, clauses, span, ok


def test_the_counting_walk_finds_a_valid_action() -> None:
    rng = np.random.default_rng(21)
    for _ in range(3000):
        care, val, default, clauses, span, ok = random_case(rng)
        found = find_action(care, val, clauses, default)
        assert found in ok
        assert found & ~span & ~care == default & ~span & ~care  # legs no one names keep the default


def test_one_covering_clause_changes_one_order_of_the_default() -> None:
    """The default is covered by the single clause: the walk keeps the default on every leg of the
    clause but its last, which it flips (the fewest changes)."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        r = int(rng.integers(1, 64))
        if r.bit_count() < 2:
            continue
        default = int(rng.integers(0, 64))
        found = find_action(0, 0, [(r, default & r)], default)
        last = 1 << (r.bit_length() - 1)
        assert found == default ^ last


def test_the_walk_follows_the_counts_leg_by_leg() -> None:
    """Default 1101 (legs 0, 2, 3 step) is covered by both clauses: "leg 3 steps" and "legs 0 and 2
    step". Over the f = 3 legs named, the counts 2^(3-1) + 2^(3-2) = 6 < 8: the walk decides.
    Leg 0: its default half (step) holds 2 + 2 = 4 covered of 4 candidates: descend. Leg 2: 1 of 2,
    keep "step". Leg 3: 1 of 1: descend. Leg 1, named by no clause, keeps the default's 0: 0100.
    (A depth-first search, default first, would return 0001: as valid, but not the walk's.)"""
    assert find_action(0, 0, [(0b1000, 0b1000), (0b0101, 0b0101)], 0b1101) == 0b0100


def test_repeated_points_are_escaped_by_flipping_the_default_in_counting_order() -> None:
    """Eight clauses naming all three legs, but only two distinct points, 000 and 001 (rules with the
    same orders on these legs repeat them): the counts reach 8, so the walk cannot decide, and the
    candidates default ^ k (k = 0, 1, 2, ...) give the first free one, 010. (A depth-first search would
    return 100.)"""
    clauses = [(0b111, 0b000)] * 4 + [(0b111, 0b001)] * 4
    assert find_action(0, 0, clauses, 0b000) == 0b010
    # The command's leg 3 kept, leg 4 (named by no one) from the default; from 001: 000, then 011.
    assert find_action(0b1000, 0b1000, clauses, 0b10001) == 0b11011
    assert find_action(0, 0, [(0b11, v) for v in range(4)] * 2, 0b01) is None  # all four points taken
