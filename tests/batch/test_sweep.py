"""Sweeps: every engine gives the serial answer bit for bit; failures are records; resume."""

import concurrent.futures as cf
import doctest
import importlib

import numpy as np
import pytest

from mol_drum import Grid, Scene
from mol_drum.analysis.observables import OBSERVABLES
from mol_drum.batch import PointProgress, points_of, sweep

GRID = Grid(40, 3, 2)
# the module, not the function of the same name that mol_drum.batch exports
sweep_module = importlib.import_module("mol_drum.batch.sweeping")
VARY = {"diffusion.surface_axial": [20.0, 40.0], "geometry.surface_thickness": [2.5, 3.6, 5.0]}


@pytest.fixture(scope="module")
def scene():
    return Scene(duration=0.5)


@pytest.fixture(scope="module")
def serial(scene):
    return sweep(scene, VARY, GRID)


def _comparable(s):
    """The sweep's table without the wall and CPU times, as exact text (nan == nan)."""
    header, rows = s.table()
    keep = [k for k, h in enumerate(header) if h not in ("wall_s", "cpu_s")]
    return [header[k] for k in keep], [[repr(row[k]) for k in keep] for row in rows]


def test_serial_sweep_is_the_outer_product(scene, serial):
    assert len(serial) == 6 and not serial.errors
    points = serial.points
    np.testing.assert_array_equal(points["diffusion.surface_axial"], [20, 20, 20, 40, 40, 40])
    np.testing.assert_array_equal(points["geometry.surface_thickness"], [2.5, 3.6, 5.0] * 2)
    obs = serial.observed
    assert set(obs) == set(OBSERVABLES)
    assert np.all(np.isfinite(obs["inner_spacing_ratio"]))
    # more surface diffusion mixes the surface more
    assert np.all(obs["surface_mixing"][3:] > obs["surface_mixing"][:3])


def test_process_pool_equals_serial_bitwise(scene, serial):
    with cf.ProcessPoolExecutor(2) as pool:
        parallel = sweep(scene, VARY, GRID, executor=pool)
    assert _comparable(parallel) == _comparable(serial)


def test_zip_pairs_values(scene):
    s = sweep(scene, {"diffusion.surface_axial": [20.0, 40.0],
                      "geometry.surface_thickness": [2.5, 5.0]}, GRID, zip=True)
    assert len(s) == 2
    assert s.points_list == [{"diffusion.surface_axial": 20.0, "geometry.surface_thickness": 2.5},
                             {"diffusion.surface_axial": 40.0, "geometry.surface_thickness": 5.0}]


def _fail_at_40(result):
    if result.scene.diffusion.surface_axial == 40.0:
        raise ValueError("observer refuses D = 40")
    return {"drift": result.mass_drift}


def test_invalid_point_is_recorded_and_the_rest_complete(scene):
    vary = {"diffusion.surface_axial": [20.0, 30.0, 40.0],
            "geometry.surface_thickness": [3.6, 25.0]}     # 25 mm > r_s - r_i: invalid
    with cf.ProcessPoolExecutor(2) as pool:
        s = sweep(scene, vary, GRID, executor=pool, measure=_fail_at_40)
    bad = {i for i, p in enumerate(s.points_list)
           if p["geometry.surface_thickness"] == 25.0 or p["diffusion.surface_axial"] == 40.0}
    assert set(s.errors) == bad
    assert all(e.type in ("ValueError", "ParameterError") for e in s.errors.values())
    assert "surface_thickness" in s.errors[1].message
    assert "refuses" in s.errors[4].message                 # raised on a worker
    done = [i for i in range(len(s)) if i not in bad]
    assert all(np.isfinite(s.observed["drift"][i]) for i in done)
    assert np.all(np.isnan(s.observed["drift"][sorted(bad)]))


