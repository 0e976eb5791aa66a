"""``python -m mol_drum analyse``: a report folder from frames, checked before any work."""

import json

import numpy as np
import pytest
from PIL import Image

from mol_drum.__main__ import main

X = (np.arange(345) + 0.5)


def _frames(folder, n=41, noise=0.01, seed=0):
    """Dark pulses on white moving outward at 20 mm/h from the paper's centres, 1 px = 1 mm."""
    folder.mkdir()
    rng = np.random.default_rng(seed)
    c0 = np.arange(1, 8) * 345 / 8
    for i in range(n):
        t = i / 120
        c = c0 + 20 * np.sin(2 * np.pi * (c0 / 345 - 0.5)) * t
        phi = sum(np.exp(-(X - ci) ** 2 / (2 * (4 + 60 * t))) for ci in c)
        img = 0.9 - 0.6 * np.tile(phi, (12, 1)) + noise * rng.standard_normal((12, 345))
        Image.fromarray(np.round(255 * np.clip(img, 0, 1)).astype(np.uint8)).save(
            folder / f"f{i}.png")
    return folder


def _args(frames, out, *extra):
    return ["analyse", str(frames), "--x-mm", "0,345", "--cols", "0,345", "--rows", "2,10",
            "--every-h", repr(1 / 120), "--invert", "--quiet", "--out", str(out), *extra]


@pytest.mark.slow                 # draws the four figures: 8-45 s on the shared machine
def test_frames_to_a_report_folder(tmp_path, capsys):
    frames = _frames(tmp_path / "frames")
    out = tmp_path / "report"
    assert main(_args(frames, out)) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["diagram.csv", "diagram.png", "tracks.csv", "estimates.json",
                            "summary.txt", "fig2a.png", "fig2b.png", "fig2c.png",
                            "provenance.json"])
    est = json.loads((out / "estimates.json").read_text())
    assert est["surface_flow"]["A"][0] == pytest.approx(20, rel=0.03)
    assert "fewer than two velocity samples" in est["inner"]["reason"]
    assert "D strain-corrected" in (out / "summary.txt").read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]    # no hidden left
    assert main(_args(frames, out)) == 2                    # a report exists: refused ...
    assert main(_args(frames, out, "--force")) == 0         # ... unless --force replaces it
    assert "output" in capsys.readouterr().out


def test_a_bad_destination_is_refused_before_any_frame_is_read(tmp_path, capsys):
    out = tmp_path / "report"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    missing = tmp_path / "no_frames_here"          # reading it would fail differently
    missing.mkdir()
    assert main(_args(missing, out)) == 2
    err = capsys.readouterr().err
    assert "report is not empty" in err and "holds no image frames" not in err
    assert (out / "mine.txt").read_text() == "keep"


@pytest.mark.parametrize("drop, word", [("--x-mm", "--x-mm"), ("--cols", "--cols"),
                                        ("--every-h", "--every-h")])
def test_missing_options_are_one_line_errors(tmp_path, capsys, drop, word):
    frames = _frames(tmp_path / "frames", n=3)
    args = _args(frames, tmp_path / "r")
    i = args.index(drop)
    del args[i:i + 2]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mol_drum: error:") and word in err and "\n" not in err
    assert not (tmp_path / "r").exists()


def test_a_section_photo_needs_its_calibration(tmp_path, capsys):
    frames = _frames(tmp_path / "frames", n=3)
    Image.fromarray(np.zeros((20, 40), np.uint8)).save(tmp_path / "cut.png")
    assert main(_args(frames, tmp_path / "r", "--section", str(tmp_path / "cut.png"))) == 2
    assert "--section-x-mm" in capsys.readouterr().err
