"""Run folders keep a user's files: --force replaces only a run's own files, links are
followed, destinations are checked before any work, stale hidden folders are cleaned up."""

import json
import os
import subprocess
import sys

import pytest

from mol_drum import Observe, Scene, solve
from mol_drum.io.cli import main
from mol_drum.io.export import load, write_run
from mol_drum.io.runfolder import check_destination, is_run_file, remove_stale

QUICK = ["--grid", "11,2,1", "--quiet", "--no-figures"]


@pytest.fixture(scope="module")
def result(grid_xs):
    scene = Scene(duration=0.2, observe=Observe(diagram_every=0.05))
    return solve(scene, grid_xs)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def hidden(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_run_file_names():
    assert is_run_file("cross_section_0.25h.csv") and is_run_file("run.json")
    assert not is_run_file("my_notes.txt") and not is_run_file("cross_section.csv")


def test_force_never_deletes_a_user_file(tmp_path, result):
    write_run(result, tmp_path / "r1", figures=False)
    (tmp_path / "r1" / "my_notes.txt").write_text("mine")
    before = (tmp_path / "r1" / "run.json").read_text()
    with pytest.raises(ValueError, match="my_notes.txt"):
        write_run(result, tmp_path / "r1", overwrite=True, figures=False)
    assert (tmp_path / "r1" / "my_notes.txt").read_text() == "mine"
    assert (tmp_path / "r1" / "run.json").read_text() == before
    assert hidden(tmp_path) == []


def test_force_from_the_command_line_keeps_user_files_and_folders(tmp_path, capsys):
    assert main(["run", *QUICK, "--out", "r1"]) == 0
    (tmp_path / "r1" / "post").mkdir()
    (tmp_path / "r1" / "post" / "fig.png").write_text("mine")
    capsys.readouterr()
    assert main(["run", *QUICK, "--out", "r1", "--force"]) == 2
    err = capsys.readouterr().err
    assert "post" in err and "r1" in err and "Traceback" not in err
    assert (tmp_path / "r1" / "post" / "fig.png").read_text() == "mine"


def test_force_replaces_a_run_that_holds_only_run_files(tmp_path, result):
    write_run(result, tmp_path / "r1", figures=False)
    first = json.loads((tmp_path / "r1" / "run.json").read_text())["created"]
    write_run(result, tmp_path / "r1", overwrite=True, figures=False)
    assert load(tmp_path / "r1").diagram.shape == result.diagram.shape
    assert json.loads((tmp_path / "r1" / "run.json").read_text())["created"] >= first
    assert hidden(tmp_path) == []


def test_force_onto_a_link_replaces_the_target_and_keeps_the_link(tmp_path, result):
    write_run(result, tmp_path / "real", figures=False)
    os.symlink(tmp_path / "real", tmp_path / "link")
    (tmp_path / "real" / "run.json").write_text(
        (tmp_path / "real" / "run.json").read_text().replace('"success": true',
                                                            '"success": true, "old": 1'))
    write_run(result, tmp_path / "link", overwrite=True, figures=False)
    assert (tmp_path / "link").is_symlink()
    assert "old" not in json.loads((tmp_path / "real" / "run.json").read_text())
    assert hidden(tmp_path) == []


@pytest.fixture
def no_solve(monkeypatch):
    """The destination must be refused before any solving."""
    def solve_(*args, **kwargs):
        raise AssertionError("solve was called although the destination is unusable")
    monkeypatch.setattr("mol_drum.io.cli.solve", solve_)


@pytest.mark.parametrize("setup, out, words", [
    (lambda d: (d / "afile").write_text("x"), "afile/sub", ["afile/sub", "is a file"]),
    (lambda d: None, ".", ["current folder", "--out run1"]),
    (lambda d: None, "", ["empty"]),
])
def test_unusable_destination_is_refused_before_solving(tmp_path, capsys, no_solve, setup,
                                                        out, words):
    setup(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["run", *QUICK, "--out", out]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert ".partial" not in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_force_into_the_current_run_folder_is_refused_before_solving(tmp_path, capsys,
                                                                     monkeypatch):
    assert main(["run", *QUICK, "--out", "r1"]) == 0
    monkeypatch.chdir(tmp_path / "r1")
    monkeypatch.setattr("mol_drum.io.cli.solve", lambda *a, **k: pytest.fail("solved"))
    assert main(["run", *QUICK, "--out", ".", "--force"]) == 2
    assert "current folder" in capsys.readouterr().err
    assert (tmp_path / "r1" / "run.json").is_file()


def test_unwritable_parent_is_refused_before_solving_naming_the_users_folder(
        tmp_path, capsys, no_solve, monkeypatch):
    import errno
    import pathlib

    (tmp_path / "ro").mkdir()
    real_mkdir = pathlib.Path.mkdir

    def mkdir(self, *args, **kwargs):    # a read-only file system (root ignores chmod)
        if self.parent == tmp_path / "ro":
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "mkdir", mkdir)
    assert main(["run", *QUICK, "--out", "ro/run"]) == 2
    err = capsys.readouterr().err
    assert "ro/run" in err and "Read-only file system" in err and ".probe" not in err


def test_a_result_that_cannot_be_written_is_rescued(tmp_path, capsys, monkeypatch):
    import mol_drum.io.cli as cli

    real = cli.write_run
    calls = []

    def failing_once(result, folder, **kwargs):
        calls.append(folder)
        if len(calls) == 1:
            raise OSError("could not write the run into r1: No space left on device")
        return real(result, folder, **kwargs)

    monkeypatch.setattr(cli, "write_run", failing_once)
    assert main(["run", *QUICK, "--out", "r1"]) == 1
    err = capsys.readouterr().err
    rescued = calls[1]
    assert str(rescued) in err and "No space left" in err
    assert load(rescued).diagram.size > 0 and not (tmp_path / "r1").exists()


def test_grid_with_a_leading_minus_is_checked_not_taken_for_an_option(capsys):
    assert main(["run", "--grid", "-1,4,3", "--quiet", "--no-figures"]) == 2
    assert "nx" in capsys.readouterr().err


def test_stale_hidden_folders_of_dead_processes_are_removed(tmp_path, result, capsys):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    write_run(result, tmp_path / "r1", figures=False)
    stale = tmp_path / f".r1.partial-{dead}-0123abcd"
    stale.mkdir()
    (stale / "result.npz").write_bytes(b"half")
    alive = tmp_path / f".r1.partial-{os.getppid()}-0123abcd"   # a live process: kept
    alive.mkdir()
    assert main(["run", *QUICK, "--out", "r1", "--force"]) == 0
    err = capsys.readouterr().err
    assert stale.name in err and not stale.exists() and alive.exists()
    alive.rmdir()


def test_stale_old_folder_is_restored_when_the_run_folder_is_missing(tmp_path, result):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    write_run(result, tmp_path / "r1", figures=False)
    os.rename(tmp_path / "r1", tmp_path / f".r1.old-{dead}-0123abcd")  # killed mid-swap
    notes = remove_stale(tmp_path / "r1")
    assert "restored" in notes[0] and (tmp_path / "r1" / "run.json").is_file()
    assert hidden(tmp_path) == []


def test_expm_with_a_nonlinear_scheme_is_refused_before_solving(capsys, no_solve):
    assert main(["run", *QUICK, "--integrator", "expm"]) == 2
    err = capsys.readouterr().err
    assert "expm" in err and "rational3" in err and "scheme" in err


@pytest.mark.parametrize("option, words", [
    (["--scheme", "central"], ["warning: central advection is unbounded", "rational3"]),
])
def test_the_cli_says_why_a_method_may_surprise(capsys, option, words):
    assert main(["run", *QUICK, *option]) == 0
    err = capsys.readouterr().err
    assert all(w in err for w in words), err


def test_the_conserving_band_path_runs_without_a_warning(capsys):
    assert main(["run", *QUICK, "--integrator", "cvode-band"]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.slow
def test_every_file_a_run_writes_is_a_run_file(tmp_path, result):
    """--force may replace exactly what write_run writes: the two lists must agree."""
    files = write_run(result, tmp_path / "r1", figures=True)
    assert {f.name for f in files} == {p.name for p in (tmp_path / "r1").iterdir()}
    assert all(is_run_file(f.name) for f in files)
    write_run(result, tmp_path / "r1", overwrite=True, figures=True)
