"""The cut cross-section phi(r, x) as data: a photograph after the run (Fig. 1c) or a model's.

:class:`CrossSection` holds the values on a lattice of axial positions ``x`` (mm) and radii
``r`` (mm, ascending: row 0 is the innermost), with the time of the section, what it is
(``kind="photo"`` intensities or ``"model"`` tracer fractions), an optional noise level and an
optional mask (True = invalid pixel, as :mod:`numpy.ma` and
:class:`~mol_drum.analysis.diagram.Diagram`; ``valid=`` gives the complement). Sources:
:meth:`CrossSection.from_image` (the photograph; the paper's 2.8x vertical stretch is
whatever the calibration says it is), :meth:`CrossSection.from_result` (a run's snapshot),
:meth:`CrossSection.from_csv` (the round trip of :meth:`CrossSection.to_csv`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import require_choice, require_interval, require_number
from ..numerics.edges import edges_from_centres
from ..run.result import Result
from .images import read_image
from .lattice import (
    Lattice,
    calibration,
    check_finite,
    check_sigma,
    check_values,
    lattice_mask,
    vector,
)

__all__ = ["CrossSection", "SECTION_KINDS"]

#: What the values of a cross-section are.
SECTION_KINDS = ("photo", "model")

_MASK_CHANGED = ("CrossSection(mask=) now means True = invalid pixel, as numpy.ma and Diagram "
                 "(before this release it meant True = valid): check the mask you pass, or "
                 "pass valid= (True = pixel used), which does not warn; mask= warns until the "
                 "next release")


@dataclass(frozen=True, eq=False, init=False, repr=False)
class CrossSection(Lattice):
    """phi(r, x) (or a photo's intensity) on a (radius, axial position) lattice
    (:class:`~mol_drum.analysis.lattice.Lattice`). Immutable (a frozen dataclass; prefer
    :meth:`with_values` to :func:`dataclasses.replace`, which passes ``mask=`` and so warns).

    Parameters
    ----------
    x : array_like (n_x,)
        Axial cell or pixel centres (mm), strictly increasing.
    r : array_like (n_r,)
        Radial centres (mm), strictly increasing (row 0 innermost).
    values : array_like (n_r, n_x)
        Tracer fraction 0..1 (or intensity with the tracer bright); NaN only where masked.
    t_h : float
        Time of the section (h), >= 0.
    kind : {"photo", "model"}
    sigma : float, optional
        Noise standard deviation of the values, > 0.
    mask : array_like of bool (n_r, n_x), optional
        True marks a pixel to ignore, as :mod:`numpy.ma` and :class:`Diagram
        <mol_drum.analysis.diagram.Diagram>`. **Changed**: before this release True meant a
        valid pixel; passing ``mask=`` warns (FutureWarning) for one release. Pass ``valid=``
        for the pixels used.
    valid : array_like of bool (n_r, n_x), optional
        True marks a pixel used (None, and ``mask`` None: all valid). Not with ``mask``.
    x_faces, r_faces : array_like (n_x + 1,), (n_r + 1,), optional
        The cell edges (mm) when they are not the midpoints between the centres (a model's
        non-uniform radial cells: r_b is a face); None: midpoints.

    Raises
    ------
    ValueError
        Naming the argument.
    """

    x: np.ndarray
    r: np.ndarray
    values: np.ndarray
    t_h: float
    kind: str = "photo"
    sigma: float | None = None
    mask: np.ndarray | None = None
    x_faces: np.ndarray | None = None
    r_faces: np.ndarray | None = None

    ROWS, ROW_HEADER, NOISE_AXIS = "r", "r_mm", 1
    _EQ = ("kind", "t_h", "x_faces", "r_faces")

    def __init__(self, x, r, values, *, t_h, kind: str = "photo", sigma=None, mask=None,
                 valid=None, x_faces=None, r_faces=None):
        if mask is not None:
            warnings.warn(_MASK_CHANGED, FutureWarning, stacklevel=2)
        self._init(x, r, values, t_h, kind, sigma, mask, valid, x_faces, r_faces)

    def _init(self, x, r, values, t_h, kind, sigma, mask, valid, x_faces, r_faces):
        """The constructor without the warning (``mask`` already in numpy's meaning)."""
        x, r = vector("x", x), vector("r", r)
        values = check_values(values, (r.size, x.size), "(len(r), len(x))")
        mask = lattice_mask(values.shape, mask, valid)
        t_h = require_number("t_h", t_h, 0.0, unit="h")
        require_choice("kind", kind, SECTION_KINDS)
        check_finite(values, mask)
        sigma = check_sigma(sigma, values.shape, mask, array=False)
        faces = {}
        for name, f, c in (("x_faces", x_faces, x), ("r_faces", r_faces, r)):
            if f is not None:
                f = vector(name, f)
                if f.size != c.size + 1 or np.any(f[:-1] >= c) or np.any(f[1:] <= c):
                    raise ValueError(f"{name} must be {c.size + 1} increasing edges around "
                                     f"the centres")
            faces[name] = f
        for name, v in (("x", x), ("r", r), ("values", values), ("mask", mask),
                        *faces.items()):
            if v is not None:
                v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "t_h", t_h)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "sigma", sigma)

    def _replace(self, **changes) -> "CrossSection":
        args = dict(x=self.x, r=self.r, values=self.values, t_h=self.t_h, kind=self.kind,
                    sigma=self.sigma, mask=self.mask, x_faces=self.x_faces,
                    r_faces=self.r_faces) | changes
        if "valid" in changes:
            args["mask"] = None
        args.setdefault("valid", None)
        out = object.__new__(CrossSection)
        out._init(**args)
        return out

    # ------------------------------------------------------------------ lattice
    @property
    def x_edges(self) -> np.ndarray:
        """Column edges (mm): ``x_faces``, or midpoints, half a spacing beyond the ends."""
        return edges_from_centres(self.x, ends="half") if self.x_faces is None else self.x_faces

    @property
    def r_edges(self) -> np.ndarray:
        """Row edges (mm), ascending: r_edges[0] the inner wall, r_edges[-1] the outer
        (``r_faces``, or midpoints)."""
        return edges_from_centres(self.r, ends="half") if self.r_faces is None else self.r_faces

    def __repr__(self):
        return (f"CrossSection(kind={self.kind!r}, t = {self.t_h:g} h, {self.shape[0]} rows "
                f"r = {self.r[0]:g}..{self.r[-1]:g} mm, {self.shape[1]} columns x = "
                f"{self.x[0]:g}..{self.x[-1]:g} mm"
                f"{'' if self.mask is None else f', {int(self.mask.sum())} masked'})")

    # ------------------------------------------------------------------ sources
    @classmethod
    def from_image(cls, path, *, x_mm, r_mm, t_h, crop=None, channel="luma",
                   invert: bool = False, sigma=None, dark=None) -> "CrossSection":
        """Read the photograph of a cut cross-section (outer cylinder at the top, Fig. 1c).

        Parameters
        ----------
        path : str or path-like
            The photo (read by :func:`mol_drum.analysis.images.read_image`; pixels that are not
            fully opaque are masked).
        x_mm : (float, float)
            Axial positions (mm) of the left edge of the first kept column and the right edge
            of the last.
        r_mm : (float, float)
            Radii (mm) of the top edge of the first kept row and the bottom edge of the last,
            e.g. (40, 20): the outer wall at the top. A photo stretched vertically (the paper's
            2.8x) needs nothing else: the stretch is this calibration.
        t_h : float
            Time of the section (h).
        crop, channel, invert
            As for :func:`~mol_drum.analysis.images.read_image`; ``invert`` when the tracer is
            dark on light beads, so that the values have the tracer bright.
        dark : str, path-like or float, optional
            The camera's black level (a lens-cap photo of the same size, or a level in
            [0, 1) of full scale), subtracted before ``invert``
            (:func:`~mol_drum.analysis.images.dark_pixels`).

        Returns
        -------
        CrossSection
            ``kind="photo"``, r ascending (the image's rows flipped when the top is outside).

        Warns
        -----
        UserWarning
            More than :data:`~mol_drum.analysis.saturation.SATURATED_SHARE` of the kept
            pixels at full scale (clipped: they read too dark).
        """
        x0, x1 = calibration("x_mm", x_mm)
        ra, rb = require_interval("r_mm", r_mm, 0.0, either_order=True, unit="mm")
        info: dict = {}
        values, valid = read_image(path, channel=channel, invert=invert, crop=crop, dark=dark,
                                   info=info)
        note = info["saturation"].note(f"section photo {Path(path).name}", invert,
                                       region="image" if crop is None else "crop")
        if note:
            warnings.warn(note, stacklevel=2)
        n_r, n_x = values.shape
        x = x0 + (np.arange(n_x) + 0.5) * (x1 - x0) / n_x
        r = ra + (np.arange(n_r) + 0.5) * (rb - ra) / n_r
        if ra > rb:                               # top row outermost: store r ascending
            r, values = r[::-1], values[::-1]
            valid = None if valid is None else valid[::-1]
        return cls(x, r, values, t_h=t_h, kind="photo", sigma=sigma, valid=valid)

    @classmethod
    def from_result(cls, result: Result, t=None) -> "CrossSection":
        """A run's snapshot phi(r, x) at ``t`` (h; default the last kept), ``kind="model"``."""
        if not isinstance(result, Result):
            raise ValueError(f"result must be a Result, got {type(result).__name__}")
        if not result.snapshots:
            raise ValueError("result kept no snapshot (Observe(snapshots=()))")
        times = sorted(result.snapshots)
        if t is None:
            t = times[-1]
        t = require_number("t", t, 0.0, unit="h")
        near = min(times, key=lambda s: abs(s - t))
        if abs(near - t) > 1e-9 * max(1.0, abs(t)):
            raise ValueError(f"t = {t:g} h is not a kept snapshot: the run kept "
                             f"{', '.join(f'{s:g}' for s in times)} h")
        return cls(result.x, result.r, result.snapshots[near], t_h=near, kind="model",
                   x_faces=result.x_faces, r_faces=result.r_faces)

    # ------------------------------------------------------------------ files
    def _csv_meta(self) -> list[str]:
        lines = [f"mol_drum cross-section: t_h={self.t_h!r}, kind={self.kind}, "
                 f"sigma={self.sigma!r}"]
        for name in ("x_faces", "r_faces"):
            if getattr(self, name) is not None:
                lines.append(f"{name}=" + " ".join(map(repr, getattr(self, name).tolist())))
        return lines

    @classmethod
    def from_csv(cls, path) -> "CrossSection":
        """Read a :meth:`to_csv` file: ``# mol_drum cross-section: t_h=..., kind=...,
        sigma=...`` (and ``# x_faces=...``, ``# r_faces=...``), a header ``r_mm,x_1,...``
        (mm) and one line per radius, ascending; masked pixels ``nan`` (or empty, as files
        written before the CSV went through :mod:`mol_drum.io.tables`).

        Raises
        ------
        ValueError
            Naming the file when it is not one.
        """
        what = ("a mol_drum cross-section table (first line '# mol_drum cross-section: ...', "
                "then 'r_mm,x...')")
        notes, r, x, values, mask = cls._read_csv(path, what, "mol_drum cross-section:")
        faces = {}
        try:
            meta = dict(kv.strip().split("=", 1) for kv in notes[0].split(":", 1)[1].split(","))
            t_h = float(meta["t_h"])
            sigma = None if meta["sigma"] == "None" else float(meta["sigma"])
            kind = meta["kind"]
            for line in notes[1:]:
                name, text = line.split("=", 1)
                if name not in ("x_faces", "r_faces"):
                    raise ValueError(f"unknown comment {name!r}")
                faces[name] = [float(v) for v in text.split()]
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{path}: damaged cross-section table ({exc})") from None
        out = object.__new__(cls)
        out._init(x, r, values, t_h, kind, sigma, mask, None, faces.get("x_faces"),
                  faces.get("r_faces"))
        return out
