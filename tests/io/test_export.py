import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import mol_drum
from mol_drum import Grid, Observe, Scene, plot, solve
from mol_drum.io.export import save, snapshot_filenames, write_png, write_run
from mol_drum.io.provenance import DEPENDENCIES
from mol_drum.io.reading import load
from mol_drum.io.runfolder import OutputFolder
from mol_drum.io.scenefile import read_scene_file
from mol_drum.model.velocity import velocity_profiles

#: The PNGs of a run folder, in mol_drum.plot.run_figures order.
FIGURES = ["velocity_profiles.png", "radial_velocity.png", "streamlines.png", "diagram.png",
           "cross_section.png", "tracer_drift.png"]


@pytest.fixture(scope="module")
def result():
    """1 h of the paper scene on 23 x (3 + 2) cells, diagram every 0.1 h, two snapshots."""
    scene = Scene(duration=1.0, observe=Observe(diagram_every=0.1, snapshots=(0.5, 1.0)))
    return solve(scene, Grid(23, 3, 2))


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_csv_tables_re_read_exactly(tmp_path, result):
    files = result.to_csv(tmp_path)
    assert sorted(f.name for f in files) == sorted(
        ["diagram.csv", "cross_section_0.5h.csv", "cross_section_1h.csv", "velocity.csv",
         "mass.csv", "provenance.json"])
    header, table = read_csv(tmp_path / "diagram.csv")
    assert header[0] == "time_h"
    np.testing.assert_array_equal(np.array(header[1:], float), result.x)
    np.testing.assert_array_equal(table[:, 0], result.diagram_times)
    np.testing.assert_array_equal(table[:, 1:], result.diagram)
    for t, name in snapshot_filenames(result.snapshots).items():
        header, table = read_csv(tmp_path / name)
        assert header[0] == "r_mm"
        np.testing.assert_array_equal(np.array(header[1:], float), result.x)
        np.testing.assert_array_equal(table[:, 0], result.r)
        np.testing.assert_array_equal(table[:, 1:], result.snapshots[t])
    header, table = read_csv(tmp_path / "velocity.csv")
    assert header == ["x_mm", "vx_surface_mm_per_h", "vx_inner_mm_per_h",
                      "vr_inner_at_rb_mm_per_h"]
    v = velocity_profiles(result.scene, result.x)
    for col, key in enumerate(["x", "vx_surface", "vx_inner", "vr_inner_at_rb"]):
        np.testing.assert_array_equal(table[:, col], v[key])
    header, table = read_csv(tmp_path / "mass.csv")
    assert header == ["time_h", "total_tracer_mm3"]
    np.testing.assert_array_equal(table, np.column_stack([result.mass_times, result.mass]))


