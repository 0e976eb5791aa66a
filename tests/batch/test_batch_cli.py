"""``python -m mol_drum sweep`` end to end on a tiny grid (the standalone main)."""

import csv
import json

import pytest

from mol_drum import Observe, Scene
from mol_drum.batch import sweep
from mol_drum.batch.cli import main, parse_vary
from mol_drum.io.scenefile import write_scene_file

SCENE = Scene(duration=0.5, observe=Observe(diagram_every=0.05))


@pytest.fixture
def scene_file(tmp_path, grid_s):
    path = tmp_path / "tiny.toml"
    write_scene_file(path, SCENE, grid_s, name="tiny")
    return path


@pytest.mark.slow
def test_cli_sweep_with_two_workers(tmp_path, scene_file, capsys, grid_s):
    out = tmp_path / "sw"
    status = main([str(scene_file), "--vary", "diffusion.surface_axial=20:40:3",
                   "--vary", "geometry.surface_thickness=3.6,25", "--workers", "2",
                   "--out", str(out), "--runs"])
    assert status == 1                                   # thickness 25 mm is out of range
    captured = capsys.readouterr()
    assert "6/6 done, 3 failed, 0 remaining" in captured.err
    assert sorted(p.name for p in out.iterdir()) == [
        "provenance.json", "runs", "scene.toml", "sweep.csv", "sweep.json", "sweep.png"]
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["0000", "0002", "0004"]
    with open(out / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["diffusion.surface_axial"]) for r in rows] == [20, 20, 30, 30, 40, 40]
    assert ["surface_thickness" in r["error"] for r in rows] == [False, True] * 3
    # the same numbers as the Python API, serially
    ref = sweep(SCENE, {"diffusion.surface_axial": [20.0, 30.0, 40.0],
                        "geometry.surface_thickness": [3.6]}, grid_s)
    got = [float(r["surface_mixing"]) for r in rows[::2]]
    assert got == ref.observed["surface_mixing"].tolist()
    info = json.loads((out / "sweep.json").read_text())
    assert info["engine"] == "2 processes" and info["stats"]["failed"] == 3
    assert info["grid"] == {"nx": 40, "n_inner": 3, "n_surface": 2}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no leftovers


