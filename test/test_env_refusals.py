"""The Gymnasium environment's refusal of a step before reset, in its exact words (a user reads them)."""

from __future__ import annotations

import pytest

from pv_gait.core.envs.hexapod_gait import HexapodGaitEnv


def test_a_step_before_reset_is_refused_in_words():
    with pytest.raises(RuntimeError) as error:
        HexapodGaitEnv().step(0)
    assert str(error.value) == "call reset() before step()"
