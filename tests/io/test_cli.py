import csv
import json

import numpy as np
import pytest
from matplotlib.image import imread

from mol_drum import Grid, Scene, load, plot, solve
from mol_drum.io.cli import main
from mol_drum.io.scenefile import read_scene_file
from mol_drum.numerics.method import Solver

COARSE = ["--grid", "23,3,2", "--quiet"]
QUICK = [*COARSE, "--no-figures"]          # for the tests that do not look at figures
#: The PNGs of a run folder, in mol_drum.plot.run_figures order.
FIGURES = ["velocity_profiles.png", "radial_velocity.png", "streamlines.png", "diagram.png",
           "cross_section.png", "tracer_drift.png"]
CSVS = ["diagram.csv", "cross_section_5h.csv", "velocity.csv", "mass.csv"]
SAVED = ["result.npz", "scene.toml", "run.json", "provenance.json"]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """Every test runs in its own folder (the default output is ./mol_drum_out)."""
    monkeypatch.chdir(tmp_path)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_run_prints_summary(capsys):
    assert main(["run", *QUICK]) == 0
    out = capsys.readouterr().out
    assert "115 unknowns" in out and "drift" in out


def test_bad_grid_exits_nonzero(capsys):
    assert main(["run", "--grid", "0,3,2", "--quiet", "--no-figures"]) != 0
    assert "nx" in capsys.readouterr().err


