"""Run folders keep a user's files: --force replaces only a run's own files, links are
followed, destinations are checked before any work, stale hidden folders are cleaned up."""

import json
import os
import subprocess
import sys

import pytest

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.io.cli import main
from mol_drum.io.export import load, write_run
from mol_drum.io.runfolder import check_destination, is_run_file, remove_stale

QUICK = ["--grid", "11,2,1", "--quiet", "--no-figures"]


@pytest.fixture(scope="module")
def result():
    scene = Scene(duration=0.2, observe=Observe(diagram_every=0.05))
    return solve(scene, Grid(11, 2, 1))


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
