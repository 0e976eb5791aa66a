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
