"""Confidence intervals and crossings used in the reports."""

import numpy as np
import pytest

from pv_gait.core.stats import first_crossing, mean_ci95, t_quantile_975


@pytest.mark.parametrize("dof,exact", [(1, 12.7062), (2, 4.3027), (3, 3.1824), (4, 2.7764), (9, 2.2622), (19, 2.0930), (100, 1.9840)])
def test_t_quantile_matches_tables(dof, exact):
    assert t_quantile_975(dof) == pytest.approx(exact, abs=1e-3)


def test_mean_ci95():
    mean, half = mean_ci95(np.array([1.0, 2.0, 3.0, 4.0]))
    assert mean == 2.5
    assert half == pytest.approx(3.1824 * np.std([1, 2, 3, 4], ddof=1) / 2, abs=1e-3)


def test_first_crossing():
    curve = np.array([0, 0, 10, 30, 30, 30, 0])
    assert first_crossing(curve, 22.5, 2) == 5  # mean of entries 4,5 = 30
    assert first_crossing(curve, 40, 2) is None