def test_resume_solves_only_missing_points(scene, serial, tmp_path, monkeypatch):
    first = {"diffusion.surface_axial": [20.0], "geometry.surface_thickness": [2.5, 3.6, 5.0]}
    sweep(scene, first, GRID, out=tmp_path)
    files = sorted(tmp_path.glob("point-*.json"))
    assert len(files) == 3
    files[0].write_text("{not json")                        # a corrupt point is recomputed
    calls = []
    real = sweep_module.solve
    monkeypatch.setattr(sweep_module, "solve", lambda *a, **k: calls.append(1) or real(*a, **k))
    again = sweep(scene, VARY, GRID, out=tmp_path)
    assert len(calls) == 4 and again.stats["solved"] == 4 and again.stats["reused"] == 2
    assert _comparable(again) == _comparable(serial)
    calls.clear()
    third = sweep(scene, VARY, GRID, out=tmp_path)
    assert calls == [] and third.stats["reused"] == 6


def test_store_key_follows_the_grid(scene, tmp_path):
    sweep(scene, {"diffusion.surface_axial": [20.0]}, GRID, out=tmp_path)
    s = sweep(scene, {"diffusion.surface_axial": [20.0]}, Grid(40, 3, 3), out=tmp_path)
    assert s.stats["solved"] == 1 and len(list(tmp_path.glob("point-*.json"))) == 2


def test_kept_results_and_their_store(scene, tmp_path):
    s = sweep(scene, {"diffusion.surface_axial": [20.0, 40.0]}, GRID, measure="result",
              out=tmp_path)
    assert [r.scene.diffusion.surface_axial for r in s.results] == [20.0, 40.0]
    again = sweep(scene, {"diffusion.surface_axial": [20.0, 40.0]}, GRID, measure="result",
                  out=tmp_path)
    assert again.stats["solved"] == 0
    np.testing.assert_array_equal(again.results[1].diagram, s.results[1].diagram)
    assert again.observed["surface_mixing"][1] == s.observed["surface_mixing"][1]


def test_grid_by_spacing_keeps_cell_sizes(scene):
    s = sweep(scene, {"geometry.surface_thickness": [2.0, 4.0]}, (8.625, 5.0, 1.0),
              measure="result")
    assert [r.grid.n_surface for r in s.results] == [2, 4]
    assert all(r.grid.nx == 40 for r in s.results)


@pytest.mark.parametrize("vary, names", [
    ({"diffusion.nonsense": [1.0]}, ["diffusion.nonsense"]),
    ({"flow.A[9]": [1.0], "duration": 3.0}, ["flow.A[9]", "duration"]),
    ({"diffusion.surface_axial": []}, ["diffusion.surface_axial"]),
    ({"diffusion.surface_axial": "20"}, ["diffusion.surface_axial"]),
    ({}, ["vary"]),
])
def test_bad_vary_is_a_value_error_naming_it(scene, vary, names):
    with pytest.raises(ValueError) as info:
        points_of(scene, vary)
    for name in names:
        assert name in str(info.value)


def test_zip_of_unequal_lengths(scene):
    with pytest.raises(ValueError,
                       match="diffusion.surface_axial: 2.*geometry.surface_thickness: 3"):
        points_of(scene, VARY, zip=True)


def test_csv_and_plot(serial, tmp_path, capsys):
    path = serial.to_csv(tmp_path / "s.csv")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("index,diffusion.surface_axial,geometry.surface_thickness,")
    assert len(lines) == 7
    ratio = float(lines[1].split(",")[3])
    assert ratio == serial.observed["inner_spacing_ratio"][0]
    fig = serial.plot()
    heat = [a for a in fig.axes if a.get_images()]                 # heat maps for two paths
    physics = sum(not o.cost for o in OBSERVABLES.values())         # one map per observable
    assert len(heat) == physics and "tracer_drift" not in {a.get_title() for a in heat}
    one = sweep(Scene(duration=0.5), {"diffusion.surface_axial": [20.0, 40.0]}, GRID,
                progress=PointProgress())
    assert len(one.plot(["surface_mixing"]).axes[0].lines) == 1
    assert "2/2 done, 0 failed, 0 remaining" in capsys.readouterr().err


def test_module_example_runs():
    failures, tried = doctest.testmod(sweep_module, verbose=False)[:2]
    assert tried > 0 and failures == 0