@pytest.mark.slow
def test_run_end_to_end(tmp_path, capsys):
    out = tmp_path / "run1"
    assert main(["run", *COARSE, "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    assert str(out) in summary and "steps" in summary and "drift" in summary
    assert sorted(p.name for p in out.iterdir()) == sorted(CSVS + SAVED + list(FIGURES))

    reference = solve(Scene.paper(), Grid(23, 3, 2))
    header, table = read_csv(out / "diagram.csv")
    np.testing.assert_array_equal(np.array(header[1:], float), reference.x)
    np.testing.assert_array_equal(table[:, 0], reference.diagram_times)
    np.testing.assert_allclose(table[:, 1:], reference.diagram, rtol=0, atol=1e-12)
    _, table = read_csv(out / "cross_section_5h.csv")
    np.testing.assert_array_equal(table[:, 0], reference.r)
    np.testing.assert_allclose(table[:, 1:], reference.final, rtol=0, atol=1e-12)
    _, table = read_csv(out / "mass.csv")
    np.testing.assert_allclose(table[:, 1], reference.mass, rtol=1e-13)
    _, table = read_csv(out / "velocity.csv")
    assert table.shape == (23, 4)

    saved = load(out)           # the CSVs are exactly the saved arrays
    np.testing.assert_array_equal(read_csv(out / "diagram.csv")[1][:, 1:], saved.diagram)

    for name in FIGURES:
        h, w = imread(out / name).shape[:2]
        size = getattr(plot, name[:-4])(saved).get_size_inches() * 150
        assert (w, h) == tuple(np.round(size).astype(int)), name

    spec = read_scene_file(out / "scene.toml")
    assert spec.scene == Scene.paper() and spec.grid == Grid(23, 3, 2)
    assert spec.solver == Solver() and spec.name == "paper"
    info = json.loads((out / "run.json").read_text())
    record = json.loads((out / "provenance.json").read_text())
    assert info["unknowns"] == 115 and record["versions"]["scikit-sundae"]
    assert record["command"] == "run" and record["argv"][3:5] == ["run", *COARSE[:1]]


def test_rerun_from_its_own_scene_file_reproduces_the_diagram(tmp_path):
    assert main(["run", "--quiet", "--no-figures", "--grid", "23,3,2", "--out", "a"]) == 0
    assert main(["run", "a/scene.toml", "--quiet", "--no-figures", "--out", "b"]) == 0
    assert (tmp_path / "a" / "diagram.csv").read_text() == \
        (tmp_path / "b" / "diagram.csv").read_text()
    assert json.loads((tmp_path / "b" / "run.json").read_text())["grid"]["nx"] == 23


def test_flags_override_the_scene_file(tmp_path):
    (tmp_path / "s.toml").write_text("duration = 0.5\n[grid]\nnx = 23\nn_inner = 3\n"
                                     "n_surface = 2\n[solver]\nscheme = 'central'\n"
                                     "rtol = 1e-5\n")
    assert main(["run", "s.toml", "--quiet", "--no-figures", "--grid", "11,2,1",
                 "--scheme", "upwind", "--out", "o"]) == 0
    info = json.loads((tmp_path / "o" / "run.json").read_text())
    assert info["grid"] == {"nx": 11, "n_inner": 2, "n_surface": 1}
    solver = read_scene_file(tmp_path / "o" / "scene.toml").solver
    assert solver.scheme == "upwind" and solver.rtol == 1e-5
    assert info["duration_h"] == 0.5
    assert read_scene_file(tmp_path / "o" / "scene.toml").name == "s"


def test_existing_run_needs_force(tmp_path, capsys):
    args = ["run", *QUICK, "--out", "o"]
    assert main(args) == 0
    first = (tmp_path / "o" / "run.json").read_text()
    capsys.readouterr()
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "o" / "run.json").read_text() == first
    assert main([*args, "--force"]) == 0
    assert (tmp_path / "o" / "run.json").read_text() != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


@pytest.mark.parametrize("text, key", [
    ("[diffusion]\nsurface_axial = 30.0\ncolour = 'red'\n", "diffusion.colour"),
    ("[geometry]\nlength = '345'\n", "geometry.length"),
    ("[diffusion]\nsurface_axial = -30.0\n", "diffusion.surface_axial"),
])
def test_bad_scene_file_runs_nothing(tmp_path, capsys, text, key):
    (tmp_path / "bad.toml").write_text(text)
    assert main(["run", "bad.toml", *QUICK, "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert key in err and "bad.toml" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_missing_scene_file(capsys):
    assert main(["run", "nope.toml", *QUICK]) == 2
    assert "nope.toml" in capsys.readouterr().err


def test_scene_command_writes_the_paper_scene(tmp_path, capsys):
    assert main(["scene", "my.toml"]) == 0
    assert read_scene_file(tmp_path / "my.toml").scene == Scene.paper()
    # no name in the file: a run of an edited copy is titled by its file name, not "paper"
    assert read_scene_file(tmp_path / "my.toml").name is None
    assert main(["scene", "my.toml"]) == 2
    assert main(["scene"]) == 0
    assert "[diffusion]" in capsys.readouterr().out


@pytest.mark.slow
def test_plot_picks_snapshot_times_and_higher_commands_are_wired(tmp_path, capsys):
    from mol_drum.__main__ import main as front_door
    scene = tmp_path / "s.toml"
    scene.write_text("duration = 1.0\n[observe]\ndiagram_every = 0.1\nsnapshots = [0.5, 1.0]\n")
    assert main(["run", str(scene), "--grid", "23,3,2", "--out", "o", "--quiet"]) == 0
    names = {p.name for p in (tmp_path / "o").iterdir()}
    assert {"cross_section_0.5h.png", "cross_section_1h.png"} <= names   # every snapshot
    (tmp_path / "o" / "cross_section_0.5h.png").unlink()
    assert main(["plot", "o", "--t", "1"]) == 0
    assert not (tmp_path / "o" / "cross_section_0.5h.png").exists()
    assert main(["plot", "o", "--t", "0.7"]) == 2                        # not a snapshot
    assert front_door(["compare", "o", "o"]) == 0
    assert "rel. L2" in capsys.readouterr().out
    assert front_door(["movie", "o", "--out", "m.gif"]) == 0 and (tmp_path / "m.gif").stat().st_size
    for command, option in (("sweep", "--vary"), ("fit", "--free"), ("fit", "--dask"),
                            ("track", "--x-mm")):
        with pytest.raises(SystemExit):
            front_door([command, "--help"])
        assert option in capsys.readouterr().out


@pytest.mark.slow
def test_plot_command_redraws_figures(tmp_path):
    assert main(["run", *QUICK, "--out", "o"]) == 0
    assert not (tmp_path / "o" / "diagram.png").exists()
    assert main(["plot", "o"]) == 0
    assert all((tmp_path / "o" / name).is_file() for name in FIGURES)


def test_plot_refuses_figures_that_cannot_fit_before_drawing(tmp_path, capsys, monkeypatch):
    """plot counts its figures as run does (reliability-2 N17): refused in one line, with
    every file of the folder as it was."""
    import mol_drum.io.plot as plot_module
    import mol_drum.run.budget as budget

    scene = tmp_path / "s.toml"
    scene.write_text("duration = 1.0\n[observe]\ndiagram_every = 0.01\n")
    assert main(["run", str(scene), "--grid", "23,3,2", "--out", "o", "--quiet"]) == 0
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "o").iterdir()}
    parts = budget.estimate_figures(101, 23, 5, 1)
    need = budget.MemoryEstimate(output=parts).total
    monkeypatch.setattr(budget, "available_memory", lambda: need - 1)
    monkeypatch.setattr(plot_module, "run_figures",
                        lambda *a, **k: pytest.fail("drew before the check"))
    capsys.readouterr()
    assert main(["plot", "o"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "these figures need" in err[0]
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "o").iterdir()} == before
    monkeypatch.setattr(budget, "available_memory", lambda: need)     # just enough
    monkeypatch.setattr(plot_module, "run_figures", lambda *a, **k: {})
    assert main(["plot", "o"]) == 0
