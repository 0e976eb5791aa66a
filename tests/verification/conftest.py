import numpy as np
import pytest

from mol_drum.verification.validate import QUICK, Context, run


@pytest.fixture(scope="session")
def quick_context():
    """One Context of the quick validation mode for the whole session: its memo holds every
    run, so tests of the same runs (e.g. the stress cases in test_stress.py and the
    ``stress[...]`` rows) solve each of them once, whichever asks first."""
    return Context(QUICK)


@pytest.fixture(scope="session")
def quick_rows(quick_context):
    """The rows of the quick validation suite by name, run under the same strict floats as
    every test (tests/conftest.py), with the shared context."""
    with np.errstate(all="raise", under="ignore"):
        rows, _ = run(QUICK, context=quick_context)
    return {r.name: r for r in rows}
