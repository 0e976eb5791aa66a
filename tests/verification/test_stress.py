"""Stability stress cases (fast subset; the validation suite's full mode runs them all).

The runs come from the session's quick validation Context (tests/verification/conftest.py),
which the ``stress[...]`` rows of the quick suite share, so each is solved once.
"""

import pytest

from mol_drum import SCHEMES, Diffusion, Grid, IntegrationError, Scene, solve
from mol_drum.numerics.integrators import DEFAULT_ATOL
from mol_drum.verification import baseline
from mol_drum.verification.stress import BOUND_SLACK, DRIFT_BOUND, stress_cases

pytestmark = pytest.mark.slow      # the quick validation suite, shared by the module

CASES = stress_cases(quick=True)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_stress_case(quick_context, case, scheme):
    row = quick_context.stress_run(case, scheme)
    assert row["method"] == scheme and row["case"] == case.name
    assert row["passed"], row
    assert row["drift"] <= DRIFT_BOUND
    if SCHEMES[scheme].bounded:
        slack = BOUND_SLACK * DEFAULT_ATOL
        assert -slack <= row["phi_min"] and row["phi_max"] <= 1 + slack


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_baseline_stress_case_finishes_or_refuses(quick_context, case):
    row = quick_context.stress_run(case, "baseline")
    assert row["method"] == "baseline" and row["case"] == case.name
    assert row["passed"], row


def test_stress_rows_and_these_tests_share_the_runs(quick_context, quick_rows):
    """After the quick suite's stress rows, the runs these tests read are all in the memo."""
    assert all(quick_rows[f"stress[{c.name}]"].passed for c in CASES)
    before = dict(quick_context.runs)
    runs = [quick_context.stress_run(c, s) for c in CASES for s in SCHEMES]
    assert set(quick_context.runs) == set(before)
    assert all(any(r is v for v in before.values()) for r in runs)


def test_baseline_refuses_an_unreachable_step_count_at_once():
    scene = Scene(diffusion=Diffusion(1000, 1000, 0, 0))
    with pytest.raises(ValueError, match="steps"):
        baseline.solve(scene, Grid(345, 16, 48), max_steps=10_000)


def test_step_budget_exhaustion_is_a_clear_error():
    with pytest.raises(IntegrationError, match="max_steps.*raise max_steps"):
        solve(Scene(), Grid(69, 6, 4), scheme="vanleer", max_steps=50)