def test_save_load_round_trip(tmp_path, result):
    result.save(tmp_path)
    back = mol_drum.load(tmp_path)
    for name in ("x", "r", "diagram_times", "diagram", "mass_times", "mass"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    assert sorted(back.snapshots) == sorted(result.snapshots)
    for t in result.snapshots:
        np.testing.assert_array_equal(back.snapshots[t], result.snapshots[t])
    for name in ("scene", "grid", "solver", "stats"):
        assert getattr(back, name) == getattr(result, name), name


def test_run_json_records_method_and_cost_and_provenance_the_versions(tmp_path, result):
    write_run(result, tmp_path / "r", figures=False)
    info = json.loads((tmp_path / "r" / "run.json").read_text())
    assert info["grid"] == {"nx": 23, "n_inner": 3, "n_surface": 2}
    assert not {"scheme", "integrator", "rtol", "atol", "method"} & set(info)   # scene.toml's
    assert read_scene_file(tmp_path / "r" / "scene.toml").solver == result.solver
    assert info["stats"]["steps"] == result.stats["steps"] > 0
    assert info["wall_s"] == result.stats["wall_s"]
    record = json.loads((tmp_path / "r" / "provenance.json").read_text())
    assert set(record["versions"]) == {*DEPENDENCIES, "python", "platform"}
    assert record["versions"]["numpy"] == np.__version__
    assert record["what"] == "run" and record["command"] == "python"
    assert set(record["outputs"]) == {p.name for p in (tmp_path / "r").iterdir()} - {
        "provenance.json"}


def test_load_names_what_is_missing(tmp_path):
    with pytest.raises(ValueError, match="result.npz is missing"):
        load(tmp_path)


def test_save_of_a_callable_scene_writes_nothing(tmp_path, result):
    scene = Scene(initial=lambda r, x: 0 * x, duration=1.0,
                  observe=result.scene.observe)
    odd = solve(scene, Grid(23, 3, 2))
    with pytest.raises(ValueError, match="callable"):
        save(odd, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_snapshot_names_stay_unique():
    assert snapshot_filenames([5.0, 0.25]) == {0.25: "cross_section_0.25h.csv",
                                               5.0: "cross_section_5h.csv"}
    names = snapshot_filenames([1.0, 1.0 + 1e-9])
    assert len(set(names.values())) == 2


@pytest.mark.parametrize("function", [f[:-4] for f in FIGURES])
def test_figures_are_figures_with_labels(result, function):
    fig = getattr(plot, function)(result, name="tiny")
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert "(mm" in ax.get_xlabel() or "(h)" in ax.get_xlabel()
    assert ax.get_ylabel()
    assert "tiny" in fig._suptitle.get_text()


@pytest.mark.parametrize("function", ["velocity_profiles", "radial_velocity", "streamlines"])
def test_flow_figures_take_a_scene(function):
    assert "paper" in getattr(plot, function)(Scene.paper())._suptitle.get_text()


def test_run_figures_need_a_result():
    with pytest.raises(ValueError, match="needs a Result"):
        plot.diagram(Scene.paper())


@pytest.mark.slow
def test_write_png_sizes(tmp_path, result):
    from matplotlib.image import imread

    files = write_png(result, tmp_path, dpi=50)
    # the fixture keeps two snapshots: the figures of FIGURES, then one PNG per snapshot
    assert [f.name for f in files] == [*FIGURES, "cross_section_0.5h.png",
                                       "cross_section_1h.png"]
    drawn = plot.run_figures(result, per_snapshot=True)
    for f in files:
        fig = drawn[f.name]
        h, w = imread(f).shape[:2]
        assert (w, h) == tuple(np.round(fig.get_size_inches() * 50).astype(int)), f.name


@pytest.mark.slow
def test_write_png_draws_the_chosen_snapshots(tmp_path, result):
    files = write_png(result, tmp_path, dpi=30, times=[0.5])
    assert "cross_section_0.5h.png" not in [f.name for f in files]     # one time: one panel
    files = write_png(result, tmp_path, dpi=30, times=[0.5], per_snapshot=True)
    assert [f.name for f in files][-1] == "cross_section_0.5h.png"
    with pytest.raises(ValueError, match="snapshot"):
        write_png(result, tmp_path, dpi=30, times=[0.7])


def test_write_run_is_all_or_nothing(tmp_path, result, monkeypatch):
    out = tmp_path / "out"
    write_run(result, out, figures=False)
    before = sorted(p.name for p in out.iterdir())
    with pytest.raises(ValueError, match="--force"):
        write_run(result, out, figures=False)

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr("mol_drum.io.export.write_csv_files", broken)
    with pytest.raises(RuntimeError):
        write_run(result, out, overwrite=True, figures=False)
    assert sorted(p.name for p in out.iterdir()) == before      # old run untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no partial sibling
    with pytest.raises(RuntimeError):
        write_run(result, tmp_path / "new", figures=False)
    assert not (tmp_path / "new").exists()


def test_destination_that_is_not_a_run_is_never_replaced(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="holds no mol_drum output"):
        OutputFolder(tmp_path / "mine", force=True)
    OutputFolder(tmp_path / "empty-or-new")


def test_import_is_light_and_plots_avoid_pyplot():
    code = ("import sys, mol_drum; assert 'matplotlib' not in sys.modules; "
            "from mol_drum import Scene; from mol_drum.io import plot; "
            "plot.streamlines(Scene.paper()); "
            "assert 'matplotlib.pyplot' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.slow
def test_readme_figures_of_a_default_run(tmp_path, paper_default_run):
    """docs/cli.md's "a default run writes N files, X MB" is what a default run writes (±10 %)."""
    import re
    page = (Path(__file__).resolve().parents[2] / "docs" / "cli.md").read_text()
    m = re.search(r"a default run writes (\d+) files,\s+([\d.]+) MB", page)
    assert m, "docs/cli.md no longer states the size of a default run"
    files = write_run(paper_default_run, tmp_path / "run")
    size_mb = sum(f.stat().st_size for f in files) / 1e6
    assert len(files) == int(m[1])
    assert abs(size_mb - float(m[2])) <= 0.1 * float(m[2]), size_mb
