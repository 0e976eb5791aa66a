"""Stability stress cases (fast subset; the validation suite's full mode runs them all)."""

import pytest

from mol_drum import SCHEMES, Diffusion, Grid, IntegrationError, Scene, solve
from mol_drum.verification import baseline
from mol_drum.numerics.integrators import DEFAULT_ATOL
from mol_drum.verification.stress import BOUND_SLACK, DRIFT_BOUND, run_baseline_case, run_case, stress_cases

CASES = stress_cases(quick=True)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_stress_case(case, scheme):
    row = run_case(case, scheme)
    assert row["passed"], row
    assert row["drift"] <= DRIFT_BOUND
    if SCHEMES[scheme].bounded:
        slack = BOUND_SLACK * DEFAULT_ATOL
        assert -slack <= row["phi_min"] and row["phi_max"] <= 1 + slack


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_baseline_stress_case_finishes_or_refuses(case):
    assert run_baseline_case(case)["passed"]


def test_baseline_refuses_an_unreachable_step_count_at_once():
    scene = Scene(diffusion=Diffusion(1000, 1000, 0, 0))
    with pytest.raises(ValueError, match="steps"):
        baseline.solve(scene, Grid(345, 16, 48), max_steps=10_000)


def test_step_budget_exhaustion_is_a_clear_error():
    with pytest.raises(IntegrationError, match="max_steps.*raise max_steps"):
        solve(Scene(), Grid(69, 6, 4), scheme="vanleer", max_steps=50)
