"""A manifest cannot point outside its folder, "unchanged" means the same content, and
``--force`` replaces only a folder of its own kind (the adversarial reproducers of the
manifest family, docs/reliability.md)."""

import hashlib
import json
import os

import pytest

from mol_drum import Observe, Scene, solve
from mol_drum.io import manifest as manifest_module
from mol_drum.io.export import write_run
from mol_drum.io.provenance import file_digest
from mol_drum.io.runfolder import OutputFolder, read_manifest


@pytest.fixture(scope="module")
def result(grid_xs):
    return solve(Scene(duration=0.2, observe=Observe(diagram_every=0.05)), grid_xs)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def _list(folder, rel, entry):
    path = folder / "provenance.json"
    data = json.loads(path.read_text())
    data["outputs"][rel] = entry
    path.write_text(json.dumps(data))


def _victim(path, text="precious"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return {"bytes": len(text), "sha256": hashlib.sha256(text.encode()).hexdigest()}


@pytest.mark.parametrize("how", ["dotdot", "absolute", "absolute_null_hash", "deep_dotdot",
                                 "through_link"])
def test_a_manifest_entry_outside_its_folder_is_refused_naming_it(tmp_path, result, how):
    write_run(result, tmp_path / "m1", figures=False)
    victim = tmp_path / "victim" / "notes.txt"
    entry = _victim(victim)
    if how == "dotdot":
        rel = "../victim/notes.txt"
    elif how == "absolute":
        rel = str(victim)
    elif how == "absolute_null_hash":
        rel, entry = str(victim), {"bytes": entry["bytes"], "sha256": None}
    elif how == "deep_dotdot":
        rel = "../" * 12 + str(victim).lstrip("/")
    else:
        os.symlink(tmp_path / "victim", tmp_path / "m1" / "sub")
        rel = "sub/notes.txt"
    _list(tmp_path / "m1", rel, entry)
    with pytest.raises(ValueError, match="provenance.json") as info:
        write_run(result, tmp_path / "m1", overwrite=True, figures=False)
    assert rel.split("/")[0] in str(info.value) or "sub" in str(info.value)
    assert victim.read_text() == "precious"
    assert read_manifest(tmp_path / "m1") is None       # not trusted for anything


def test_a_user_file_added_to_the_manifest_by_hand_is_kept(tmp_path, result):
    """A file the manifest lists with a hand-made entry (no mtime recorded at writing, no
    hash) is not mol_drum's."""
    write_run(result, tmp_path / "m1", figures=False)
    mine = tmp_path / "m1" / "mine.txt"
    entry = _victim(mine)
    _list(tmp_path / "m1", "mine.txt", {"bytes": entry["bytes"], "sha256": None})
    with pytest.raises(ValueError, match="mine.txt"):
        write_run(result, tmp_path / "m1", overwrite=True, figures=False)
    assert mine.read_text() == "precious"


def test_a_big_file_edited_in_place_keeping_its_size_is_kept(tmp_path, result, monkeypatch):
    """Files too big to hash are recorded by size and mtime; an edit that keeps the size
    changes the mtime, so --force keeps the file."""
    monkeypatch.setattr(manifest_module, "file_digest",
                        lambda path: file_digest(path, limit=10))
    write_run(result, tmp_path / "m1", figures=False)
    csv = tmp_path / "m1" / "diagram.csv"
    assert read_manifest(tmp_path / "m1")["outputs"]["diagram.csv"]["sha256"] is None
    text = csv.read_text()
    os.utime(csv, ns=(0, 0))           # rewritten by someone, same size, another mtime
    csv.write_text(text.replace("0", "1", 1))
    with pytest.raises(ValueError, match="diagram.csv"):
        write_run(result, tmp_path / "m1", overwrite=True, figures=False)
    assert csv.read_text() != text


def test_an_unhashed_file_left_alone_is_replaced(tmp_path, result, monkeypatch):
    monkeypatch.setattr(manifest_module, "file_digest",
                        lambda path: file_digest(path, limit=10))
    write_run(result, tmp_path / "m1", figures=False)
    write_run(result, tmp_path / "m1", overwrite=True, figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m1"]


@pytest.mark.parametrize("found, writing", [("run", "fit"), ("fit", "run"),
                                            ("sweep", "fit"), ("track", "sweep"),
                                            ("run", "analysis"), ("analysis", "run")])
def test_force_replaces_only_a_folder_of_its_own_kind(tmp_path, found, writing):
    OutputFolder(tmp_path / "k", what=found).write(lambda f: (f / "a.txt").write_text("1"))
    with pytest.raises(ValueError, match=f"holds a mol_drum {found}, not an? {writing}"):
        OutputFolder(tmp_path / "k", what=writing, force=True)
    assert (tmp_path / "k" / "a.txt").read_text() == "1"
    assert read_manifest(tmp_path / "k")["what"] == found


def test_force_onto_its_own_kind_replaces_it(tmp_path):
    OutputFolder(tmp_path / "k", what="fit").write(lambda f: (f / "a.txt").write_text("1"))
    OutputFolder(tmp_path / "k", what="fit", force=True).write(
        lambda f: (f / "b.txt").write_text("2"))
    assert sorted(p.name for p in (tmp_path / "k").iterdir()) == ["b.txt", "provenance.json"]


def test_a_manifest_without_a_kind_is_never_replaced(tmp_path):
    OutputFolder(tmp_path / "k", what="run").write(lambda f: (f / "a.txt").write_text("1"))
    data = json.loads((tmp_path / "k" / "provenance.json").read_text())
    del data["what"]
    (tmp_path / "k" / "provenance.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match="kind"):
        OutputFolder(tmp_path / "k", what="run", force=True)
    assert (tmp_path / "k" / "a.txt").read_text() == "1"


def test_run_force_onto_a_fit_folder_from_the_command_line(tmp_path, capsys):
    from mol_drum.io.cli import main
    OutputFolder(tmp_path / "k", what="fit").write(lambda f: (f / "fit.json").write_text("{}"))
    assert main(["run", "--grid", "11,2,1", "--quiet", "--no-figures", "--out", "k",
                 "--force"]) == 2
    err = capsys.readouterr().err
    assert "holds a mol_drum fit, not a run" in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "k" / "fit.json").read_text() == "{}"


def test_result_save_refuses_a_users_folder(tmp_path, result):
    user = tmp_path / "u"
    user.mkdir()
    (user / "scene.toml").write_text("my own scene notes\n")
    for write in (result.save, result.to_csv):
        with pytest.raises(ValueError, match="u"):
            write(user)
    assert (user / "scene.toml").read_text() == "my own scene notes\n"
    assert sorted(p.name for p in user.iterdir()) == ["scene.toml"]


def test_result_save_writes_a_manifest_and_replaces_only_with_overwrite(tmp_path, result):
    from mol_drum import load
    files = result.save(tmp_path / "s")
    assert read_manifest(tmp_path / "s")["what"] == "run"
    assert {f.name for f in files} >= {"result.npz", "scene.toml", "run.json",
                                        "provenance.json"}
    with pytest.raises(ValueError, match="overwrite"):
        result.save(tmp_path / "s")
    result.save(tmp_path / "s", overwrite=True)
    assert load(tmp_path / "s").diagram.shape == result.diagram.shape
    tables = result.to_csv(tmp_path / "t")
    assert read_manifest(tmp_path / "t")["what"] == "tables"
    assert "diagram.csv" in {f.name for f in tables}
    with pytest.raises(ValueError, match="not a run"):
        result.save(tmp_path / "t", overwrite=True)


def test_a_path_too_long_as_an_absolute_path_is_refused_before_any_work(tmp_path, capsys,
                                                                        monkeypatch):
    """The relative path (4023 bytes) is below PATH_MAX, the absolute one is not: the
    write after the solve failed ('File name too long') and the run was rescued."""
    from mol_drum.io import cli
    monkeypatch.setattr(cli, "solve", lambda *a, **k: pytest.fail("solved"))
    deep = ("a" * 200 + "/") * 20 + "run"
    assert cli.main(["run", "--grid", "11,2,1", "--quiet", "--no-figures",
                     "--out", deep]) == 2
    err = capsys.readouterr().err
    assert "absolute path" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
