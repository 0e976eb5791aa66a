"""``analyse`` checks its options and its memory before it reads a frame (issue 28:
reliability-3 R3-15; docs/cli.md: every command checks the memory of the whole command before
any work)."""

import numpy as np
import pytest
from PIL import Image

from mol_drum.__main__ import main
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.memory import BYTES_PER_VALUE, estimate_analysis
from mol_drum.run.budget import BASE_BYTES


def _frames(folder, n=4, h=12, w=345):
    folder.mkdir()
    for i in range(n):
        Image.fromarray(np.full((h, w), 200, np.uint8)).save(folder / f"f{i}.png")
    return folder


def _args(frames, out, *extra):
    return ["analyse", str(frames), "--x-mm", "0,345", "--cols", "0,345", "--rows", "2,10",
            "--every-h", "0.01", "--invert", "--quiet", "--out", str(out), *extra]


@pytest.fixture
def no_reading(monkeypatch):
    """Reading any frame or image fails the test: the check must come first."""
    def refuse(*args, **kwargs):
        raise AssertionError("a frame was read before the check")

    for name in ("from_frames", "from_image", "from_figure"):
        monkeypatch.setattr(Diagram, name, classmethod(refuse))


@pytest.mark.parametrize("extra, words", [
    (["--rebin", "100000000,100000000"], "--rebin NT = 100000000 is out of range: need"),
    (["--rebin", "0,5"], "--rebin NT = 0 is out of range"),
    (["--rebin", "2,1000"], "--rebin NX = 1000 is out of range: need"),
    (["--rebin", "a,b"], "--rebin must be 2 integers"),
    (["--section", "cut.png"], "--section needs --section-x-mm"),
    (["--section", "cut.png", "--section-x-mm", "0,345", "--section-r-mm", "40"],
     "--section-r-mm must be 2 numbers"),
    (["--model", "run"], "--model needs --section"),
    (["--section", "gone.png", "--section-x-mm", "0,345"], "--section gone.png: no such file"),
    (["--flat", "gone.png"], "--flat gone.png: no such file"),
    (["--section", "cut.png", "--section-x-mm", "0,345", "--model", "gone"],
     "--model gone: not a run folder"),
])
def test_reading_options_are_checked_before_any_frame_is_read(tmp_path, capsys, no_reading,
                                                              monkeypatch, extra, words):
    frames = _frames(tmp_path / "f")
    Image.fromarray(np.full((20, 345), 100, np.uint8)).save(tmp_path / "cut.png")
    monkeypatch.chdir(tmp_path)
    assert main(_args(frames, tmp_path / "r", *extra)) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and not (tmp_path / "r").exists()


def test_the_memory_is_checked_before_any_frame_is_read(tmp_path, capsys, monkeypatch,
                                                       no_reading):
    frames = _frames(tmp_path / "f", n=50)
    need = estimate_analysis(50, 345).total
    monkeypatch.setattr("mol_drum.run.budget.available_memory", lambda: need - 1)
    assert main(_args(frames, tmp_path / "r")) == 2
    err = capsys.readouterr().err.strip()
    assert "this analysis needs about" in err and "the memory available now" in err
    assert "50 frames of INPUT" in err and "--cols 0,345" in err and "\n" not in err
    assert not (tmp_path / "r").exists()


def test_a_rebin_that_needs_too_much_memory_is_refused_naming_it(tmp_path, capsys,
                                                                monkeypatch, no_reading):
    frames = _frames(tmp_path / "f", n=50)
    monkeypatch.setattr("mol_drum.run.budget.available_memory",
                        lambda: estimate_analysis(50, 345, rebin=(40, 300)).total - 1)
    assert main(_args(frames, tmp_path / "r", "--rebin", "40,300")) == 2
    assert "set by --rebin 40,300" in capsys.readouterr().err


def test_the_estimate_grows_with_the_image_and_the_rebin():
    small, big = estimate_analysis(600, 690), estimate_analysis(3000, 5000)
    assert big.total - BASE_BYTES > 30 * (small.total - BASE_BYTES)
    assert big.total - small.total >= BYTES_PER_VALUE * (3000 * 5000 - 600 * 690)
    coarse = estimate_analysis(3000, 5000, rebin=(600, 690))
    assert small.total < coarse.total < big.total / 4
    assert "--rebin 600,690" in coarse.parts["analysis and figures"][1]


@pytest.mark.slow
@pytest.mark.parametrize("case", ["image 601 x 690", "300 frames of 80 x 690"])
def test_the_estimate_holds_within_one_and_a_half_of_the_peak(tmp_path, monkeypatch, case):
    """Peak RSS of a whole `analyse` in a child (validation/memory_analyse_peak.py's
    measurement) <= the estimate it prints <= 1.5 x the peak."""
    import runpy
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    # the script imports its sibling validation/peak_memory.py, as `python validation/...` allows
    monkeypatch.syspath_prepend(str(root / "validation"))
    script = runpy.run_path(str(root / "validation" / "memory_analyse_peak.py"))
    row = script["measure"](case, root, tmp_path, script["_phi"](root))
    assert 1.0 <= row["estimate_over_peak"] <= 1.5