def test_cli_refuses_foreign_folder_and_keeps_it(tmp_path, scene_file, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main([str(scene_file), "--vary", "diffusion.surface_axial=20", "--out",
                 str(out), "--quiet", "--force"]) == 2
    assert "holds no mol_drum output" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "keep me"


@pytest.mark.slow
def test_cli_force_replaces_previous_sweep(tmp_path, scene_file):
    out = tmp_path / "sw"
    args = [str(scene_file), "--vary", "diffusion.surface_axial=20", "--out", str(out),
            "--quiet"]
    assert main(args) == 0
    assert main(args) == 2
    assert main([*args, "--force", "--spacing", "8.625,5,1"]) == 0
    assert json.loads((out / "sweep.json").read_text())["grid"] == {
        "spacing_mm": [8.625, 5.0, 1.0]}


@pytest.mark.slow
def test_cli_force_keeps_a_users_file_in_a_previous_sweep(tmp_path, scene_file, capsys):
    """--force replaces only what a sweep wrote (as run --force does): a note the user put
    in the previous sweep folder, or into one of its run folders, makes it refuse."""
    out = tmp_path / "sw"
    args = [str(scene_file), "--vary", "diffusion.surface_axial=20", "--out", str(out),
            "--quiet", "--runs"]
    assert main(args) == 0
    (out / "runs" / "0000" / "my_fit.txt").write_text("keep me")
    (out / "notes.txt").write_text("keep me too")
    capsys.readouterr()
    assert main([*args, "--force"]) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and "runs/0000/my_fit.txt" in err
    assert (out / "notes.txt").read_text() == "keep me too"
    assert (out / "runs" / "0000" / "my_fit.txt").read_text() == "keep me"
    (out / "notes.txt").unlink()
    (out / "runs" / "0000" / "my_fit.txt").unlink()
    assert main([*args, "--force"]) == 0                  # a sweep's own files: replaced
    assert sorted(p.name for p in out.iterdir()) == [
        "provenance.json", "runs", "scene.toml", "sweep.csv", "sweep.json", "sweep.png"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no leftovers


@pytest.mark.parametrize("spec, message", [
    ("diffusion.surface_axial", "PATH=a:b:n"),
    ("diffusion.surface_axial=1:2", "a:b:n needs"),
    ("diffusion.surface_axial=1:2:x", "a:b:n needs"),
    ("diffusion.surface_axial=1:2:0", "a:b:n needs"),
])
def test_bad_vary_spec_is_named(spec, message):
    with pytest.raises(ValueError, match=message) as info:
        parse_vary([spec])
    assert spec in str(info.value)


def test_parse_vary_values():
    vary = parse_vary(["a.b=20:60:3", "c.d=1,2.5,harmonic"])
    assert vary == {"a.b": [20.0, 40.0, 60.0], "c.d": [1, 2.5, "harmonic"]}


def test_cli_unknown_path_exits_2(tmp_path, scene_file, capsys):
    assert main([str(scene_file), "--vary", "diffusion.nonsense=1,2", "--out",
                 str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "diffusion.nonsense" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_cli_store_resumes(tmp_path, scene_file):
    args = [str(scene_file), "--vary", "diffusion.surface_axial=20:40:3", "--quiet",
            "--store", str(tmp_path / "store")]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    stats = json.loads((tmp_path / "b" / "sweep.json").read_text())["stats"]
    assert stats["solved"] == 0 and stats["reused"] == 3
    assert (tmp_path / "a" / "sweep.csv").read_text().splitlines()[1].split(",")[:4] == \
        (tmp_path / "b" / "sweep.csv").read_text().splitlines()[1].split(",")[:4]


def test_cli_tie_keeps_a_path_equal_to_the_varied_one(tmp_path, scene_file):
    from mol_drum.io.scenefile import read_scene_file

    out = tmp_path / "tied"
    status = main([str(scene_file), "--vary", "diffusion.surface_axial=20,30", "--tie",
                   "diffusion.surface_radial=diffusion.surface_axial", "--grid", "11,2,1",
                   "--out", str(out), "--runs", "--quiet"])
    assert status == 0
    radial = [read_scene_file(out / "runs" / k / "scene.toml").scene.diffusion.surface_radial
              for k in ("0000", "0001")]
    assert radial == [20.0, 30.0]
    info = json.loads((out / "sweep.json").read_text())
    assert info["tie"] == {"diffusion.surface_radial": "diffusion.surface_axial"}
    assert main([str(scene_file), "--vary", "diffusion.surface_axial=20", "--tie",
                 "diffusion.surface_axial=diffusion.surface_radial", "--out",
                 str(tmp_path / "bad"), "--quiet"]) == 2


#: ``python -m mol_drum ARGS``, sending itself SIGTERM once the store holds two points.
TERM_AFTER_TWO = """
import os, signal, sys
import mol_drum.batch.store as store
real_put = store.PointStore.put
count = [0]
def put(self, *a, **k):
    real_put(self, *a, **k)
    count[0] += 1
    if count[0] == 2:
        os.kill(os.getpid(), signal.SIGTERM)
store.PointStore.put = put
from mol_drum.__main__ import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_sigterm_during_a_pool_sweep_stores_the_finished_points(tmp_path, scene_file, child):
    """N11: SIGTERM was reported as "interrupted", exit 130, after the pool had drained; the
    points that had finished in the meantime were dropped."""
    import subprocess
    import sys

    args = ["sweep", str(scene_file), "--vary", "diffusion.surface_axial=10:60:8",
            "--workers", "2", "--quiet", "--store", "st", "--out", "o"]
    proc = subprocess.run([sys.executable, "-c", TERM_AFTER_TWO, *args], cwd=tmp_path,
                          capture_output=True, timeout=120, **child)
    assert proc.returncode == 143, proc.stderr
    assert proc.stderr.startswith("mol_drum: terminated; nothing written to --out")
    assert "--store st" in proc.stderr and "Traceback" not in proc.stderr
    assert len(list((tmp_path / "st").glob("point-*.json"))) >= 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["st", "tiny.toml"]


@pytest.mark.slow
def test_a_killed_sweeps_hidden_folder_is_removed_by_the_next(tmp_path, scene_file, capsys):
    """N11: a SIGKILLed sweep's hidden folder (with runs/) stayed; sweeps never cleaned up."""
    import subprocess
    import sys

    from mol_drum.io.runfolder import hidden_path

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    fields = hidden_path(tmp_path / "skw", "partial").name.split("-")
    fields[4] = dead
    stale = tmp_path / "-".join(fields)
    (stale / "runs" / "0000").mkdir(parents=True)
    (stale / "sweep.csv").write_text("half")
    assert main([str(scene_file), "--vary", "diffusion.surface_axial=20", "--quiet",
                 "--out", str(tmp_path / "skw")]) == 0
    assert stale.name in capsys.readouterr().err and not stale.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["skw", "tiny.toml"]
