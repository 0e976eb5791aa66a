"""A spatio-temporal diagram as data: x across (mm), time downward (h), as the paper's Fig. 1b.

:class:`Diagram` holds what a camera (or a run) saw: ``values[i, j]`` at time ``t[i]`` (h) and
axial position ``x[j]`` (mm, pixel or cell centres), either the tracer fraction phi
(``kind="phi"``) or a raw intensity (``kind="intensity"``, what a photograph gives). Sources:

* :meth:`Diagram.from_csv` reads mol_drum's own run-folder ``diagram.csv`` exactly (first
  column ``time_h``, header of x in mm; :mod:`mol_drum.io.export`); :meth:`Diagram.to_csv`
  writes the same format;
* :meth:`Diagram.from_image` reads a PNG/TIFF/JPEG diagram (:mod:`mol_drum.analysis.images`),
  the calibration being the positions of the outer pixel edges;
* :meth:`Diagram.from_frames` stacks camera frames or a video (:mod:`mol_drum.analysis.frames`);
* :meth:`Diagram.from_figure` reads the diagram inside a published figure's axes
  (:mod:`mol_drum.analysis.figure`); :meth:`Diagram.rebin` averages it back to its lattice;
* :meth:`Diagram.from_result` takes the diagram of a :class:`~mol_drum.run.result.Result`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .._checks import require_choice, require_flag, require_number
from ..numerics.edges import edges_from_centres
from ..run.budget import available_memory, format_bytes
from ..run.result import Result
from .images import CHANNELS, read_image
from .lattice import (
    Lattice,
    calibration,
    check_finite,
    check_sigma,
    check_values,
    lattice_mask,
    pixel_centres,
    vector,
)
from .metrics import overlap_matrix

__all__ = ["Diagram", "KINDS", "CHANNELS"]

#: What the values of a diagram are.
KINDS = ("phi", "intensity")


class Diagram(Lattice):
    """Values on a (time, x) lattice, with optional per-pixel noise and a mask
    (:class:`~mol_drum.analysis.lattice.Lattice`).

    Parameters
    ----------
    x : array_like, shape (n_x,)
        Axial positions of the columns (mm): pixel or cell centres, strictly increasing.
    t : array_like, shape (n_t,)
        Times of the rows (h), strictly increasing, >= 0.
    values : array_like, shape (n_t, n_x)
        phi (dimensionless) or intensity (any affine unit).
    kind : {"phi", "intensity"}
    sigma : float or array_like (n_t, n_x), optional
        Noise standard deviation of the values (their unit), > 0. ``None``: unknown;
        :meth:`noise_sigma` estimates it from the data.
    mask : array_like of bool, shape (n_t, n_x), optional
        True marks pixels to ignore (as :mod:`numpy.ma`); only they may be NaN.
    valid : array_like of bool, shape (n_t, n_x), optional
        The complement: True marks the pixels used (give ``mask`` or ``valid``, not both).
    inverted : float, optional
        The level c of a record read with ``invert`` (values = c - raw light; c = 1 for the
        package's readers: the full scale, or the exposure card's level): the fit's row
        exposure then multiplies the raw light c - values
        (:class:`~mol_drum.inverse.photometry.Photometry`). ``None``: the values are the
        light as read.

    Raises
    ------
    ValueError
        Naming the argument: wrong shape, NaN or inf outside the mask, x or t not strictly
        increasing, t < 0, sigma not > 0, unknown kind.
    """

    ROWS, ROW_HEADER, NOISE_AXIS = "t", "time_h", 0
    _EQ = ("kind", "inverted")

    def __init__(self, x, t, values, *, kind: str = "phi", sigma=None, mask=None,
                 valid=None, inverted=None):
        x = vector("x", x)
        t = vector("t", t)
        if t[0] < 0:
            raise ValueError(f"t must be times >= 0 h, got t[0] = {t[0]!r}")
        values = check_values(values, (t.size, x.size), "(len(t), len(x))")
        require_choice("kind", kind, KINDS)
        mask = lattice_mask(values.shape, mask, valid)
        check_finite(values, mask)
        sigma = check_sigma(sigma, values.shape, mask)
        self.x, self.t, self.values = x, t, values
        self.kind, self.sigma, self.mask = kind, sigma, mask
        self.inverted = None if inverted is None else require_number("inverted", inverted,
                                                                     0.0, lo_open=True)
        for a in (self.x, self.t, self.values):
            a.setflags(write=False)

    # ------------------------------------------------------------------ properties
    @property
    def x_edges(self) -> np.ndarray:
        """Column edges (mm): midpoints inside, half a spacing beyond the outer centres."""
        return edges_from_centres(self.x, ends="half")

    @property
    def length(self) -> float:
        """x_edges[-1] - x_edges[0] (mm): the drum length a full-width diagram spans."""
        e = self.x_edges
        return float(e[-1] - e[0])

    def window(self, x=None, t=None) -> "Diagram":
        """The sub-diagram with x in [x0, x1] (mm) and t in [t0, t1] (h) (None: all)."""
        cols = _select(self.x, x, "x")
        rows = _select(self.t, t, "t")
        pick = np.ix_(rows, cols)
        sigma = self.sigma if self.sigma is None or np.ndim(self.sigma) == 0 \
            else self.sigma[pick]
        return Diagram(self.x[cols], self.t[rows], self.values[pick], kind=self.kind,
                       sigma=sigma, mask=None if self.mask is None else self.mask[pick],
                       inverted=self.inverted)

    def _replace(self, **changes) -> "Diagram":
        args = dict(x=self.x, t=self.t, values=self.values, kind=self.kind, sigma=self.sigma,
                    mask=self.mask, inverted=self.inverted) | changes
        if "valid" in changes:
            args["mask"] = None
        return Diagram(args.pop("x"), args.pop("t"), args.pop("values"), **args)

    def __repr__(self):
        return (f"Diagram(kind={self.kind!r}, {self.shape[0]} rows t = {self.t[0]:g}.."
                f"{self.t[-1]:g} h, {self.shape[1]} columns x = {self.x[0]:g}..{self.x[-1]:g}"
                f" mm{'' if self.mask is None else f', {int(self.mask.sum())} masked'})")

    # ------------------------------------------------------------------ sources
    @classmethod
    def from_result(cls, result: Result) -> "Diagram":
        """The surface diagram of a run: phi at the outer wall (``kind="phi"``)."""
        if not isinstance(result, Result):
            raise ValueError(f"result must be a Result, got {type(result).__name__}")
        if not result.diagram.size:
            raise ValueError("result kept no diagram (Observe(diagram_every=None))")
        return cls(result.x, result.diagram_times, result.diagram, kind="phi")

    @classmethod
    def from_csv(cls, path, *, kind: str = "phi", sigma=None) -> "Diagram":
        """Read a ``diagram.csv`` of a mol_drum run folder (or of :meth:`to_csv`) exactly.

        The first line is ``time_h,x_1,x_2,...`` (x in mm), each further line a time (h) and
        the row's values. Empty fields and ``nan`` are masked; a comment line
        ``# inverted=c`` (:meth:`to_csv` of a record read with ``invert``) sets ``inverted``.

        Raises
        ------
        ValueError
            Naming the file: no ``time_h`` first column, unreadable numbers, ragged rows.
        """
        notes, t, x, values, mask = cls._read_csv(path, "a diagram table (mol_drum's "
                                                        "diagram.csv)")
        level = [n.split("=", 1)[1] for n in notes if n.startswith("inverted=")]
        try:
            inverted = float(level[0]) if level else None
        except ValueError:
            raise ValueError(f"{path}: the comment line 'inverted=' must hold a number, got "
                             f"{level[0]!r}") from None
        return cls(x, t, values, kind=kind, sigma=sigma, mask=mask, inverted=inverted)

    def _csv_meta(self) -> list[str]:
        return [] if self.inverted is None else [f"inverted={self.inverted!r}"]

    @classmethod
    def from_image(cls, path, *, x_mm, t_h, channel: str | Callable = "luma",
                   invert: bool = False, crop=None, sigma=None, mask=None) -> "Diagram":
        """Read a spatio-temporal diagram image (time downward, x to the right).

        Parameters
        ----------
        path : str or path-like
            PNG, TIFF or JPEG, read by :func:`mol_drum.analysis.images.read_image` (8- and
            16-bit grey, RGB, palette; pixels that are not fully opaque are masked).
        x_mm : (float, float)
            Axial positions (mm) of the left edge of the first kept pixel column and of the
            right edge of the last one; column j's centre is x_left + (j + 1/2) dx.
        t_h : (float, float)
            Times (h) of the top edge of the first kept row and the bottom edge of the last.
        channel : str or callable
            One of :data:`CHANNELS` (see :mod:`mol_drum.analysis.images`) or a function of
            the float RGB array (n_t, n_x, 3) in [0, 1] returning (n_t, n_x).
        invert : bool
            Use 1 - value: when the tracer is dark on a light background.
        crop : (row0, row1, col0, col1), optional
            Keep pixel rows row0..row1-1 and columns col0..col1-1 (the diagram inside a
            figure's axes); the calibration refers to the kept pixels.
        sigma, mask
            As for :class:`Diagram` (of the kept pixels); ``mask`` adds to the pixels the
            image's alpha channel masks.

        Returns
        -------
        Diagram
            ``kind="intensity"``, values in [0, 1]; ``inverted=1.0`` with ``invert``.
        """
        invert = require_flag("invert", invert)
        x0, x1 = calibration("x_mm", x_mm)
        t0, t1 = calibration("t_h", t_h)
        values, valid = read_image(path, channel=channel, invert=invert, crop=crop)
        out = cls.on_pixels(values, valid, x_mm=(x0, x1), t_h=(t0, t1), sigma=sigma,
                            mask=mask)
        return out._replace(inverted=1.0) if invert else out

    @classmethod
    def on_pixels(cls, values, valid=None, *, x_mm, t_h, sigma=None, mask=None) -> "Diagram":
        """A ``kind="intensity"`` Diagram of a pixel array (n_t, n_x) whose outer edges are at
        ``x_mm`` (mm) and ``t_h`` (h); ``valid`` False and ``mask`` True are masked."""
        x0, x1 = calibration("x_mm", x_mm)
        t0, t1 = calibration("t_h", t_h)
        n_t, n_x = values.shape
        bad = lattice_mask(values.shape, valid=valid)
        m = lattice_mask(values.shape, mask)
        if m is not None:
            bad = m if bad is None else (bad | m)
        return cls(pixel_centres(x0, x1, n_x), pixel_centres(t0, t1, n_t), values,
                   kind="intensity", sigma=sigma, mask=bad)

    @classmethod
    def from_frames(cls, frames, *, x_mm, cols, rows, every_h=None, times_h=None, times=None,
                    t0=None, t0_h: float = 0.0, channel="luma", invert: bool = False,
                    exposure=None, flat=None, dark=None, skip_bad: bool = False,
                    progress=None) -> "Diagram":
        """A diagram stacked from camera frames or a video, one row per frame (Fig. 1b); see
        :func:`mol_drum.analysis.frames.diagram_from_frames` for the parameters."""
        from .frames import diagram_from_frames

        return diagram_from_frames(frames, x_mm=x_mm, cols=cols, rows=rows, every_h=every_h,
                                   times_h=times_h, times=times, t0=t0, t0_h=t0_h,
                                   channel=channel, invert=invert, exposure=exposure,
                                   flat=flat, dark=dark, skip_bad=skip_bad,
                                   progress=progress)

    @classmethod
    def from_figure(cls, path, *, x_mm, t_h, invert: bool = False, channel="luma", crop=None,
                    margin: int = 2) -> "Diagram":
        """The diagram inside the axes frame of a published figure, calibrated to the axis
        limits; see :func:`mol_drum.analysis.figure.diagram_from_figure`."""
        from .figure import diagram_from_figure

        return diagram_from_figure(path, x_mm=x_mm, t_h=t_h, invert=invert, channel=channel,
                                   crop=crop, margin=margin)

    def rebin(self, t_edges=None, x_edges=None) -> "Diagram":
        """The diagram averaged conservatively onto coarser cells (an up-sampled figure back to
        its native lattice).

        Parameters
        ----------
        t_edges : int or array_like, optional
            New row edges (h), increasing, or a number of equal rows over the rows' span;
            None keeps the rows. Edges may reach beyond the span (a figure's pixels inside
            its spines do not reach the axis limits): a cell is averaged over the part the
            data cover.
        x_edges : int or array_like, optional
            New column edges (mm) or a number of equal columns; None keeps the columns.

        Returns
        -------
        Diagram
            Each new value the overlap-weighted mean of the valid old ones
            (:func:`mol_drum.analysis.metrics.overlap_matrix`); a new cell without a valid
            pixel is masked. A scalar sigma is kept (not divided: pixels of a resampled figure
            are correlated); an array sigma is dropped.
        """
        t_src = _time_edges(self.t)
        te = _new_edges("t_edges", t_edges, t_src)
        xe = _new_edges("x_edges", x_edges, self.x_edges)
        Wt = overlap_matrix(t_src, te)
        Wx = overlap_matrix(self.x_edges, xe)
        ok = self.valid.astype(float)
        v = np.where(self.valid, self.values, 0.0)
        num = Wt @ v @ Wx.T
        den = Wt @ ok @ Wx.T
        empty = den <= 1e-12 * Wt.sum(axis=1)[:, None] * Wx.sum(axis=1)[None, :]
        out = np.where(empty, np.nan, num / np.where(empty, 1.0, den))
        sigma = self.sigma if self.sigma is None or np.ndim(self.sigma) == 0 else None
        return Diagram(0.5 * (xe[1:] + xe[:-1]), 0.5 * (te[1:] + te[:-1]), out, kind=self.kind,
                       sigma=sigma, mask=empty if empty.any() else None,
                       inverted=self.inverted)


def _select(axis, bounds, name):
    if bounds is None:
        return np.arange(axis.size)
    lo, hi = bounds
    idx = np.where((axis >= lo - 1e-12) & (axis <= hi + 1e-12))[0]
    if idx.size == 0:
        raise ValueError(f"{name} window {bounds} holds no {name} of the diagram "
                         f"({axis[0]:g}..{axis[-1]:g})")
    return idx


def _new_edges(name, edges, src):
    if edges is None:
        return src
    # a number of cells above the source's is a typo (and its overlap matrices would not
    # fit: 1e8 x 1e8 asked for 135 GiB); given edges may be finer (another record's cells),
    # as long as the dense overlap matrix and its temporaries (5 copies) fit in memory
    cells = src.size - 1
    if isinstance(edges, (int, np.integer)) and not isinstance(edges, bool):
        n = require_number(f"{name} (a number of cells)", edges, 1, cells, integer=True)
        return np.linspace(src[0], src[-1], n + 1)
    e = vector(name, edges)
    need, free = 5 * 8 * (e.size - 1) * cells, available_memory()
    if free is not None and need > free:
        raise ValueError(f"{name}: {e.size - 1} cells onto {cells} need {format_bytes(need)} "
                         f"for the overlap matrix, more than the {format_bytes(free)} "
                         "available; rebin onto fewer cells")
    if e.size < 2 or e[0] >= src[-1] or e[-1] <= src[0]:
        raise ValueError(f"{name} must be at least 2 increasing edges overlapping "
                         f"{src[0]:g}..{src[-1]:g}")
    return e


def _time_edges(t):
    """Row edges (h) of row times ``t``: half a spacing beyond the ends, not before t = 0."""
    edges = edges_from_centres(t, ends="half")
    edges[0] = max(edges[0], 0.0)
    return edges
