"""Result carries the mesh measures, the drift and the phi range: consumers rebuild nothing."""

import numpy as np
import pytest

from mol_drum import Observe, Scene, load, plot, solve
from mol_drum.numerics.grid import Grid as GridClass
from mol_drum.verification import baseline


@pytest.fixture(scope="module")
def runs(grid_m):
    scene = Scene(duration=0.2, observe=Observe(diagram_every=0.05))
    grid = grid_m
    return {"whole": solve(scene, grid, symmetry=False),
            "half": solve(scene, grid, symmetry=True),
            "baseline": baseline.solve(scene, grid)}, scene, grid


@pytest.mark.parametrize("kind", ["whole", "half", "baseline"])
def test_faces_and_volumes_are_those_of_the_whole_drum(kind, runs):
    by, scene, grid = runs
    res = by[kind]
    mesh = grid.build(scene.geometry)
    assert res.x_faces.shape == (grid.nx + 1,) and res.r_faces.shape == (grid.n_r + 1,)
    np.testing.assert_allclose(res.x_faces, mesh.x_faces, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(res.r_faces, mesh.r_faces)
    np.testing.assert_allclose(res.volumes, mesh.volumes, rtol=1e-14)
    np.testing.assert_array_equal(res.x, 0.5 * (res.x_faces[1:] + res.x_faces[:-1]))
    # the volumes weigh the kept field into the recorded tracer
    assert np.sum(res.volumes * res.final) == pytest.approx(res.mass[-1], rel=1e-12)


def test_consumers_do_not_rebuild_the_mesh(runs, monkeypatch):
    res = runs[0]["half"]

    def refuse(*a, **k):
        raise AssertionError("the mesh was rebuilt")

    monkeypatch.setattr(GridClass, "build", refuse)
    drawn = [figure(res) for figure in (plot.diagram, plot.cross_section, plot.tracer_drift)]
    assert all(fig.axes for fig in drawn)


def test_loaded_result_has_faces_and_volumes(runs, tmp_path):
    res = runs[0]["whole"]
    res.save(tmp_path)
    back = load(tmp_path)
    np.testing.assert_allclose(back.x_faces, res.x_faces, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(back.r_faces, res.r_faces)
    np.testing.assert_allclose(back.volumes, res.volumes, rtol=1e-14)


def test_drift_curve_and_mass_drift(runs):
    res = runs[0]["baseline"]                  # the advective form drifts: a real curve
    curve = res.drift_curve
    assert curve.shape == res.mass_times.shape and curve[0] == 0.0
    np.testing.assert_allclose(curve, res.mass / res.mass[0] - 1, rtol=1e-12, atol=1e-15)
    assert res.mass_drift == np.max(np.abs(curve)) > 1e-8
    assert res.stats["mass_drift"] == res.mass_drift


def test_no_tracer_record_gives_nan(tiny_grid):
    res = solve(Scene(duration=0.1, initial=lambda r, x: 0 * r * x), tiny_grid)
    assert np.all(np.isnan(res.drift_curve)) and np.isnan(res.mass_drift)
    res = solve(Scene(duration=0.1, observe=Observe(mass=False)), tiny_grid)
    assert res.drift_curve.shape == (0,) and np.isnan(res.mass_drift)


def test_result_layer_mask_matches_the_mesh():
    from mol_drum import Geometry, Grid, Observe, Scene, solve
    scene = Scene(geometry=Geometry(surface_thickness=5.0), duration=0.1,
                  observe=Observe(diagram_every=0.05))
    res = solve(scene, Grid(20, 3, 2))
    mesh = res.grid.build(scene.geometry)
    np.testing.assert_array_equal(res.is_surface, mesh.is_surface)
    assert res.r[res.is_surface].min() > scene.geometry.r_boundary > res.r[~res.is_surface].max()
