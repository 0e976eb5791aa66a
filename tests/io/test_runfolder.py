"""Output folders keep a user's files: --force replaces only the files the manifest lists,
links are followed, destinations are checked before any work, only provably stale hidden
folders are cleaned up (io.runfolder; the same for every command: test_output_commands)."""

import json
import os
import subprocess
import sys

import pytest

from mol_drum import Observe, Scene, solve
from mol_drum.io.cli import main
from mol_drum.io.export import write_run
from mol_drum.io.reading import load
from mol_drum.io.runfolder import OutputFolder, hidden_path, read_manifest, remove_stale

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
    first = json.loads((tmp_path / "r1" / "provenance.json").read_text())["created"]
    write_run(result, tmp_path / "r1", overwrite=True, figures=False)
    assert load(tmp_path / "r1").diagram.shape == result.diagram.shape
    assert json.loads((tmp_path / "r1" / "provenance.json").read_text())["created"] >= first
    assert hidden(tmp_path) == []


def test_force_onto_a_link_replaces_the_target_and_keeps_the_link(tmp_path, result):
    write_run(result, tmp_path / "real", figures=False)
    os.symlink(tmp_path / "real", tmp_path / "link")
    before = read_manifest(tmp_path / "real")["created"]
    write_run(result, tmp_path / "link", overwrite=True, figures=False)
    assert (tmp_path / "link").is_symlink()
    assert read_manifest(tmp_path / "real")["created"] >= before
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

    real = cli.write_run_files
    calls = []

    def failing_once(result, folder, **kwargs):
        calls.append(folder)
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        return real(result, folder, **kwargs)

    monkeypatch.setattr(cli, "write_run_files", failing_once)
    assert main(["run", *QUICK, "--out", "r1"]) == 1
    err = capsys.readouterr().err
    rescued = [p for p in tmp_path.iterdir() if p.name.startswith("mol_drum_rescued_run_")]
    assert len(rescued) == 1 and str(rescued[0]) in err and "No space left" in err
    assert load(rescued[0]).diagram.size > 0 and not (tmp_path / "r1").exists()
    assert hidden(tmp_path) == []


def test_grid_with_a_leading_minus_is_checked_not_taken_for_an_option(capsys):
    assert main(["run", "--grid", "-1,4,3", "--quiet", "--no-figures"]) == 2
    assert "nx" in capsys.readouterr().err


def dead_pid():
    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)


def hidden_of(folder, kind, pid=None, owner=None, start=None):
    """The name a hidden sibling of ``folder`` would have if process ``pid`` made it."""
    fields = hidden_path(folder, kind).name.split("-")    # .md kind target owner pid start rand
    if owner is not None:
        fields[3] = owner
    if pid is not None:
        fields[4] = str(pid)
    if start is not None:
        fields[5] = str(start)
    return folder.parent / "-".join(fields)


def test_stale_hidden_folders_of_dead_processes_are_removed(tmp_path, result, capsys):
    write_run(result, tmp_path / "r1", figures=False)
    stale = hidden_of(tmp_path / "r1", "partial", pid=dead_pid())
    stale.mkdir()
    (stale / "result.npz").write_bytes(b"half")
    ppid = os.getppid()
    with open(f"/proc/{ppid}/stat") as f:
        started = f.read().rsplit(")", 1)[1].split()[19]
    parent = hidden_of(tmp_path / "r1", "partial", pid=ppid, start=started)   # alive: kept
    parent.mkdir()
    assert main(["run", *QUICK, "--out", "r1", "--force"]) == 0
    err = capsys.readouterr().err
    assert stale.name in err and not stale.exists() and parent.exists()


def test_a_reused_pid_does_not_keep_a_stale_folder(tmp_path):
    """A live process with the recorded PID but another start time is not the owner."""
    stale = hidden_of(tmp_path / "r1", "partial", pid=os.getppid(), start=1)
    stale.mkdir()
    assert stale.name in remove_stale(tmp_path / "r1")[0] and not stale.exists()


@pytest.mark.parametrize("owner", ["0123abcd", "xxxxxxxx"])
def test_hidden_folders_of_another_host_or_namespace_are_never_removed(tmp_path, owner):
    """N12: a run in another PID namespace (or on another node of shared storage) was taken
    for dead, by its PID alone, and its output deleted while it wrote."""
    other = hidden_of(tmp_path / "x", "partial", pid=dead_pid(), owner=owner)
    other.mkdir()
    assert remove_stale(tmp_path / "x") == [] and other.exists()


