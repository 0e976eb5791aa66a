"""``fit`` checks its reading options and memory before it reads INPUT, as ``analyse`` does."""

import numpy as np
from PIL import Image

from mol_drum.__main__ import main
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.memory import estimate_analysis


def _frames(folder, n=50, h=12, w=345):
    folder.mkdir()
    for i in range(n):
        Image.fromarray(np.full((h, w), 200, np.uint8)).save(folder / f"f{i}.png")
    return folder


def test_fit_refuses_before_it_reads_a_frame(tmp_path, capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a frame was read before the check")

    monkeypatch.setattr(Diagram, "from_frames", classmethod(refuse))
    monkeypatch.setattr("mol_drum.run.budget.available_memory",
                        lambda: estimate_analysis(50, 345).total - 1)
    frames = _frames(tmp_path / "f")
    code = main(["fit", str(frames), "--x-mm", "0,345", "--cols", "0,345", "--rows", "2,10",
                 "--every-h", "0.01", "--invert", "--out", str(tmp_path / "fit")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert "reading INPUT needs about" in err and "50 frames of INPUT" in err
    assert not (tmp_path / "fit").exists()


def test_fit_refuses_a_bad_rebin_before_it_reads(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(Diagram, "from_frames", classmethod(
        lambda *a, **k: (_ for _ in ()).throw(AssertionError("read before the check"))))
    frames = _frames(tmp_path / "f", n=4)
    code = main(["fit", str(frames), "--x-mm", "0,345", "--cols", "0,345", "--rows", "2,10",
                 "--every-h", "0.01", "--rebin", "100,5", "--out", str(tmp_path / "fit")])
    assert code == 2
    assert "--rebin NT = 100 is out of range" in capsys.readouterr().err
