"""The scaling study's grids and fitted exponent."""

import math

import numpy as np
import pytest

from mol_drum.verification.bench.candidates import BASE_GRID
from mol_drum.verification.bench.scaling import ScalingCase, fit_exponent, scaling_grid


def test_scaling_grid_multiplies_every_count():
    assert scaling_grid(1) == BASE_GRID
    assert scaling_grid(10).n == 100 * BASE_GRID.n


def test_fit_exponent_recovers_a_power_law_and_needs_two_points():
    n = np.array([1e3, 1e4, 1e5, 1e6])
    assert fit_exponent(n, 3e-5 * n ** 1.32) == pytest.approx(1.32)
    assert fit_exponent(n, [1.0, np.nan, 100.0, 0.0]) == pytest.approx(1.0)   # NaN, 0 dropped
    assert math.isnan(fit_exponent([1e3, 1e4], [1.0, np.nan]))


def test_a_case_row_names_the_run():
    row = ScalingCase("cvode", BASE_GRID, 0.25, extra={"case": "sweep"}).row
    assert row["N"] == BASE_GRID.n and row["case"] == "sweep" and row["duration_h"] == 0.25
