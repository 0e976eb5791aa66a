import os
import signal
import subprocess

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from mol_drum import Grid, Observe, Scene  # noqa: E402


@pytest.fixture(autouse=True)
def _strict_floats():
    with np.errstate(all="raise", under="ignore"):
        yield


def _child_defaults():
    """Run in a test's child process before it starts (``preexec_fn``): SIGINT and SIGTERM
    at their default action (a shell that starts pytest in the background hands its
    children SIGINT ignored, as POSIX asks, and the command line respects that) and umask
    022, whatever the process that started pytest had."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.umask(0o022)


@pytest.fixture
def child():
    """Keyword arguments for ``subprocess.run``/``Popen`` of a test's Python child that do
    not depend on how pytest was started: default signal actions and umask
    (:func:`_child_defaults`), UTF-8 text both ways, no terminal, this checkout first on
    ``PYTHONPATH``."""
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    env.update(PYTHONPATH=root, PYTHONUTF8="1", PYTHONIOENCODING="utf-8", TERM="dumb")
    return {"preexec_fn": _child_defaults, "env": env, "encoding": "utf-8",
            "stdin": subprocess.DEVNULL}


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
