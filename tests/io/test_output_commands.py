"""Every command that writes a folder keeps run's promises (reliability-2 N1, N5-N8, N15).

The commands run in this process through ``python -m mol_drum``'s ``main`` on an 11 x (2 + 1)
grid. Where a test says "before the work", the work function of each command (solve, sweep,
fit, the paper's track analysis, compare) is replaced by one that fails the test if called.
"""

import errno
import json
import os
import pathlib
import shutil

import pytest

from mol_drum.__main__ import main

SCENE = "duration = 0.2\n[observe]\ndiagram_every = 0.05\n"
RUN = ["--grid", "11,2,1", "--quiet", "--no-figures"]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """s.toml and a finished run r0 of it (diagram.csv for track and fit, a run to compare)."""
    base = tmp_path_factory.mktemp("inputs")
    (base / "s.toml").write_text(SCENE)
    cwd = os.getcwd()
    os.chdir(base)
    try:
        assert main(["run", "s.toml", *RUN, "--out", "r0"]) == 0
    finally:
        os.chdir(cwd)
    return base


def argv(command, inputs):
    """The cheapest command line of each writing command (without --out)."""
    return {
        "run": ["run", str(inputs / "s.toml"), *RUN],
        "sweep": ["sweep", str(inputs / "s.toml"), "--vary", "diffusion.surface_axial=20,30",
                  "--grid", "11,2,1", "--quiet"],
        "track": ["track", str(inputs / "r0")],
        "fit": ["fit", str(inputs / "r0"), "--free", "D", "--polish", "none", "--sigma",
                "0.01", "--max-nfev", "2", "--quiet"],
        "compare": ["compare", str(inputs / "r0"), str(inputs / "r0")],
    }[command]


WORK = {"run": "mol_drum.io.cli.solve", "sweep": "mol_drum.batch.cli.sweep",
        "track": "mol_drum.analysis.cli.paper_estimates", "fit": "mol_drum.inverse.cli.fit",
        "compare": "mol_drum.analysis.compare.compare"}
COMMANDS = list(WORK)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def listing(folder):
    return sorted(p.name for p in pathlib.Path(folder).iterdir())


def hidden(folder):
    return [n for n in listing(folder) if n.startswith(".")]


def _readonly(tmp_path, monkeypatch):
    (tmp_path / "ro").mkdir()
    real_mkdir = pathlib.Path.mkdir

    def mkdir(self, *args, **kwargs):        # a read-only file system (root ignores chmod)
        if self.parent == tmp_path / "ro":
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "mkdir", mkdir)


BAD_OUT = {
    "a file in the path": (lambda d, m: (d / "afile").write_text("x"), "afile/sub",
                           "is a file"),
    "the current folder": (lambda d, m: None, ".", "current folder"),
    "a user's folder": (lambda d, m: ((d / "mine").mkdir(),
                                      (d / "mine" / "notes.txt").write_text("x")),
                        "mine", "holds no mol_drum output"),
    "a read-only parent": (_readonly, "ro/out", "Read-only file system"),
    "a broken link": (lambda d, m: os.symlink(d / "nowhere", d / "dangling"), "dangling",
                      "broken symbolic link"),
    "a name too long": (lambda d, m: None, "n" * 256, "more than the 255"),
}


