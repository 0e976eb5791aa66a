"""``python -m mol_drum study STUDY.toml --out DIR``: the study of the API, the CLI's
guarantees (bad input: exit 2 and one line, nothing written; --force replaces only a folder
mol_drum wrote), and random TOML never giving a traceback."""

import contextlib
import io
import json
import os
import re
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_study import FREE, GRID, OMEGAS, H, make_record

from mol_drum.__main__ import main
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import Photometry, Record, fit_study, load_study
from mol_drum.inverse.study_cli import read_study
from mol_drum.io.scenefile import read_scene_file, write_scene_file

STUDY = """\
free = ["D", "flow.A[0]", "h"]
shared = ["h"]
[scale]
"flow.A[0]" = "omega"
[fit]
grid = [86, 4, 3]
polish = "none"
[[record]]
name = "w1"
diagram = "w1.csv"
kind = "intensity"
sigma = 0.035
scene = "w1.toml"
factors = {omega = 1.0}
photometry = {blur_mm = 1.5}
[[record]]
name = "w1.6"
diagram = "w1.6.csv"
kind = "intensity"
sigma = 0.035
scene = "w1.6.toml"
factors = {omega = 1.6}
photometry = {blur_mm = 1.5}
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    for w, seed in zip(OMEGAS, (1, 2)):
        rec = make_record(w, seed)
        rec.diagram.to_csv(root / f"{rec.name}.csv")
        write_scene_file(root / f"{rec.name}.toml", rec.scene)
    (root / "study.toml").write_text(STUDY)
    return root


def run(argv, cwd):
    err, out = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                rc = main(argv)
            except SystemExit as exc:
                rc = exc.code
    finally:
        os.chdir(here)
    return rc, err.getvalue()


@pytest.fixture(scope="module")
def done(folder):
    rc, err = run(["study", "study.toml", "--out", "out"], folder)
    assert rc == 0, err
    return folder / "out"


def test_the_command_is_the_api_s_study(folder, done):
    back = load_study(done)
    records = [Record(Diagram.from_csv(folder / f"w{w:g}.csv", kind="intensity", sigma=0.035),
                      read_scene_file(folder / f"w{w:g}.toml").scene, name=f"w{w:g}",
                      factors={"omega": w}, photometry=Photometry(blur_mm=1.5))
               for w in OMEGAS]
    api = fit_study(records, free=FREE, shared=(H,), scale={"flow.A[0]": "omega"},
                    grid=GRID, polish=None)
    assert back.values == pytest.approx(api.values, rel=1e-9)
    assert back.kinds[H] == "shared" and back.kinds["flow.A[0]"] == "base"
    assert {p.name for p in done.iterdir()} >= {"study.json", "summary.csv", "study.png",
                                                 "records", "provenance.json"}


@pytest.mark.slow
def test_systematics_on_the_command_line(folder, done):
    rc, err = run(["study", "study.toml", "--out", "spread", "--systematics", "without:w1.6"],
                  folder)
    assert rc == 0, err
    from mol_drum.inverse.systematics import read_systematics

    table = read_systematics(folder / "spread" / "systematics.csv")
    assert set(table.shifts) == {"without:w1.6"}
    assert table.values == pytest.approx({n: v for n, v in load_study(done).values.items()
                                          if n in table.values})
    manifest = json.loads((folder / "spread" / "provenance.json").read_text())
    assert "systematics.csv" in manifest["outputs"]


def test_a_bad_systematics_variant_is_exit_2_before_any_solve(folder):
    with mock.patch("mol_drum.inverse.study_cli.fit_study") as work:
        rc, err = run(["study", "study.toml", "--out", "never3", "--systematics",
                       "exposure,without:w2"], folder)
    assert rc == 2 and "--systematics" in err.strip().splitlines()[-1]
    assert not work.called and not (folder / "never3").exists()


def test_force_rules(folder, done):
    before = (done / "study.json").read_bytes()
    rc, err = run(["study", "study.toml", "--out", "out"], folder)
    assert rc == 2 and "--force" in err.strip().splitlines()[-1]
    assert (done / "study.json").read_bytes() == before
    (folder / "theirs").mkdir()
    (folder / "theirs" / "notes.txt").write_text("mine")
    rc, err = run(["study", "study.toml", "--out", "theirs", "--force"], folder)
    assert rc == 2 and "holds no mol_drum output" in err
    assert (folder / "theirs" / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("text, word", [
    ("free = [\n", "is not valid TOML"),
    (STUDY.replace("shared = [\"h\"]", "sharde = [\"h\"]"), "key"),
    (STUDY.replace("w1.csv", "nowhere.csv"), "nowhere.csv does not exist"),
    (STUDY.replace("omega = 1.0", "omega = \"fast\""), "factors\\['omega'\\]"),
    (STUDY.replace("grid = [86, 4, 3]", "grid = [86, 4]"), "grid must be"),
    (STUDY.replace("blur_mm = 1.5}", "blur = 1.5}", 1), "photometry: key"),
    ('free = ["D"]\n', "lists no records"),
    (STUDY.replace("name = \"w1.6\"", "name = \"w1\""), "record names repeat"),
])
def test_bad_study_files_exit_2_with_one_line_and_write_nothing(folder, text, word):
    (folder / "bad.toml").write_text(text)
    with mock.patch("mol_drum.inverse.study_cli.fit_study") as work:
        rc, err = run(["study", "bad.toml", "--out", "never"], folder)
        if word == "record names repeat":       # found by fit_study itself
            assert work.called
            return
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], err
    assert re.search(word, lines[0]), lines[0]
    assert not (folder / "never").exists()
    assert not work.called


def test_a_declaration_fit_study_refuses_is_exit_2_and_no_folder(folder):
    (folder / "undeclared.toml").write_text(STUDY.replace('shared = ["h"]',
                                                          'shared = ["flow.B[0]"]'))
    rc, err = run(["study", "undeclared.toml", "--out", "never2"], folder)
    assert rc == 2 and "not free" in err.strip().splitlines()[-1]
    assert not (folder / "never2").exists()


def test_read_study_resolves_aliases_and_relative_files(folder):
    records, options, inputs = read_study(folder / "study.toml")
    assert options["free"] == FREE and options["shared"] == (H,)
    assert [r.name for r in records] == ["w1", "w1.6"]
    assert str(folder / "w1.csv") in inputs


LINES = STUDY.splitlines()


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, len(LINES) - 1),
                          st.sampled_from(["", "x = 1", "[[record]]", "name = 3", "= =",
                                           "grid = [0, 0, 0]", "polish = [1]", "free = 3",
                                           "factors = {omega = -1}", "scale = 2",
                                           "\"flow.A[0]\" = [\"omega\", \"cubic\"]",
                                           "diagram = \"study.toml\"", "max_nfev = 0"])),
                min_size=1, max_size=3))
def test_random_study_files_never_give_a_traceback(folder, edits):
    lines = list(LINES)
    for i, text in edits:
        lines[i] = text
    (folder / "random.toml").write_text("\n".join(lines) + "\n")

    class Reached(BaseException):
        pass

    def reached(*a, **k):
        raise Reached

    with mock.patch("mol_drum.inverse.study_cli.fit_study", reached):
        try:
            rc, err = run(["study", "random.toml", "--out", "never3"], folder)
        except Reached:
            return
    assert rc == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], err
    assert not (folder / "never3").exists()


def test_the_docs_study_file_uses_only_known_keys():
    import tomllib
    from pathlib import Path

    from mol_drum.inverse.study_cli import FIT_KEYS, RECORD_KEYS, STUDY_KEYS

    page = (Path(__file__).resolve().parents[2] / "docs" / "study.md").read_text()
    text = page.split("```toml\n", 1)[1].split("```", 1)[0]
    info = tomllib.loads(text)
    assert set(info) <= set(STUDY_KEYS) and set(info["fit"]) <= set(FIT_KEYS)
    assert all(set(r) <= set(RECORD_KEYS) for r in info["record"])


def test_a_record_from_a_frames_folder(tmp_path):
    import numpy as np
    from PIL import Image

    frames = tmp_path / "frames"
    frames.mkdir()
    for i in range(4):
        Image.fromarray(np.full((6, 20), 40 * i + 10, dtype="uint8")).save(
            frames / f"f{i}.png")
    (tmp_path / "s.toml").write_text("duration = 0.1\n[observe]\ndiagram_every = 0.05\n")
    (tmp_path / "st.toml").write_text(
        'free = ["D"]\n[[record]]\nname = "r"\nframes = "frames"\nscene = "s.toml"\n'
        "frame_options = {x_mm = [0, 345], cols = [0, 20], rows = [2, 4], every_h = 0.05}\n")
    records, _, _ = read_study(tmp_path / "st.toml")
    d = records[0].diagram
    assert d.values.shape == (4, 20)
    np.testing.assert_allclose(d.t, [0, 0.05, 0.1, 0.15])
    (tmp_path / "st.toml").write_text(
        'free = ["D"]\n[[record]]\nname = "r"\nframes = "frames"\n'
        "frame_options = {x_mm = [0, 345], colz = [0, 20]}\n")
    with pytest.raises(ValueError, match="frame_options: key"):
        read_study(tmp_path / "st.toml")
