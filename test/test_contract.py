"""The topic contract's builders and parsers: refilled messages equal fresh ones, any name order parses alike."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pv_gait.core.features import feature_names
from pv_gait.ros import contract

angles = st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6)
forces = st.lists(st.floats(0.0, 20.0), min_size=6, max_size=6)


@settings(max_examples=50, deadline=None)
@given(step=st.integers(0, 10**6), alpha=angles, lift=angles, force=forces, vetoed=st.booleans(),
       start=st.booleans(), x=st.floats(-1e3, 1e3), action=st.integers(0, 63),
       bits=st.lists(st.booleans(), min_size=24, max_size=24))
def test_a_refilled_message_equals_a_fresh_one(step, alpha, lift, force, vetoed, start, x, action, bits):
    """Nodes refill their own message every step (``out=``): whatever the message held
    before, the result equals the message built afresh, field by field."""
    names, values = feature_names(0), np.array(bits)
    old = 7
    assert contract.joint_states_msg(step, np.array(alpha), np.array(lift), np.array(force),
                                     out=contract.joint_states_msg(old, np.ones(6), np.ones(6), np.ones(6))) == \
        contract.joint_states_msg(step, np.array(alpha), np.array(lift), np.array(force))
    assert contract.odometry_msg(step, x, contract.odometry_msg(old, 5.0)) == contract.odometry_msg(step, x)
    refilled = contract.stability_msg(step, vetoed, start, contract.stability_msg(old, not vetoed, not start))
    assert refilled == contract.stability_msg(step, vetoed, start)
    assert contract.parse_stability(refilled) == contract.Stability(step, vetoed, start, "", 1 if vetoed else 0)
    assert contract.clock_msg(step, contract.clock_msg(old)) == contract.clock_msg(step)
    assert contract.command_msg(step, action, contract.command_msg(old, 63 - action)) == contract.command_msg(step, action)
    assert contract.features_msg(step, names, values, contract.features_msg(old, names, ~values)) == \
        contract.features_msg(step, names, values)


def test_joint_states_and_commands_parse_alike_in_any_name_order():
    rng = np.random.default_rng(0)
    alpha, lift, force = rng.uniform(-0.4, 0.4, 6), rng.uniform(0, 0.5, 6), rng.uniform(0, 10, 6)
    msg = contract.joint_states_msg(3, alpha, lift, force)
    order = rng.permutation(12)
    shuffled = contract.joint_states_msg(3, alpha, lift, force)
    shuffled.name = [msg.name[k] for k in order]
    shuffled.position = [msg.position[k] for k in order]
    shuffled.effort = [msg.effort[k] for k in order]
    a, b = contract.parse_joint_states(msg), contract.parse_joint_states(shuffled)
    for field in ("alpha", "lift", "foot_force"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    np.testing.assert_array_equal(a.alpha, alpha)
    np.testing.assert_array_equal(a.foot_force, force)
    command = contract.command_msg(9, 0b101101)
    perm = rng.permutation(6)
    command.name, command.position = [command.name[k] for k in perm], [command.position[k] for k in perm]
    assert contract.parse_command(command) == (9, 0b101101)


@pytest.mark.parametrize("bad, match", [
    (lambda m: setattr(m, "position", list(m.position[:-1])), "names but"),
    (lambda m: setattr(m, "position", [float("nan")] + list(m.position[1:])), "NaN"),
    (lambda m: setattr(m, "effort", list(m.effort[:-1])), "efforts"),
    (lambda m: setattr(m, "effort", list(m.effort[:-1]) + [-1.0]), "negative foot force"),
    (lambda m: setattr(m, "position", [2.0] + list(m.position[1:])), "swing angle out of range"),
])
def test_the_fast_path_keeps_every_check(bad, match):
    """Names in the contract's order skip the reordering, not the validation."""
    msg = contract.joint_states_msg(3, np.zeros(6), np.zeros(6), np.ones(6))
    bad(msg)
    with pytest.raises(contract.ContractError, match=match):
        contract.parse_joint_states(msg)
