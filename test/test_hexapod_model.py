"""The kinematic hexapod model: the paper's facts and the modelling choices of docs/model.md."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexapod_sim.model import (
    ALPHA_LIMIT,
    BODY_WEIGHT,
    LEGS,
    LIFT_UP,
    N_ACTIONS,
    TRIPOD_A,
    TRIPOD_B,
    Geometry,
    HexapodModel,
    action_from_legs,
    describe_action,
    is_statically_stable,
    kinematic_measurement,
    leg_mask,
    transition,
)
from pv_gait.core.features import feature_names

X = Geometry().half_swing
TRIPOD_POSTURE = [-X if leg in ("L1", "R2", "L3") else X for leg in LEGS]  # tripod A behind, B advanced


def tripod_gait(n: int, first: int = TRIPOD_A) -> list[int]:
    """Step one tripod, let it land, step the other, let it land, ..."""
    second = TRIPOD_B if first == TRIPOD_A else TRIPOD_A
    return [(first, 0, second, 0)[k % 4] for k in range(n)]


def model(seed: int = 0) -> HexapodModel:
    return HexapodModel(np.random.default_rng(seed))


def test_action_bits_map_to_legs():
    assert action_from_legs(["L1", "R2", "L3"]) == TRIPOD_A
    assert action_from_legs(["R1", "L2", "R3"]) == TRIPOD_B
    assert leg_mask(TRIPOD_A) == (True, False, True, False, True, False)
    with pytest.raises(ValueError):
        leg_mask(64)
    with pytest.raises(ValueError):
        action_from_legs(["L4"])


def test_tripod_gait_from_tripod_posture_earns_50_0_50_0():
    robot = model()
    robot.reset(TRIPOD_POSTURE)
    rewards = [robot.step(a).advance for a in tripod_gait(40)]
    assert rewards == [50.0, 0.0] * 20


@pytest.mark.parametrize("seed", range(30))
def test_tripod_gait_settles_into_the_cycle_after_its_first_step(seed):
    robot = model(seed)
    results = [robot.step(a) for a in tripod_gait(21)]
    assert not any(r.vetoed for r in results)
    assert 0.0 <= results[0].advance <= 50.0
    assert [r.advance for r in results[1:]] == pytest.approx([0.0, 50.0] * 10, abs=1e-9)


def test_initial_postures_are_random_on_the_ground_and_stable():
    robot = model(3)
    seen = []
    for _ in range(200):
        robot.reset()
        assert not robot.in_air.any()
        assert np.all(np.abs(robot.positions) <= X)
        assert is_statically_stable([True] * 6, robot.positions)
        seen.append(robot.positions)
    seen = np.array(seen)
    assert seen.min() < -0.9 * X and seen.max() > 0.9 * X  # the whole range is used
    assert abs(seen.mean()) < 2.0


@pytest.mark.parametrize("legs", [("L1", "L2", "L3"), ("R1", "R2", "R3"), ("L1", "L2", "R1", "R2"), ("L1", "L2", "L3", "R1", "R2", "R3"), ("L1", "R1", "L3", "R3")])
def test_unstable_commands_are_vetoed_and_change_nothing(legs):
    robot = model(1)
    before = (robot.positions.copy(), robot.in_air.copy())
    result = robot.step(action_from_legs(legs))
    assert result.vetoed and result.advance == 0.0
    assert np.array_equal(robot.positions, before[0]) and np.array_equal(robot.in_air, before[1])


def test_lifting_four_or_more_legs_is_always_vetoed():
    robot = model(2)
    for _ in range(50):
        robot.reset()
        for action in range(N_ACTIONS):
            if bin(action).count("1") >= 4:
                assert robot.plan(action) is None


def test_support_sets_match_the_geometry_requirements():
    """Every tripod is stable, one-sided support never is, and some supports depend on positions."""
    rng = np.random.default_rng(0)
    postures = rng.uniform(-X, X, (2000, 6))
    tripods = [[leg in ("L1", "R2", "L3") for leg in LEGS], [leg in ("R1", "L2", "R3") for leg in LEGS]]
    for support in tripods:
        assert all(is_statically_stable(support, p) for p in postures)
    for side in ([True] * 3 + [False] * 3, [False] * 3 + [True] * 3):
        assert not any(is_statically_stable(side, p) for p in postures)
    middle_pair_and_front = [leg in ("L1", "L2", "R2") for leg in LEGS]
    verdicts = {is_statically_stable(middle_pair_and_front, p) for p in postures}
    assert verdicts == {True, False}


def _inside_hull_by_angles(points: np.ndarray) -> bool:
    """Independent oracle: (0, 0) is strictly inside conv(points) iff no half-plane
    through the origin holds them all, i.e. the largest angular gap is < pi."""
    if len(points) < 3:
        return False
    angles = np.sort(np.arctan2(points[:, 1], points[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * math.pi]))
    return bool(gaps.max() < math.pi - 1e-9)


@settings(max_examples=300, deadline=None)
@given(
    support=st.lists(st.booleans(), min_size=6, max_size=6),
    positions=st.lists(st.floats(-X, X, allow_nan=False), min_size=6, max_size=6),
)
def test_stability_closed_form_agrees_with_a_convex_hull_oracle(support, positions):
    g = Geometry()
    rows = {"1": 1, "2": 0, "3": -1}
    feet = np.array([(rows[leg[1]] * g.leg_pitch + positions[j], g.foot_lateral if leg[0] == "L" else -g.foot_lateral)
                     for j, leg in enumerate(LEGS) if support[j]]).reshape(-1, 2)
    oracle = _inside_hull_by_angles(feet)
    closed = is_statically_stable(support, positions, g)
    # Allow disagreement only on the boundary (measure-zero), where strictness decides.
    if oracle != closed:
        left = [f[0] for f in feet if f[1] > 0]
        right = [f[0] for f in feet if f[1] < 0]
        margin = min(abs(min(left) + min(right)), abs(max(left) + max(right)))
        assert margin < 1e-6


def test_random_commands_never_leave_the_robot_unstable_and_respect_joint_limits():
    robot = model(7)
    rng = np.random.default_rng(8)
    vetoed = 0
    for t in range(20000):
        if t % 500 == 0:
            robot.reset()
            balanced = robot.positions.sum() >= 0
        result = robot.step(int(rng.integers(N_ACTIONS)))
        vetoed += result.vetoed
        ground = ~robot.in_air
        assert is_statically_stable(ground, robot.positions)
        assert np.all(np.abs(robot.positions) <= X + 1e-9)
        assert np.all(robot.positions[robot.in_air] == X)  # a leg in the air is at +X
        # docs/model.md: once the positions sum to >= 0 they never go negative again.
        if balanced:
            assert robot.positions.sum() >= -1e-6
        balanced = balanced or robot.positions.sum() >= -1e-9
    assert 0 < vetoed < 20000


def test_alpha_balance_restores_zero_sum_when_within_joint_limits():
    robot = model(0)
    robot.reset([0.0] * 6)
    result = robot.step(action_from_legs(["L1"]))  # L1 +25, the other five share it
    assert result.advance == pytest.approx(5.0)
    assert robot.positions.sum() == pytest.approx(0.0)
    assert robot.positions[1:] == pytest.approx([-5.0] * 5)


def test_a_landing_leg_neither_supports_nor_propels():
    """Tripod A in the air at +X, tripod B on the ground at -10 (the sum is not zero, as after
    joint limits clipped a move): all descend. With the landing rule only B pushes, by the
    whole alpha-balance 15; if the landing legs pushed too, the six would share it (7.5)."""
    robot = model(0)
    in_air = [bool(TRIPOD_A >> j & 1) for j in range(6)]
    robot.set_state([25.0 if up else -10.0 for up in in_air], in_air)
    after_land = robot.step(0)
    assert not after_land.vetoed and after_land.advance == pytest.approx(15.0)
    assert not robot.in_air.any()
    assert robot.positions[np.array(in_air)] == pytest.approx([25.0] * 3)  # landed where they were
    assert robot.positions[~np.array(in_air)] == pytest.approx([-25.0] * 3)


def test_tripod_b_right_after_tripod_a_is_vetoed_and_changes_nothing():
    """With tripod A in the air, lifting tripod B would leave no foot on the ground."""
    robot = model(0)
    robot.reset(TRIPOD_POSTURE)
    assert not robot.step(TRIPOD_A).vetoed
    before = (robot.positions.copy(), robot.in_air.copy())
    result = robot.step(TRIPOD_B)
    assert result.vetoed and result.advance == 0.0
    assert np.array_equal(robot.positions, before[0]) and np.array_equal(robot.in_air, before[1])
    assert not robot.step(0).vetoed and not robot.step(TRIPOD_B).vetoed  # after landing, B may step


def test_same_seed_same_trajectory():
    def trajectory(seed: int) -> list[tuple[float, ...]]:
        robot = model(seed)
        rng = np.random.default_rng(seed + 100)
        out = []
        for t in range(300):
            if t % 50 == 0:
                robot.reset()
            robot.step(int(rng.integers(N_ACTIONS)))
            out.append(tuple(robot.positions) + tuple(robot.in_air))
        return out

    assert trajectory(4) == trajectory(4)
    assert trajectory(4) != trajectory(5)


def test_rejects_bad_states_and_rngs():
    with pytest.raises(TypeError):
        HexapodModel(rng=0)  # type: ignore[arg-type]
    robot = model()
    with pytest.raises(ValueError):
        robot.reset([0.0] * 5)
    with pytest.raises(ValueError):
        robot.reset([float("nan")] + [0.0] * 5)
    with pytest.raises(ValueError):
        robot.reset([30.0] + [0.0] * 5)
    with pytest.raises(ValueError):
        robot.set_state([X, X, X, 0, 0, 0], [True, True, True, False, False, False])  # one side lifted
    with pytest.raises(ValueError):
        Geometry(leg_pitch=40.0)


# -- the upper bound of docs/model.md ---------------------------------------------

def reward_bound(horizon: int, initial: list[float]) -> float:
    """25 per step plus what the initial posture holds in reserve (docs/model.md)."""
    return 25.0 * horizon + 100.0 + max(0.0, sum(initial)) / 3.0


def best_total(initial: list[float], horizon: int) -> float:
    """Exhaustive search over all 64^horizon action sequences (memoised on the state)."""
    memo: dict[tuple, float] = {}

    def best(x: tuple[float, ...], air: tuple[bool, ...], h: int) -> float:
        if h == 0:
            return 0.0
        key = (tuple(round(v, 9) for v in x), air, h)
        if key in memo:
            return memo[key]
        value = -50.0 + best(x, air, h - 1)  # any vetoed command
        for action in range(N_ACTIONS):
            outcome = transition(x, air, action)
            if outcome is not None:
                new_x, new_air, d = outcome
                value = max(value, d + best(tuple(new_x), tuple(new_air), h - 1))
        memo[key] = value
        return value

    return best(tuple(initial), (False,) * 6, horizon)


@pytest.mark.parametrize("seed", range(12))
def test_no_action_sequence_beats_the_bound_exhaustive_horizon_3(seed):
    initial = list(np.random.default_rng(seed).uniform(-X, X, 6))
    best = best_total(initial, 3)
    assert best <= reward_bound(3, initial) + 1e-9
    assert best >= 25.0 * 3 - 50.0  # the best sequences reach the bound's order


def test_no_action_sequence_beats_the_bound_exhaustive_horizon_4():
    for initial in (TRIPOD_POSTURE, [0.0] * 6, [X] * 6, [-X] * 6):
        best = best_total(list(initial), 4)
        assert best <= reward_bound(4, list(initial)) + 1e-9
        assert best >= 50.0


def test_long_run_average_of_the_tripod_gait_is_the_optimum():
    robot = model(11)
    initial = list(robot.positions)
    total = sum(robot.step(a).advance for a in tripod_gait(4000))
    assert total / 4000 == pytest.approx(25.0, abs=0.02)
    assert total <= reward_bound(4000, initial)


def test_actions_are_described_and_named_by_their_stepping_legs():
    assert describe_action(TRIPOD_A) == "step (L1,L3,R2)" and describe_action(0) == "all descend"
    assert describe_action(N_ACTIONS - 1) == "step (L1,L2,L3,R1,R2,R3)"
    assert action_from_legs([]) == 0 and action_from_legs(LEGS) == N_ACTIONS - 1
    assert leg_mask(0) == (False,) * 6 and leg_mask(N_ACTIONS - 1) == (True,) * 6
    with pytest.raises(ValueError, match=r"action must be in \[0, 64\), got -1"):
        leg_mask(-1)
    with pytest.raises(ValueError, match=r"unknown leg names: \['L4', 'X'\]; legs are \('L1',"):
        action_from_legs(["X", "L1", "L4"])


def test_the_kinematic_robot_measures_angles_lifts_and_shared_weight():
    """Swing angle proportional to the position (+-ALPHA_LIMIT at +-X), lift LIFT_UP in the air, and the
    body weight shared equally by the feet on the ground."""
    robot = model()
    robot.set_state([X, -X, 0.0, 12.5, -12.5, X], [True, False, False, False, False, True])
    alpha, lift, force = robot.measure()
    assert np.allclose(alpha, [ALPHA_LIMIT, -ALPHA_LIMIT, 0.0, ALPHA_LIMIT / 2, -ALPHA_LIMIT / 2, ALPHA_LIMIT])
    assert lift.tolist() == [LIFT_UP, 0.0, 0.0, 0.0, 0.0, LIFT_UP]
    assert force.tolist() == [0.0] + [BODY_WEIGHT / 4] * 4 + [0.0]
    alpha, lift, force = kinematic_measurement(np.zeros(6), np.ones(6, bool), Geometry(half_swing=10.0,
                                                                                       leg_pitch=30.0))
    assert force.tolist() == [0.0] * 6 and lift.tolist() == [LIFT_UP] * 6 and alpha.tolist() == [0.0] * 6
    alpha, _, _ = kinematic_measurement(np.full(6, 5.0), np.zeros(6, bool), Geometry(half_swing=10.0, leg_pitch=30.0))
    assert np.allclose(alpha, ALPHA_LIMIT / 2)
    assert kinematic_measurement([1.0] * 6, [False] * 6)[2].tolist() == [BODY_WEIGHT / 6] * 6  # lists are taken
    # 0/1 flags mean in the air or not, as booleans do; one foot down carries the whole weight.
    _, lift, force = kinematic_measurement([X, X, X, X, X, 0], [1, 1, 1, 1, 1, 0])
    assert force.tolist() == [0.0] * 5 + [BODY_WEIGHT] and lift.tolist() == [LIFT_UP] * 5 + [0.0]


def test_set_state_refuses_what_the_robot_cannot_be_in_and_keeps_what_it_can():
    robot = model()
    with pytest.raises(ValueError, match="in_air must have 6 entries"):
        robot.set_state([0.0] * 6, [False] * 5)
    with pytest.raises(ValueError, match=r"^a leg in the air must be at the advanced limit \+X$"):
        robot.set_state([X - 1, 0, 0, 0, 0, 0], [True] + [False] * 5)
    with pytest.raises(ValueError, match="the legs on the ground do not support the body"):
        robot.set_state([X, X, X, 0, 0, 0], [True, True, True, False, False, False])
    with pytest.raises(ValueError, match=r"positions must be 6 finite numbers"):
        robot.reset([0.0] * 7)
    with pytest.raises(ValueError, match=r"positions must lie in \[-25.0, 25.0\]"):
        robot.reset([-25.5] + [0.0] * 5)
    robot.reset([-X] + [X] * 5)  # the limits themselves are allowed
    robot.set_state(TRIPOD_POSTURE, [False] * 6)
    robot.set_state([X, -X, X, -X, X, -X], [True, False, True, False, True, False])
    assert robot.in_air.tolist() == [True, False, True, False, True, False]
    assert robot.positions.tolist() == [X, -X, X, -X, X, -X]


def test_the_robot_s_own_geometry_decides_its_measurements_and_its_stability():
    small = HexapodModel(np.random.default_rng(0), Geometry(half_swing=10.0, leg_pitch=30.0))
    small.reset([10.0, -10.0, 5.0, -5.0, 0.0, 10.0])
    assert np.allclose(small.measure()[0], np.array([1.0, -1.0, 0.5, -0.5, 0.0, 1.0]) * ALPHA_LIMIT)
    # Tripod A in the air leaves L2, R1, R3; with a margin of 10 their polygon (centre-line section
    # [-35, 35] here) holds the centre of mass, with a margin of 40 it does not.
    state = ([X, 0.0, X, 0.0, X, 0.0], [True, False, True, False, True, False])
    HexapodModel(np.random.default_rng(0), Geometry(stability_margin=10.0)).set_state(*state)
    with pytest.raises(ValueError, match="^the legs on the ground do not support the body$"):
        HexapodModel(np.random.default_rng(0), Geometry(stability_margin=40.0)).set_state(*state)


def test_plan_measures_with_the_robots_own_geometry():
    """A tripod step from all legs at their rear end swings each stepping leg by the full swing 2X."""
    for half_swing in (10.0, 25.0):
        robot = HexapodModel(np.random.default_rng(0), Geometry(half_swing=half_swing, leg_pitch=60.0))
        robot.set_state([-half_swing] * 6, [False] * 6)
        positions, in_air, _ = robot.plan(0b010101)
        assert [positions[j] for j in (0, 2, 4)] == [half_swing] * 3 and in_air == [True, False] * 3


def test_refusals_are_in_words():
    with pytest.raises(TypeError) as error:
        HexapodModel(np.random.RandomState(0))
    assert str(error.value) == "rng must be a numpy.random.Generator"
    with pytest.raises(ValueError) as error:
        feature_names(-2)
    assert str(error.value) == "n_irrelevant must be >= 0, got -2"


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
