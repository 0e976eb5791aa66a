"""A diagram read from a published figure: the axes frame found, its inside calibrated.

A journal figure of a spatio-temporal diagram has axes (a frame of four dark spines), ticks,
labels and often a colour bar around the picture. :func:`find_axes_frame` finds the frame as
matplotlib draws it: two long dark horizontal lines (the top and bottom spines) with the same
ends, joined at both ends by dark vertical lines (the left and right spines); of all such
rectangles the largest is taken (a colour bar's outline is a smaller one). The pixels strictly
inside, ``margin`` pixels clear of the spines (JPEG ringing), are the diagram. The axis limits
the user gives (``x_mm``, ``t_h``) are at the spines' centre lines, where matplotlib puts the
data limits, so each kept pixel gets its exact position.

A figure is usually resampled (its pixels are not the data's); :meth:`Diagram.rebin
<mol_drum.analysis.diagram.Diagram.rebin>` averages it back onto the native lattice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_number
from .diagram import Diagram
from .images import channel_of, check_crop, load_pixels
from .lattice import calibration

__all__ = ["AxesFrame", "find_axes_frame", "diagram_from_figure"]

#: A pixel darker than this (luma, 0..1) can be part of a spine.
DARK = 0.35


@dataclass(frozen=True)
class AxesFrame:
    """The spines of a plot, in pixel coordinates (0 = top-left corner of the image).

    ``top``, ``bottom`` are the first and last pixel rows of the horizontal spines' centre
    lines as float positions of pixel edges (a one-pixel line at row k has centre k + 0.5);
    ``left``, ``right`` the same for the vertical spines. ``inner`` is the pixel box (row0,
    row1, col0, col1) strictly inside the spines.
    """

    top: float
    bottom: float
    left: float
    right: float
    inner: tuple


def _longest_runs(mask):
    """Length of the longest run of True in each row of ``mask``."""
    n_rows, n = mask.shape
    padded = np.zeros((n_rows, n + 2), np.int8)
    padded[:, 1:-1] = mask
    d = np.diff(padded, axis=1)
    out = np.zeros(n_rows, int)
    for i in range(n_rows):
        s, e = np.flatnonzero(d[i] == 1), np.flatnonzero(d[i] == -1)
        if s.size:
            out[i] = int(np.max(e - s))
    return out


def _lines(mask, min_len, max_thick):
    """Dark lines along the rows: groups of consecutive rows whose longest dark run is at least
    ``min_len``, at most ``max_thick`` rows thick (a thicker group is a dark region, not a
    spine): (row0, row1, longest run)."""
    runs = _longest_runs(mask)
    long = runs >= min_len
    out = []
    i = 0
    while i < long.size:
        if not long[i]:
            i += 1
            continue
        j = i + 1
        while j < long.size and long[j]:
            j += 1
        if j - i <= max_thick:
            out.append((i, j, int(runs[i:j].max())))
        i = j
    return out


def find_axes_frame(grey, *, dark: float = DARK, margin: int = 2, min_fraction: float = 0.2):
    """The largest rectangle of dark spines in a grey image (values 0..1, dark = 0).

    Parameters
    ----------
    grey : ndarray (h, w)
    dark : float
        Threshold of a spine pixel.
    margin : int
        Pixels kept clear of the spines inside the frame.
    min_fraction : float
        A spine is at least this fraction of the image's width (or height) long.

    Returns
    -------
    AxesFrame

    Raises
    ------
    ValueError
        No frame: the message says what was found (how many long lines, where).

    Notes
    -----
    Candidate spines are lines of dark pixels (at most 1 % of the image thick); a rectangle
    of two horizontal and two vertical candidates is a frame when each side is at least 90 %
    dark between the other two sides' centre lines (ticks and labels outside do not matter).
    """
    g = np.nan_to_num(np.asarray(grey, dtype=float), nan=1.0)
    h, w = g.shape
    mask = g < dark
    thick = max(3, int(0.01 * max(h, w)))
    rows = _lines(mask, max(8, min_fraction * w), thick)
    cols = _lines(mask.T, max(8, min_fraction * h), thick)
    row_sum = np.concatenate([np.zeros((h, 1)), np.cumsum(mask, axis=1)], axis=1)
    col_sum = np.concatenate([np.zeros((w, 1)), np.cumsum(mask.T, axis=1)], axis=1)

    def covered(sums, line, lo, hi):
        lo, hi = int(np.floor(lo)), int(np.ceil(hi))
        if hi - lo < 2:
            return False
        return max((sums[k, hi] - sums[k, lo]) / (hi - lo)
                   for k in range(line[0], line[1])) >= 0.9

    mid = lambda line: 0.5 * (line[0] + line[1])  # noqa: E731
    best = None
    for ia, top in enumerate(rows):
        for bot in rows[ia + 1:]:
            for ic, left in enumerate(cols):
                for right in cols[ic + 1:]:
                    area = (bot[0] - top[1]) * (right[0] - left[1])
                    if best is not None and area <= best[0]:
                        continue
                    if (covered(row_sum, top, mid(left), mid(right))
                            and covered(row_sum, bot, mid(left), mid(right))
                            and covered(col_sum, left, mid(top), mid(bot))
                            and covered(col_sum, right, mid(top), mid(bot))):
                        best = (area, top, bot, left, right)
    if best is None:
        raise ValueError(_nothing_found(rows, cols, h, w))
    _, top, bot, left, right = best
    inner = (top[1] + margin, bot[0] - margin, left[1] + margin, right[0] - margin)
    if inner[1] - inner[0] < 2 or inner[3] - inner[2] < 2:
        raise ValueError(f"the axes frame found (rows {top[0]}..{bot[1]}, columns "
                         f"{left[0]}..{right[1]}) holds fewer than 2 x 2 pixels")
    return AxesFrame(top=mid(top), bottom=mid(bot), left=mid(left), right=mid(right),
                     inner=inner)


def _nothing_found(rows, cols, h, w):
    def where(lines, axis):
        shown = ", ".join(f"{axis} {a}..{b - 1} ({n} px long)" for a, b, n in lines[:4])
        return f"{len(lines)} ({shown}{' ...' if len(lines) > 4 else ''})" if lines else "none"
    return (f"no axes frame found in the {w} x {h} image: long dark horizontal lines: "
            f"{where(rows, 'rows')}; vertical: {where(cols, 'columns')}; a frame needs two "
            "horizontal spines joined by two vertical ones, each side 90 % dark. Pass crop= "
            "to search one panel, or read the pixels with Diagram.from_image(crop=...)")


def diagram_from_figure(path, *, x_mm, t_h, invert: bool = False, channel="luma", crop=None,
                        margin: int = 2) -> Diagram:
    """The diagram inside the axes of a published figure, calibrated to its axis limits.

    Parameters
    ----------
    path : str or path-like
        The figure (PNG, JPEG, ...; :func:`mol_drum.analysis.images.load_pixels`).
    x_mm : (float, float)
        The x axis limits (mm): the values at the left and right spines.
    t_h : (float, float)
        The time axis limits (h) at the top and bottom spines (time downward, as the paper).
    invert : bool
        1 - value (tracer dark, as in a ``gray_r`` figure).
    channel : str or callable
        Intensity of the kept pixels (:mod:`mol_drum.analysis.images`); the frame is found on
        luma whatever the channel.
    crop : (row0, row1, col0, col1), optional
        Search the frame only inside this pixel box (one panel of a multi-panel figure).
    margin : int
        Pixels dropped inside each spine (>= 0).

    Returns
    -------
    Diagram
        ``kind="intensity"``, one column per figure pixel (see :meth:`Diagram.rebin`).

    Raises
    ------
    ValueError
        No frame found (saying what was found), or bad options (named).
    """
    x0, x1 = calibration("x_mm", x_mm)
    t0, t1 = calibration("t_h", t_h)
    margin = require_number("margin", margin, 0, integer=True, unit="pixels")
    data, alpha, scale = load_pixels(path)
    if crop is not None:
        r0, r1, c0, c1 = check_crop(crop, data.shape[:2])
        data = data[r0:r1, c0:c1]
        alpha = None if alpha is None else alpha[r0:r1, c0:c1]
    luma = channel_of(data, scale, "luma")
    if alpha is not None:
        luma = np.where(alpha == 255, luma, 1.0)
    try:
        frame = find_axes_frame(luma, margin=int(margin))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    a, b, c, d = frame.inner
    values = channel_of(data[a:b, c:d], scale, channel, path)
    if invert:
        values = 1.0 - values
    valid = None if alpha is None else alpha[a:b, c:d] == 255
    sx = (x1 - x0) / (frame.right - frame.left)
    st = (t1 - t0) / (frame.bottom - frame.top)
    if valid is not None:
        values = np.where(valid, values, np.nan)
        valid = None if valid.all() else valid
    return Diagram.on_pixels(values, valid,
                             x_mm=(x0 + (c - frame.left) * sx, x0 + (d - frame.left) * sx),
                             t_h=(t0 + (a - frame.top) * st, t0 + (b - frame.top) * st))
