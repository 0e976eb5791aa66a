import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from mol_drum import Grid, Observe, Scene  # noqa: E402


@pytest.fixture(autouse=True)
def _strict_floats():
    with np.errstate(all="raise", under="ignore"):
        yield


@pytest.fixture
def tiny_grid():
    """15 mm x (4 + 2) cells: 138 unknowns."""
    return Grid(nx=23, n_inner=4, n_surface=2)


# The grids most tests solve on, smallest first (a Grid is frozen, so one per session).
@pytest.fixture(scope="session")
def grid_xs():
    """11 x (2 + 1) cells, 33 unknowns: for checks that need a solve, not an answer."""
    return Grid(11, 2, 1)


@pytest.fixture(scope="session")
def grid_s():
    """40 x (3 + 2) cells, 200 unknowns: runs whose files and figures are read back."""
    return Grid(40, 3, 2)


@pytest.fixture(scope="session")
def grid_m():
    """46 x (4 + 3) cells, 322 unknowns (nx even: the half drum is solved)."""
    return Grid(46, 4, 3)


@pytest.fixture(scope="session")
def paper_default_run():
    """``solve(Scene.paper())``: the 5 h paper scene on the default grid, solved once per
    session (it is the slowest solve of the suite) for every test that reads it."""
    from mol_drum import solve

    with np.errstate(all="raise", under="ignore"):
        return solve(Scene.paper())


@pytest.fixture
def paper_scene():
    return Scene.paper()


@pytest.fixture
def short_scene():
    """The paper scene over 1 h, diagram every 0.1 h."""
    return Scene(duration=1.0, observe=Observe(diagram_every=0.1))