#: Makes a hidden folder of argv[1] the way the package does, prints its name and this PID,
#: and keeps running (a writer in the middle of its work).
WRITER = """
import os, sys, time
from pathlib import Path
import mol_drum.io.runfolder as rf
folder = Path(sys.argv[1])
path = rf.hidden_path(folder, "partial") if hasattr(rf, "hidden_path") else \\
    rf.sibling(folder, "partial")
path.mkdir()
print(path.name, os.getpid(), flush=True)
time.sleep(60)
"""
#: In a new PID namespace, fork until the PIDs reach $1, then start the writer.
FORKS = 'while [ "$(sh -c \'echo $$\')" -lt "$1" ]; do :; done; "$2" -c "$3" "$4"'


def test_a_writer_in_another_pid_namespace_is_left_alone(tmp_path):
    """N12's reproducer: a process in its own PID namespace (``unshare -p``, as in another
    container) makes its hidden folder; its PID is free here. The folder is kept."""
    import shutil

    if shutil.which("unshare") is None:
        pytest.skip("needs unshare(1)")
    free = next(p for p in range(300, 5000)
                if not any(os.path.exists(f"/proc/{q}") for q in range(p, p + 40)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(["unshare", "-p", "-f", "--kill-child", "--mount-proc",
                             "sh", "-c", FORKS, "sh",
                             str(free), sys.executable, WRITER, str(tmp_path / "x")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        line = proc.stdout.readline().split()
        if not line:
            pytest.skip(f"unshare -p is not permitted here: {proc.stderr.read()[:200]}")
        name, pid = line[0], int(line[1])
        if os.path.exists(f"/proc/{pid}"):
            pytest.skip(f"PID {pid} happens to exist here too")
        remove_stale(tmp_path / "x")
        assert (tmp_path / name).is_dir()
    finally:
        proc.kill()
        proc.wait()


def test_stale_old_folder_is_restored_when_the_run_folder_is_missing(tmp_path, result):
    write_run(result, tmp_path / "r1", figures=False)
    old = hidden_of(tmp_path / "r1", "old", pid=dead_pid())
    os.rename(tmp_path / "r1", old)     # killed mid-swap
    notes = remove_stale(tmp_path / "r1")
    assert "restored" in notes[0] and (tmp_path / "r1" / "run.json").is_file()
    assert hidden(tmp_path) == []


def test_hidden_names_are_short_whatever_the_folder_name(tmp_path):
    """N15: the hidden sibling was the name plus about 23 characters."""
    assert len(hidden_path(tmp_path / ("b" * 255), "partial").name) <= 64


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
def test_the_manifest_lists_every_file_a_run_writes(tmp_path, result):
    """--force may replace exactly what write_run wrote: the manifest and the folder agree."""
    files = write_run(result, tmp_path / "r1", figures=True)
    assert {f.name for f in files} == {p.name for p in (tmp_path / "r1").iterdir()}
    assert set(read_manifest(tmp_path / "r1")["outputs"]) == {f.name for f in files} - {
        "provenance.json"}
    write_run(result, tmp_path / "r1", overwrite=True, figures=True)


def test_a_folder_without_a_manifest_is_never_replaced(tmp_path, result):
    """A run folder of an older mol_drum (no provenance.json) is not provably mol_drum's."""
    write_run(result, tmp_path / "r1", figures=False)
    (tmp_path / "r1" / "provenance.json").unlink()
    with pytest.raises(ValueError, match="looks like a run folder of an older mol_drum .*"
                                         "no provenance.json.*remove the folder yourself"):
        OutputFolder(tmp_path / "r1", force=True)
    assert (tmp_path / "r1" / "run.json").is_file()
    (tmp_path / "r1" / "result.npz").unlink()           # no longer a run folder at all
    with pytest.raises(ValueError, match="holds no mol_drum output"):
        OutputFolder(tmp_path / "r1", force=True)


def test_a_failing_write_leaves_nothing_and_without_rescue_raises(tmp_path):
    out = OutputFolder(tmp_path / "o", what="thing")

    def write(folder):
        (folder / "a.txt").write_text("a")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="could not write the thing into .*o: No space left"):
        out.write(write)
    assert listing(tmp_path) == []


def listing(folder):
    return sorted(p.name for p in folder.iterdir())


def test_a_link_to_an_empty_folder_receives_the_output(tmp_path):
    """N6: fit --out onto a link to an empty folder failed after the fit ("Not a directory":
    the link was rmdir'd)."""
    from mol_drum.io.runfolder import write_folder

    (tmp_path / "empty").mkdir()
    os.symlink("empty", tmp_path / "linkdir")
    files = write_folder(tmp_path / "linkdir", lambda f: (f / "fit.json").write_text("{}"),
                         what="fit")
    assert [f.name for f in files] == ["fit.json", "provenance.json"]
    assert (tmp_path / "linkdir").is_symlink()
    assert listing(tmp_path / "empty") == ["fit.json", "provenance.json"]
    assert listing(tmp_path) == ["empty", "linkdir"]
