"""Bad sweep specifications are refused before the first point (reliability-2 N13, N17,
N18): one ValueError naming the parameter, no point solved; the CLI exits 2 at once."""

import concurrent.futures as cf
import importlib
import time

import pytest

from mol_drum import Grid, Observe, Scene
from mol_drum.batch import spec, sweep
from mol_drum.batch.cli import main, parse_vary
from mol_drum.batch.spec import MAX_POINTS, check_sweep, grid_for, plan_sweep, sweep_memory
from mol_drum.batch.sweeping import run_plan

sweep_module = importlib.import_module("mol_drum.batch.sweeping")
GRID = Grid(40, 3, 2)
ONE = {"diffusion.surface_axial": [20.0, 40.0]}


@pytest.fixture
def no_solve(monkeypatch):
    calls = []
    monkeypatch.setattr(sweep_module, "solve", lambda *a, **k: calls.append(a))
    return calls


@pytest.mark.parametrize("vary, grid, options, name", [
    (ONE, (0.0, 0.0, 0.0), {}, "dx"),
    (ONE, (float("nan"), 1.0, 1.0), {}, "dx"),
    (ONE, (1.0, -1.0, 1.0), {}, "dr_inner"),
    (ONE, (1.0, 1.0, "1"), {}, "dr_surface"),
    (ONE, (1e-6, 1.0, 1.0), {}, "this sweep needs"),            # 10^8 cells per point
    (ONE, "bogus", {}, "grid"),
    (ONE, (1.0, 1.0), {}, "grid"),
    (ONE, GRID, {"scheme": "bogus"}, "scheme"),
    (ONE, GRID, {"integrator": "bogus"}, "integrator"),
    (ONE, GRID, {"foo": 1}, "foo"),
    (ONE, GRID, {"rtol": "1e-3"}, "rtol"),
    (ONE, GRID, {"atol": 2.0}, "atol"),
    (ONE, GRID, {"symmetry": 1}, "symmetry"),
    (ONE, GRID, {"zip": "yes"}, "zip"),
    (ONE, GRID, {"executor": 5}, "executor"),
    (ONE, GRID, {"progress": object()}, "progress"),
    (ONE, GRID, {"measure": 5}, "measure"),
    (ONE, GRID, {"out": 3.5}, "out"),
    ({"initial.count": [1.5, 2]}, GRID, {}, "initial.count = 1.5"),
    ({"diffusion.interface": ["harmonic", "bogus"]}, GRID, {}, "diffusion.interface = 'bogus'"),
    ({"diffusion.surface_axial": ["20", 40.0]}, GRID, {}, "diffusion.surface_axial = '20'"),
    ({"flow.A[0]": [True, 20.0]}, GRID, {}, "flow.A[0] = True"),
    ({"a": range(100_000), "b": range(100_000)}, GRID, {}, "10,000,000,000 points"),
    ({"diffusion.surface_axial": range(MAX_POINTS + 1)}, GRID, {}, "vary gives"),
])
def test_bad_specification_refused_before_any_point(no_solve, vary, grid, options, name):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=name.replace("[", r"\[").replace("(", r"\(")):
        sweep(Scene(duration=0.1), vary, grid, **options)
    assert no_solve == [] and time.perf_counter() - start < 5


def test_value_out_of_range_in_some_points_stays_a_point_failure(no_solve):
    """A thickness out of range for one gap may fit another: not refused up front."""
    vary = {"geometry.r_outer": [40.0, 60.0], "geometry.surface_thickness": [3.6, 25.0]}
    s = sweep(Scene(duration=0.1), vary, GRID, measure=lambda r: {})
    assert len(no_solve) == 3 and "surface_thickness" in s.errors[1].message


def test_a_sweep_expands_its_points_once_into_the_plan_it_runs(no_solve, monkeypatch):
    """F6: check_sweep expanded every point and sweep expanded them again."""
    calls = []
    expand = spec.points_of
    monkeypatch.setattr(spec, "points_of", lambda *a: calls.append(a) or expand(*a))
    vary = {"geometry.surface_thickness": [3.6, 25.0], "diffusion.surface_axial": [20.0]}
    sweep(Scene(duration=0.1), vary, (1.0, 1.0, 0.5), measure=lambda r: {})
    assert len(calls) == 1
    plan = plan_sweep(Scene(duration=0.1), vary, (1.0, 1.0, 0.5), measure=lambda r: {},
                      tie={"diffusion.surface_radial": "diffusion.surface_axial"})
    assert len(calls) == 2 and plan.names == tuple(vary) and len(plan.tasks) == 2
    scene, grid = plan.tasks[0]
    assert scene.diffusion.surface_radial == 20.0                  # the tie applied
    assert grid == Grid.from_spacing(scene.geometry, 1.0, 1.0, 0.5)
    assert "surface_thickness" in plan.tasks[1].message              # invalid: a failure
    s = run_plan(plan)
    assert len(no_solve) == 2 and s.errors[1] is plan.tasks[1] and s.stats["points"] == 2
    assert check_sweep(Scene(duration=0.1), vary) is None and len(calls) == 3
    with pytest.warns(DeprecationWarning, match="measure"), pytest.raises(ValueError,
                                                                          match="measure"):
        check_sweep(Scene(duration=0.1), vary, observe=5)


def test_whole_sweep_memory_counts_workers_table_and_kept_results():
    scene = Scene(duration=1.0, observe=Observe(diagram_every=0.001))
    points = [{"diffusion.surface_axial": float(v)} for v in range(1, 1001)]
    from mol_drum.batch.store import resolve_options

    options = resolve_options({})
    serial = sweep_memory(scene, points, GRID, grid_for, options, {})
    with cf.ThreadPoolExecutor(4) as pool:
        four = sweep_memory(scene, points, GRID, grid_for, options, {}, executor=pool)
    kept = sweep_memory(scene, points, GRID, grid_for, options, {}, observe="result")
    point = serial.solver["points being solved"][0]
    assert four.solver["points being solved"][0] == 4 * point
    assert serial.records["sweep table"][0] >= 1000 * 1400          # measured 1.4 KB/point
    rows = 1001 * (GRID.nx + 3) * 8
    assert kept.records["kept Results"][0] >= 1000 * rows


@pytest.mark.parametrize("spec, words", [
    ("diffusion.surface_axial=1:inf:3", "finite"),
    ("diffusion.surface_axial=nan:1:3", "finite"),
    ("diffusion.surface_axial=1:2:100000000000", "n = 100000000000"),
])
def test_cli_ranges_checked_before_they_are_built(spec, words):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=words):
        parse_vary([spec])
    assert time.perf_counter() - start < 1


@pytest.mark.parametrize("args", [
    ["--spacing", "0,0,0"], ["--spacing", "nan,1,1"], ["--spacing", "1e-6,1,1"],
    ["--vary", "diffusion.interface=harmonic,bogus"], ["--vary", "initial.count=1.5,2"],
    ["--vary", "flow.A[0]=1:inf:3"],
    ["--vary", "diffusion.inner_axial=1:2:100000", "--vary", "diffusion.surface_axial=1:2:100000"],
])
def test_cli_refuses_at_once(tmp_path, capsys, no_solve, args):
    vary = [] if "--vary" in args else ["--vary", "diffusion.surface_axial=20,40"]
    start = time.perf_counter()
    assert main([*vary, *args, "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert time.perf_counter() - start < 10 and no_solve == []
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mol_drum: error:")
    assert not (tmp_path / "o").exists()
