"""A damaged run folder: load() and `python -m mol_drum plot` give one ValueError naming the
file and what is wrong, never another exception, never an inconsistent Result (the 24
corruptions of the reliability review, D4)."""

import io
import json
import shutil
import zipfile

import numpy as np
import pytest

from mol_drum import Grid, Observe, Scene, load, solve
from mol_drum.io.cli import main
from mol_drum.io.export import write_run


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved") / "run"
    scene = Scene(duration=0.2, observe=Observe(diagram_every=0.05))
    write_run(solve(scene, Grid(60, 4, 3)), folder, figures=False)
    return folder


def npz_arrays(folder):
    with np.load(folder / "result.npz") as data:
        return {k: data[k] for k in data.files}


def rewrite_npz(folder, **changes):
    arrays = {**npz_arrays(folder), **changes}
    np.savez_compressed(folder / "result.npz",
                        **{k: v for k, v in arrays.items() if v is not None})


def edit_json(folder, change):
    path = folder / "run.json"
    info = json.loads(path.read_text())
    path.write_text(json.dumps(change(info)))


def edit_text(name, old, new):
    def corrupt(folder):
        path = folder / name
        text = path.read_text()
        assert old in text
        path.write_text(text.replace(old, new, 1))
    return corrupt


def flip_byte(folder):
    path = folder / "result.npz"
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(io.BytesIO(bytes(data))) as z:
        info = z.getinfo("diagram.npy")
    middle = info.header_offset + 30 + len(info.filename) + info.compress_size // 2
    data[middle] ^= 0xFF
    path.write_bytes(bytes(data))


def drop(info, key):
    del info[key]
    return info


CORRUPTIONS = {
    "npz truncated": (lambda f: (f / "result.npz").write_bytes(
        (f / "result.npz").read_bytes()[:len((f / "result.npz").read_bytes()) // 2]),
        "result.npz"),
    "npz empty": (lambda f: (f / "result.npz").write_bytes(b""), "result.npz"),
    "npz one flipped byte": (flip_byte, "result.npz"),
    "npz is text": (lambda f: (f / "result.npz").write_text("hello"), "result.npz"),
    "npz without mass": (lambda f: rewrite_npz(f, mass=None), "result.npz"),
    "npz x of length 5": (lambda f: rewrite_npz(f, x=np.arange(5.0)), "result.npz"),
    "npz diagram with nan": (lambda f: rewrite_npz(
        f, diagram=np.full_like(npz_arrays(f)["diagram"], np.nan)), "result.npz"),
    "npz pickled object": (lambda f: np.savez(f / "result.npz", **{
        **npz_arrays(f), "x": np.array([{"a": 1}], dtype=object)}), "result.npz"),
    "npz strings": (lambda f: rewrite_npz(f, mass=np.array(["a", "b"])), "result.npz"),
    "npz snapshot of wrong shape": (lambda f: rewrite_npz(
        f, snapshots=np.zeros((1, 3, 60))), "result.npz"),
    "npz diagram times past the end": (lambda f: rewrite_npz(
        f, diagram_times=npz_arrays(f)["diagram_times"] * 2), "result.npz"),
    "run.json is []": (lambda f: (f / "run.json").write_text("[]"), "run.json"),
    "run.json without stats": (lambda f: edit_json(f, lambda i: drop(i, "stats")),
                               "run.json"),
    "run.json stats = 5": (lambda f: edit_json(f, lambda i: {**i, "stats": 5}), "run.json"),
    "run.json invalid": (lambda f: (f / "run.json").write_text("{bad"), "run.json"),
    "run.json truncated": (lambda f: (f / "run.json").write_text(
        (f / "run.json").read_text()[:40]), "run.json"),
    "run.json not UTF-8": (lambda f: (f / "run.json").write_bytes(b'{"a": "\xff\xfe"}'),
                           "run.json"),
    "scene.toml scheme bogus": (edit_text("scene.toml", 'scheme = "rational3"',
                                          'scheme = "bogus"'), "scene.toml"),
    "scene.toml rtol abc": (edit_text("scene.toml", "rtol = 0.001", 'rtol = "abc"'),
                            "scene.toml"),
    "scene.toml integrator bogus": (edit_text("scene.toml", 'integrator = "cvode"',
                                              'integrator = "rk4"'), "scene.toml"),
    "scene.toml without [solver]": (lambda f: (f / "scene.toml").write_text(
        (f / "scene.toml").read_text().split("[solver]")[0]), "scene.toml"),
    "scene.toml nx = 999": (edit_text("scene.toml", "nx = 60", "nx = 999"), "run.json"),
    "scene.toml duration 3 h": (edit_text("scene.toml", "duration = 0.2", "duration = 3.0"),
                                "run.json"),
    "scene.toml not TOML": (lambda f: (f / "scene.toml").write_text("[grid\n"), "scene.toml"),
}


@pytest.mark.parametrize("corrupt, file", CORRUPTIONS.values(), ids=list(CORRUPTIONS))
def test_a_damaged_folder_is_one_value_error_naming_the_file(saved, tmp_path, capsys,
                                                             corrupt, file):
    folder = tmp_path / "run"
    shutil.copytree(saved, folder)
    load(folder)                          # intact before the corruption
    corrupt(folder)
    with pytest.raises(ValueError) as info:
        load(folder)
    assert str(folder / file) in str(info.value)
    before = sorted(p.name for p in folder.iterdir())
    assert main(["plot", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(folder / file) in err and "Traceback" not in err
    assert sorted(p.name for p in folder.iterdir()) == before     # plot wrote nothing


def test_there_are_24_corruptions():
    assert len(CORRUPTIONS) == 24


def test_shapes_are_checked_against_the_grid_even_without_run_json_grid(saved, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(saved, folder)
    edit_json(folder, lambda i: drop(i, "grid"))
    edit_text("scene.toml", "nx = 60", "nx = 999")(folder)
    with pytest.raises(ValueError, match=r"result.npz .*x has shape \(60,\)"):
        load(folder)
