"""The sweep store checks what it reads (docs/reliability.md): an entry carries a content
hash and is checked against the observer's schema, so an edited or malformed entry is
recomputed and reported and never removes a column; a store that cannot be written is
refused before the first point; a value that could not be stored is not a failed point."""

import errno
import importlib
import json

import numpy as np
import pytest

from mol_drum import Grid, Observe, Scene
from mol_drum.batch import store as store_module
from mol_drum.batch import sweep

GRID = Grid(11, 2, 1)
TWO = {"diffusion.surface_axial": [20.0, 40.0]}


@pytest.fixture(scope="module")
def scene():
    return Scene(duration=0.2, observe=Observe(diagram_every=0.05))


def _edit(folder, change):
    path = sorted(folder.glob("point-*.json"))[0]
    data = json.loads(path.read_text())
    change(data["observed"]["dict"])
    path.write_text(json.dumps(data))
    return path


EDITS = {
    "a number": lambda d: d.__setitem__("surface_contrast_end", 12345.0),
    "a 3 x 3 array": lambda d: d.__setitem__(
        "surface_contrast_end", {"array": [[1.0] * 3] * 3, "dtype": "float64"}),
    "a string": lambda d: d.__setitem__("surface_contrast_end", "big"),
    "nothing": lambda d: d.clear(),
    "one summary less": lambda d: d.pop("surface_mixing"),
}


@pytest.mark.parametrize("edit", sorted(EDITS))
def test_an_edited_store_entry_is_recomputed_and_keeps_every_column(scene, tmp_path, edit):
    fresh = sweep(scene, TWO, GRID, out=tmp_path)
    path = _edit(tmp_path, EDITS[edit])
    with pytest.warns(UserWarning, match=f"{path.name} is not trusted"):
        again = sweep(scene, TWO, GRID, out=tmp_path)
    assert again.stats["reused"] == 1 and again.stats["solved"] == 1
    assert set(again.observed) == set(fresh.observed)
    for name, values in fresh.observed.items():
        if name not in ("wall_s", "cpu_s"):             # the cost of the recomputed point
            np.testing.assert_array_equal(again.observed[name], values)


def test_an_entry_with_the_right_hash_but_the_wrong_schema_is_recomputed(scene, tmp_path):
    """Even a consistent entry (its hash redone) must hold the default summaries."""
    fresh = sweep(scene, TWO, GRID, out=tmp_path)
    path = sorted(tmp_path.glob("point-*.json"))[0]
    data = json.loads(path.read_text())
    store = store_module.PointStore(tmp_path)
    store.put(data["key"], {}, {"value": 1.0})
    with pytest.warns(UserWarning, match="not trusted"):
        again = sweep(scene, TWO, GRID, out=tmp_path)
    assert set(again.observed) == set(fresh.observed) and again.stats["reused"] == 1


def _read_only(monkeypatch, folder):
    real = store_module.os.open

    def open_(path, flags, *args, **kwargs):
        if str(path).startswith(str(folder)) and flags & store_module.os.O_CREAT:
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real(path, flags, *args, **kwargs)

    monkeypatch.setattr(store_module.os, "open", open_)


def test_a_store_that_cannot_be_written_is_refused_before_the_first_point(scene, tmp_path,
                                                                         monkeypatch):
    solved = []
    monkeypatch.setattr(importlib.import_module("mol_drum.batch.sweeping")._Point, "__call__",
                        lambda self, item: solved.append(item))
    (tmp_path / "st").mkdir()
    _read_only(monkeypatch, tmp_path / "st")
    with pytest.raises(ValueError, match="st.*cannot be written.*Read-only"):
        sweep(scene, TWO, GRID, out=tmp_path / "st")
    assert solved == []


def test_a_read_only_store_holding_every_point_is_reused(scene, tmp_path, monkeypatch):
    fresh = sweep(scene, TWO, GRID, out=tmp_path / "st")
    _read_only(monkeypatch, tmp_path / "st")
    again = sweep(scene, TWO, GRID, out=tmp_path / "st")
    assert again.stats["reused"] == 2
    np.testing.assert_array_equal(again.observed["surface_mixing"],
                                  fresh.observed["surface_mixing"])


def test_a_store_that_cannot_be_created_is_one_line_rc_2(tmp_path, capsys, monkeypatch):
    from mol_drum.__main__ import main
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "s.toml").write_text("duration = 0.2\n[observe]\ndiagram_every = 0.05\n")
    assert main(["sweep", "s.toml", "--grid", "11,2,1", "--vary",
                 "diffusion.surface_axial=20,40", "--quiet", "--store", "afile/sub",
                 "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--store afile/sub" in err
    assert "Errno" not in err and not (tmp_path / "o").exists()


def test_a_value_that_could_not_be_stored_is_not_a_failed_point(scene, tmp_path,
                                                                monkeypatch):
    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(store_module.PointStore, "put", full)
    with pytest.warns(UserWarning, match="not stored"):
        result = sweep(scene, TWO, GRID, out=tmp_path / "st")
    assert result.errors == {} and result.stats["failed"] == 0
    assert result.stats["not_stored"] == 2
    assert np.all(np.isfinite(result.observed["surface_mixing"]))
