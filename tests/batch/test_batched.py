"""Sweeps in batches through solve_many: the point-by-point answers to the tolerances, in
the points' order, batches that never mix grids, a failing batch solved point by point."""

import concurrent.futures as cf

import numpy as np
import pytest

from mol_drum import Grid, Scene
from mol_drum.batch import batched, sweep

GRID = Grid(40, 3, 2)
VARY = {"diffusion.surface_axial": [20.0, 30.0, 40.0],
        "geometry.surface_thickness": [2.5, 3.6]}
TIGHT = dict(rtol=1e-7, atol=1e-10)
NAMES = ("surface_mixing", "tracer_drift", "inner_spacing_ratio", "upwelling_share")


@pytest.fixture(scope="module")
def scene():
    return Scene(duration=0.5)


@pytest.fixture(scope="module")
def points(scene):
    return sweep(scene, VARY, GRID, **TIGHT)


def _close(a, b, rtol):
    for name in NAMES:
        x, y = a.observed[name], b.observed[name]
        assert np.all(np.abs(x - y) <= rtol * np.abs(y) + 1e-12), (name, x, y)


@pytest.mark.parametrize("size", [2, 4, 6])
def test_batches_give_the_points_answers(scene, points, size):
    s = sweep(scene, VARY, GRID, batch=size, **TIGHT)
    assert s.points_list == points.points_list and not s.errors
    assert s.stats["solved"] == 6
    _close(s, points, 1e-4)


def test_batches_on_a_process_pool(scene, points):
    with cf.ProcessPoolExecutor(2) as pool:
        s = sweep(scene, VARY, GRID, batch=3, executor=pool, **TIGHT)
    assert s.points_list == points.points_list and not s.errors
    assert s.stats["solved"] == 6
    _close(s, points, 1e-4)


def test_batches_never_mix_grids_or_durations():
    a, b = Scene(duration=0.5), Scene(duration=1.0)
    g, h = Grid(40, 3, 2), Grid(20, 3, 2)
    items = [(a, g), (a, h), (a, g), (b, g), (a, g), (a, h)]
    assert batched.batches_of(items, 2) == [[0, 2], [1, 5], [3], [4]]


def test_a_failing_batch_is_solved_point_by_point(scene, points, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no batch today")
    monkeypatch.setattr(batched, "solve_many", broken)
    s = sweep(scene, VARY, GRID, batch=4, **TIGHT)
    for name in NAMES:      # then each point is its own solve, bit for bit
        np.testing.assert_array_equal(s.observed[name], points.observed[name])


def test_batch_size_is_checked(scene):
    with pytest.raises(ValueError, match="batch"):
        sweep(scene, VARY, GRID, batch=0)
