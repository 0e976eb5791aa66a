"""The cut cross-section phi(r, x) as data: a photograph after the run (Fig. 1c) or a model's.

:class:`CrossSection` holds the values on a lattice of axial positions ``x`` (mm) and radii
``r`` (mm, ascending: row 0 is the innermost), with the time of the section, what it is
(``kind="photo"`` intensities or ``"model"`` tracer fractions), an optional noise level and an
optional validity mask (True = valid pixel). Sources: :meth:`CrossSection.from_image` (the
photograph; the paper's 2.8x vertical stretch is whatever the calibration says it is),
:meth:`CrossSection.from_result` (a run's snapshot), :meth:`CrossSection.from_csv` (the
round trip of :meth:`CrossSection.to_csv`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import KW_ONLY, dataclass
from pathlib import Path

import numpy as np

from .._checks import require_number
from ..numerics.edges import edges_from_centres
from ..run.result import Result
from .diagram import _calibration, _vector
from .images import read_image

__all__ = ["CrossSection", "SECTION_KINDS"]

#: What the values of a cross-section are.
SECTION_KINDS = ("photo", "model")


@dataclass(frozen=True, eq=False)
class CrossSection:
    """phi(r, x) (or a photo's intensity) on a (radius, axial position) lattice.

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
        True marks a valid pixel (None: all valid).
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
    _: KW_ONLY
    t_h: float
    kind: str = "photo"
    sigma: float | None = None
    mask: np.ndarray | None = None
    x_faces: np.ndarray | None = None
    r_faces: np.ndarray | None = None

    def __post_init__(self):
        x, r = _vector("x", self.x), _vector("r", self.r)
        try:
            values = np.array(self.values, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("values must be an array of numbers (n_r x n_x)") from None
        if values.shape != (r.size, x.size):
            raise ValueError(f"values must have shape (len(r), len(x)) = ({r.size}, {x.size}),"
                             f" got {values.shape}")
        t_h = require_number("t_h", self.t_h, 0.0, unit="h")
        if self.kind not in SECTION_KINDS:
            raise ValueError(f"kind must be one of {SECTION_KINDS}, got {self.kind!r}")
        sigma = None if self.sigma is None else require_number("sigma", self.sigma, 0.0,
                                                               lo_open=True)
        mask = self.mask
        if mask is not None:
            mask = np.array(mask)
            if mask.shape != values.shape or mask.dtype != bool:
                raise ValueError(f"mask must be a bool array of shape {values.shape}, "
                                 f"got {mask.dtype} {mask.shape}")
        bad = ~np.isfinite(values) & (True if mask is None else mask)
        if bad.any():
            raise ValueError(f"values must be finite where the mask is valid: {int(bad.sum())}"
                             " NaN or inf pixel(s) (pass mask=, True = valid)")
        faces = {}
        for name, c in (("x_faces", x), ("r_faces", r)):
            f = getattr(self, name)
            if f is not None:
                f = _vector(name, f)
                if f.size != c.size + 1 or np.any(f[:-1] >= c) or np.any(f[1:] <= c):
                    raise ValueError(f"{name} must be {c.size + 1} increasing edges around "
                                     f"the centres")
            faces[name] = f
        for name, v in (("x", x), ("r", r), ("values", values), ("mask", mask), *faces.items()):
            if v is not None:
                v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "t_h", t_h)
        object.__setattr__(self, "sigma", sigma)

    # ------------------------------------------------------------------ lattice
    @property
    def shape(self) -> tuple[int, int]:
        """(n_r, n_x)."""
        return self.values.shape

    @property
    def x_edges(self) -> np.ndarray:
        """Column edges (mm): ``x_faces``, or midpoints, half a spacing beyond the ends."""
        return edges_from_centres(self.x, ends="half") if self.x_faces is None else self.x_faces

    @property
    def r_edges(self) -> np.ndarray:
        """Row edges (mm), ascending: r_edges[0] the inner wall, r_edges[-1] the outer
        (``r_faces``, or midpoints)."""
        return edges_from_centres(self.r, ends="half") if self.r_faces is None else self.r_faces

    @property
    def valid(self) -> np.ndarray:
        """Bool (n_r, n_x): True where a pixel is used."""
        return np.ones(self.shape, bool) if self.mask is None else self.mask

    def noise_sigma(self) -> float:
        """``sigma``, or an estimate sqrt(mean(d^2) / 6) from second differences along x."""
        if self.sigma is not None:
            return self.sigma
        v = self.values
        d = v[:, :-2] - 2 * v[:, 1:-1] + v[:, 2:]
        ok = self.valid[:, :-2] & self.valid[:, 1:-1] & self.valid[:, 2:]
        return float(np.sqrt(np.mean(np.square(d[ok])) / 6.0)) if ok.any() else float("nan")

    def with_values(self, values, kind: str | None = None) -> "CrossSection":
        """The same lattice, time and mask with other ``values``."""
        return dataclasses.replace(self, values=values, kind=kind or self.kind)

    def __eq__(self, other):
        if not isinstance(other, CrossSection):
            return NotImplemented
        same = lambda a, b: (a is None and b is None) or (  # noqa: E731
            a is not None and b is not None and np.array_equal(a, b, equal_nan=True))
        return (self.kind == other.kind and self.t_h == other.t_h
                and self.sigma == other.sigma and np.array_equal(self.x, other.x)
                and np.array_equal(self.r, other.r) and same(self.mask, other.mask)
                and same(self.x_faces, other.x_faces) and same(self.r_faces, other.r_faces)
                and np.array_equal(self.values, other.values, equal_nan=True))

    __hash__ = None

    def __repr__(self):
        return (f"CrossSection(kind={self.kind!r}, t = {self.t_h:g} h, {self.shape[0]} rows "
                f"r = {self.r[0]:g}..{self.r[-1]:g} mm, {self.shape[1]} columns x = "
                f"{self.x[0]:g}..{self.x[-1]:g} mm)")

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
        """
        x0, x1 = _calibration("x_mm", x_mm)
        try:
            ra, rb = (float(v) for v in r_mm)
        except (TypeError, ValueError):
            raise ValueError(f"r_mm must be two radii (top edge, bottom edge) in mm, got "
                             f"{r_mm!r}") from None
        if not (np.isfinite(ra) and np.isfinite(rb) and ra != rb and min(ra, rb) >= 0):
            raise ValueError(f"r_mm = {r_mm!r} is out of range: need two different finite "
                             "radii >= 0 (mm)")
        values, valid = read_image(path, channel=channel, invert=invert, crop=crop, dark=dark)
        n_r, n_x = values.shape
        x = x0 + (np.arange(n_x) + 0.5) * (x1 - x0) / n_x
        r = ra + (np.arange(n_r) + 0.5) * (rb - ra) / n_r
        if ra > rb:                               # top row outermost: store r ascending
            r, values = r[::-1], values[::-1]
            valid = None if valid is None else valid[::-1]
        return cls(x, r, values, t_h=t_h, kind="photo", sigma=sigma, mask=valid)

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
    def to_csv(self, path) -> Path:
        """Write ``# t_h=..., kind=..., sigma=...``, a header ``r_mm,x_1,...`` (mm) and one line
        per radius (ascending); invalid pixels as empty fields. :meth:`from_csv` reads it back
        bit for bit."""
        path = Path(path)
        lines = [f"# mol_drum cross-section: t_h={self.t_h!r}, kind={self.kind}, "
                 f"sigma={self.sigma!r}",
                 ",".join(["r_mm", *map(repr, self.x.tolist())])]
        for name in ("x_faces", "r_faces"):
            if getattr(self, name) is not None:
                lines.insert(1, f"# {name}=" + " ".join(map(repr, getattr(self, name).tolist())))
        for i, rr in enumerate(self.r.tolist()):
            row = [repr(v) if ok else "" for v, ok in zip(self.values[i].tolist(),
                                                          self.valid[i].tolist())]
            lines.append(",".join([repr(rr), *row]))
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return path

    @classmethod
    def from_csv(cls, path) -> "CrossSection":
        """Read a :meth:`to_csv` file. ValueError naming the file when it is not one."""
        path = Path(path)
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: cannot be read ({exc})") from None
        faces = {}
        while len(lines) > 1 and lines[1].startswith("# ") and "_faces=" in lines[1]:
            name, text = lines.pop(1)[2:].split("=", 1)
            try:
                faces[name] = [float(v) for v in text.split()]
            except ValueError:
                raise ValueError(f"{path}: damaged {name} line") from None
        if len(lines) < 3 or not lines[0].startswith("# mol_drum cross-section:") \
                or lines[1].split(",")[0] != "r_mm" or set(faces) - {"x_faces", "r_faces"}:
            raise ValueError(f"{path}: not a mol_drum cross-section table (first line "
                             "'# mol_drum cross-section: ...', then 'r_mm,x...')")
        try:
            meta = dict(kv.strip().split("=", 1) for kv in lines[0].split(":", 1)[1].split(","))
            t_h = float(meta["t_h"])
            sigma = None if meta["sigma"] == "None" else float(meta["sigma"])
            x = [float(v) for v in lines[1].split(",")[1:]]
            rows = [[float(v) if v.strip() else np.nan for v in line.split(",")]
                    for line in lines[2:] if line.strip()]
            kind = meta["kind"]
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{path}: damaged cross-section table ({exc})") from None
        if any(len(row) != len(x) + 1 for row in rows):
            raise ValueError(f"{path}: every row must hold a radius and {len(x)} values")
        table = np.array(rows, dtype=float)
        values = table[:, 1:]
        valid = np.isfinite(values)
        return cls(x, table[:, 0], values, t_h=t_h, kind=kind, sigma=sigma,
                   mask=None if valid.all() else valid, **faces)

