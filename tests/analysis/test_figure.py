"""Diagram.from_figure finds the axes of a journal-style figure and calibrates its inside."""

import numpy as np
import pytest

from mol_drum.analysis.diagram import Diagram

L, T_END = 345.0, 4.0


def _truth(x, t):
    """A diagram with pulses moving outward and widening (tracer fraction 0..1)."""
    c = np.array([86.25, 172.5, 258.75])
    centre = c[None, None, :] + 12 * (c - 172.5)[None, None, :] / 86.25 * t[:, None, None]
    var = 9 + 40 * t[:, None, None]
    return np.exp(-(x[None, :, None] - centre) ** 2 / (2 * var)).sum(-1) * np.sqrt(9 / var[..., 0])


def _journal_figure(path, dpi=150, fmt="jpg"):
    from matplotlib.figure import Figure

    x = (np.arange(345) + 0.5) * L / 345
    t = (np.arange(240) + 0.5) * T_END / 240
    fig = Figure(figsize=(3.4, 3.0), layout="constrained")
    ax = fig.add_subplot()
    m = ax.imshow(_truth(x, t), cmap="gray_r", vmin=0, vmax=1, aspect="auto",
                  extent=(0, L, T_END, 0), interpolation="nearest")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("t (h)")
    ax.set_title("(b)")
    fig.colorbar(m, ax=ax, label=r"$\phi$")
    fig.savefig(path, dpi=dpi, pil_kwargs={"quality": 90} if fmt == "jpg" else {})
    return x, t


def test_the_axes_frame_is_found_and_calibrated(tmp_path):
    _journal_figure(tmp_path / "fig.jpg")
    d = Diagram.from_figure(tmp_path / "fig.jpg", x_mm=(0, L), t_h=(0, T_END), invert=True)
    # the diagram fills the axes: first and last kept pixel centres within 3 px of the limits
    px = L / d.shape[1]
    assert 0 < d.x[0] < 4 * px and L - 4 * px < d.x[-1] < L
    back = d.rebin(np.linspace(d.t[0] - 0.5 * (d.t[1] - d.t[0]), T_END * 0.99, 61),
                   np.linspace(d.x_edges[0], d.x_edges[-1], 70))
    truth = _truth(back.x, back.t)
    r = np.corrcoef(back.values.ravel(), truth.ravel())[0, 1]
    assert r > 0.99
    # the centre pulse stays at 172.5 mm: a calibration error would move it
    row = back.values[5]
    assert abs(back.x[np.argmax(row[20:50]) + 20] - 172.5) < 2 * L / 70


def test_no_frame_says_what_was_found(tmp_path):
    from PIL import Image

    img = np.full((100, 200), 255, np.uint8)
    img[20:22, 10:190] = 0                     # one long line, no rectangle
    Image.fromarray(img).save(tmp_path / "line.png")
    with pytest.raises(ValueError, match=r"line.png: no axes frame found .*rows 20..21 "
                                         r"\(180 px long\).*vertical: none"):
        Diagram.from_figure(tmp_path / "line.png", x_mm=(0, L), t_h=(0, 1))
