"""Which candidate ``python -m mol_drum.bench profile`` runs."""

import pytest

from mol_drum.verification.bench.candidates import SOLVE_DEFAULTS, ladder_grid
from mol_drum.verification.bench.profile import profiled_candidate


def test_profiled_candidate_defaults_and_the_baseline():
    c = profiled_candidate(690)
    assert c.grid == ladder_grid(1)
    assert (c.scheme, c.integrator, c.rtol) == (SOLVE_DEFAULTS["scheme"], "cvode",
                                                SOLVE_DEFAULTS["rtol"])
    assert c.atol == pytest.approx(1e-3 * c.rtol)
    assert profiled_candidate(100, "scipy-bdf", "kappa", 1e-4).grid == ladder_grid(-2)
    assert profiled_candidate(345, "baseline").family == "baseline"
    with pytest.raises(ValueError, match="nx = 0"):
        profiled_candidate(0)
