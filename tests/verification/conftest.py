import numpy as np
import pytest

from mol_drum.verification.validate import QUICK, Context, run

#: the xdist group of every test that uses the session's quick suite (pyproject's addopts say
#: ``--dist loadgroup``): a session fixture is built once per worker, so tests of the suite on
#: two workers would run the whole quick suite (about 190 s on one core) twice
QUICK_GROUP = "quick-suite"


def pytest_collection_modifyitems(config, items):
    for item in items:
        if {"quick_rows", "quick_context"} & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group(QUICK_GROUP))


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