@pytest.mark.parametrize("case", list(BAD_OUT))
@pytest.mark.parametrize("command", COMMANDS)
def test_a_bad_out_is_refused_before_the_work(tmp_path, inputs, monkeypatch, capsys,
                                              command, case):
    """N5, N6: sweep, fit and track found these only after all the work, and lost it."""
    setup, out, words = BAD_OUT[case]
    setup(tmp_path, monkeypatch)
    monkeypatch.setattr(WORK[command], lambda *a, **k: pytest.fail(f"{command} did its "
                                                                    "work first"))
    before = listing(tmp_path)
    assert main([*argv(command, inputs), "--out", out]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert listing(tmp_path) == before
    if case == "a user's folder":
        assert listing(tmp_path / "mine") == ["notes.txt"]


@pytest.mark.parametrize("command", ["run", pytest.param("sweep", marks=pytest.mark.slow)])
def test_force_keeps_files_whose_names_look_like_mol_drums(tmp_path, inputs, command,
                                                           capsys):
    """N1: --force deleted cross_section_sketch.png, movie.gif, ... (names that matched a
    pattern of run files); now only what the folder's manifest lists is replaced."""
    assert main([*argv(command, inputs), "--out", "o"]) == 0
    inside = tmp_path / "o" / ("runs/0000" if command == "sweep" else "")
    if command == "sweep":
        assert main([*argv(command, inputs), "--runs", "--out", "o", "--force"]) == 0
    mine = ["cross_section_sketch.png", "cross_section_with_mesh.csv",
            "cross_section_annotated_5h.png", "movie.gif", "movie.mp4"]
    for name in mine:
        (inside / name).write_text("mine")
    capsys.readouterr()
    assert main([*argv(command, inputs), "--out", "o", "--force"]) == 2
    err = capsys.readouterr().err
    assert "did not write" in err and "cross_section_sketch.png" in err
    assert all((inside / n).read_text() == "mine" for n in mine)
    assert hidden(tmp_path) == []


def test_force_keeps_a_run_file_that_the_user_changed(tmp_path, inputs, capsys):
    """The manifest records sizes and hashes: an edited file is no longer mol_drum's."""
    assert main([*argv("run", inputs), "--out", "o"]) == 0
    (tmp_path / "o" / "diagram.csv").write_text("my edit")
    assert main([*argv("run", inputs), "--out", "o", "--force"]) == 2
    assert "diagram.csv" in capsys.readouterr().err
    assert (tmp_path / "o" / "diagram.csv").read_text() == "my edit"


@pytest.mark.parametrize("command", ["run", pytest.param("sweep", marks=pytest.mark.slow)])
def test_force_onto_a_link_writes_its_target_and_keeps_the_link(tmp_path, inputs, command):
    """N8: sweep --force onto a link emptied the target and replaced the link by a folder."""
    assert main([*argv(command, inputs), "--out", "target"]) == 0
    os.symlink("target", tmp_path / "link")
    first = json.loads((tmp_path / "target" / "provenance.json").read_text())["outputs"]
    assert main([*argv(command, inputs), "--out", "link", "--force"]) == 0
    assert (tmp_path / "link").is_symlink() and os.readlink(tmp_path / "link") == "target"
    record = json.loads((tmp_path / "target" / "provenance.json").read_text())
    assert record["argv"][-2:] == ["link", "--force"] and set(record["outputs"]) == set(first)
    assert listing(tmp_path) == ["link", "target"]


@pytest.mark.parametrize("command, length", [("run", 240), ("run", 255), ("sweep", 255)])
def test_any_name_the_file_system_accepts_works(tmp_path, inputs, command, length):
    """N15: names of 232-255 characters were refused (the hidden sibling was longer)."""
    name = "b" * length
    assert main([*argv(command, inputs), "--out", name]) == 0
    assert "provenance.json" in listing(tmp_path / name) and hidden(tmp_path) == []


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_scene_file_name_that_is_not_utf8_can_be_saved(tmp_path, inputs, command):
    """N7: the solve finished, then scene.toml could not encode the name, nor the rescue."""
    scene = os.fsdecode(b"s\xff.toml")
    shutil.copy(inputs / "s.toml", tmp_path / scene)
    args = [a if a != str(inputs / "s.toml") else scene for a in argv(command, inputs)]
    assert main([*args, "--out", "o"]) in (0, 1)
    text = (tmp_path / "o" / "scene.toml").read_text(encoding="utf-8")
    assert "s\ufffd" in text
    assert json.loads((tmp_path / "o" / "provenance.json").read_text())["outputs"]


@pytest.mark.slow
def test_a_finished_sweep_that_cannot_be_written_is_rescued(tmp_path, inputs, monkeypatch,
                                                            capsys):
    """N5: a sweep whose --out was taken while it ran lost everything; now it is rescued."""
    import mol_drum.batch.cli as cli

    real = cli.sweep

    def sweep_then_taken(*args, **kwargs):
        out = real(*args, **kwargs)
        (tmp_path / "o").mkdir()
        (tmp_path / "o" / "someone_else.txt").write_text("x")
        return out

    monkeypatch.setattr(cli, "sweep", sweep_then_taken)
    assert main([*argv("sweep", inputs), "--out", "o"]) == 1
    err = capsys.readouterr().err
    rescued = [p for p in tmp_path.iterdir() if p.name.startswith("mol_drum_rescued_sweep")]
    assert len(rescued) == 1 and rescued[0].name in err and "holds no mol_drum output" in err
    assert (rescued[0] / "sweep.csv").is_file() and listing(tmp_path / "o") == [
        "someone_else.txt"]


def test_the_store_inside_out_is_refused_before_the_sweep(tmp_path, inputs, monkeypatch,
                                                          capsys):
    """N5: --store st --out st failed after the sweep ("not empty and holds no sweep")."""
    monkeypatch.setattr(WORK["sweep"], lambda *a, **k: pytest.fail("swept first"))
    for store in ("st", "st/store"):
        assert main([*argv("sweep", inputs), "--store", store, "--out", "st"]) == 2
        assert "--store" in capsys.readouterr().err
    assert listing(tmp_path) == []


@pytest.mark.slow
def test_movie_never_overwrites_a_users_file(tmp_path, inputs, capsys):
    """N18: movie --out mine.gif overwrote the user's file."""
    (tmp_path / "mine.gif").write_text("mine")
    assert main(["movie", str(inputs / "r0"), "--out", "mine.gif", "--max-frames", "2"]) == 2
    assert "mine.gif" in capsys.readouterr().err
    assert (tmp_path / "mine.gif").read_text() == "mine"
    shutil.copytree(inputs / "r0", tmp_path / "r")
    (tmp_path / "r" / "movie.gif").write_text("mine")          # not in the run's manifest
    assert main(["movie", "r", "--max-frames", "2"]) == 2
    assert (tmp_path / "r" / "movie.gif").read_text() == "mine"
    (tmp_path / "r" / "movie.gif").unlink()
    assert main(["movie", "r", "--max-frames", "2"]) == 0       # new: written, recorded
    assert main(["movie", "r", "--max-frames", "2"]) == 0       # mol_drum's own: replaced
    record = json.loads((tmp_path / "r" / "provenance.json").read_text())
    assert "movie.gif" in record["outputs"] and record["updates"][-1]["command"] == "movie"
    assert hidden(tmp_path / "r") == []
    assert main(["run", *argv("run", inputs)[1:], "--out", "r", "--force"]) == 0  # replaced


@pytest.mark.slow
def test_compare_never_overwrites_a_users_file(tmp_path, inputs, capsys):
    """N18: compare --out DIR overwrote comparison.json in any folder."""
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "comparison.json").write_text("mine")
    assert main([*argv("compare", inputs), "--out", "c"]) == 2
    assert (tmp_path / "c" / "comparison.json").read_text() == "mine"
    assert main([*argv("compare", inputs), "--out", "c2"]) == 0
    text = (tmp_path / "c2" / "comparison.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} is not strict JSON"))


@pytest.mark.parametrize("out, words", [("afile/sub", "is a file"), (".", "current folder"),
                                        ("mine", "holds no mol_drum output")])
def test_the_validations_out_is_checked_before_the_checks(tmp_path, monkeypatch, capsys, out,
                                                          words):
    """``python -m mol_drum.validate --out`` wrote into any folder after minutes of checks."""
    from mol_drum.verification import validate

    (tmp_path / "afile").write_text("x")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    monkeypatch.setattr(validate, "run", lambda *a, **k: pytest.fail("checks ran first"))
    with pytest.raises(SystemExit) as exit_:
        validate.main(["--quick", "--out", out])
    assert exit_.value.code == 2 and words in capsys.readouterr().err
    assert listing(tmp_path / "mine") == ["notes.txt"]
