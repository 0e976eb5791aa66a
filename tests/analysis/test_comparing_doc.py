"""The Python examples of docs/comparing.md run as written, one namespace for the page."""

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "comparing.md"


def test_comparing_examples_run(capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert len(blocks) == 3
    namespace = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), namespace)   # noqa: S102
    out = capsys.readouterr().out
    # the synthetic camera: gain 0.8 and offset 0.1 come back from the calibration
    gain, offset = (float(v) for v in re.search(r"gain ([\d.]+), offset ([\d.]+)",
                                                 out).groups())
    assert gain == pytest.approx(0.8, abs=0.08) and offset == pytest.approx(0.1, abs=0.03)
    assert "diffusion.surface_axial: 30 -> 45" in out
    assert set(namespace["figures"]) == {"compare_diagram.png", "compare_cross_section.png"}
