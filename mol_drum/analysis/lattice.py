"""The lattice the camera's records share: values on (rows, x) pixel or cell centres.

A :class:`~mol_drum.analysis.diagram.Diagram` (rows are times, h) and a
:class:`~mol_drum.analysis.cross_section.CrossSection` (rows are radii, mm) are the same kind of
value: ``values[i, j]`` at row ``i`` and axial centre ``x[j]`` (mm), with

* ``mask``: True marks a pixel to ignore, as in :mod:`numpy.ma` (only such pixels may be NaN);
  ``valid`` is its complement (True = used). Both constructors take either ``mask=`` or
  ``valid=``;
* ``sigma``: the noise standard deviation of the values (their unit), or None, when
  :meth:`Lattice.noise_sigma` estimates it from the data;
* one CSV layout through :mod:`mol_drum.io.tables`: ``# key=value`` comment lines, a header
  ``<row axis>,x_1,x_2,...`` (mm) and one line per row, masked pixels as ``nan``.

The calibration helpers of the camera readers (:func:`calibration`, :func:`vector`,
:func:`pixel_centres`) live here too, so that every reader checks a calibration the same way.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import require_number
from ..io.tables import read_array, write_array

__all__ = ["Lattice", "calibration", "vector", "pixel_centres", "lattice_mask",
           "check_values", "check_sigma"]


def vector(name: str, v) -> np.ndarray:
    """``v`` as a finite, strictly increasing, non-empty 1-d float array (a copy).

    Raises
    ------
    ValueError
        Naming ``name``: not numbers, not 1-d, empty, not finite or not increasing.
    """
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-d array of numbers") from None
    if a.ndim != 1 or a.size < 1:
        raise ValueError(f"{name} must be a non-empty 1-d array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    if np.any(np.diff(a) <= 0):
        raise ValueError(f"{name} must be strictly increasing")
    return a


def calibration(name: str, pair) -> tuple[float, float]:
    """The two outer pixel edges of a calibration (``x_mm`` in mm, ``t_h`` in h), first < last.

    Raises
    ------
    ValueError
        Naming ``name``: not two numbers, not finite, or last <= first.
    """
    if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
        raise ValueError(f"{name} must be two numbers (first edge, last edge), "
                         f"got {pair!r}")
    a = require_number(f"{name}[0]", pair[0])
    b = require_number(f"{name}[1]", pair[1], a, lo_open=True)
    # a width below 1e-9 of the unit (or of the edges) is a typo, and breaks the fits
    require_number(f"{name}[1] - {name}[0]", b - a, 1e-9 * max(1.0, abs(a), abs(b)))
    return a, b


def pixel_centres(first: float, last: float, n: int) -> np.ndarray:
    """The centres of ``n`` equal pixels whose outer edges are ``first`` and ``last``:
    first + (j + 1/2) (last - first) / n (last < first gives descending centres)."""
    return first + (np.arange(n) + 0.5) * (last - first) / n


def lattice_mask(shape, mask=None, valid=None) -> np.ndarray | None:
    """The mask (True = invalid, as :mod:`numpy.ma`) of ``mask=`` or ``valid=`` (not both).

    Returns
    -------
    ndarray of bool or None
        A copy; None when neither is given or nothing is masked by ``valid``.

    Raises
    ------
    ValueError
        Both given, or one is not a bool array of ``shape``.
    """
    if mask is not None and valid is not None:
        raise ValueError("pass mask= (True = invalid) or valid= (True = used), not both")
    name, m = ("mask", mask) if mask is not None else ("valid", valid)
    if m is None:
        return None
    m = np.asarray(m)
    if m.shape != tuple(shape) or m.dtype != bool:
        raise ValueError(f"{name} must be a bool array of shape {tuple(shape)}, "
                         f"got {m.dtype} {m.shape}")
    if name == "valid":
        return None if m.all() else ~m
    return m.copy()


def check_values(values, shape, axes: str) -> np.ndarray:
    """``values`` as a float array (a copy) of ``shape``; ``axes`` names it in the message,
    e.g. ``"(len(t), len(x))"``."""
    try:
        values = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"values must be an array of numbers {axes}") from None
    if values.shape != tuple(shape):
        raise ValueError(f"values must have shape {axes} = {tuple(shape)}, got {values.shape}")
    return values


def check_finite(values, mask) -> None:
    """ValueError unless ``values`` are finite outside ``mask`` (naming the first bad pixel)."""
    bad = ~np.isfinite(values) & (True if mask is None else ~mask)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ValueError(f"values must be finite outside the mask: {int(bad.sum())} NaN or "
                         f"inf pixel(s), the first at row {i}, column {j} (pass mask=, "
                         "True = invalid, or valid=)")


def check_sigma(sigma, shape, mask, *, array: bool = True):
    """A noise level > 0: a float, or (``array=True``) a float array of ``shape`` checked on
    the pixels outside ``mask``; None stays None."""
    if sigma is None:
        return None
    s = np.array(sigma, dtype=float) if array else np.array(
        require_number("sigma", sigma, 0.0, lo_open=True))
    if s.ndim not in (0, 2) or (s.ndim == 2 and s.shape != tuple(shape)):
        raise ValueError(f"sigma must be a number or an array of shape {tuple(shape)}, "
                         f"got shape {s.shape}")
    use = s if mask is None or s.ndim == 0 else s[~mask]
    if not np.all(np.isfinite(use) & (use > 0)):
        raise ValueError("sigma must be a finite noise level > 0 (unit of the values)")
    return float(s) if s.ndim == 0 else s


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    return a == b


class Lattice:
    """The base of the camera's records: ``values`` (n_rows, n_x) on a row axis and ``x``.

    A subclass sets ``x``, the row axis (the attribute named by ``ROWS``), ``values``,
    ``kind``, ``sigma`` and ``mask`` (True = invalid) in its constructor, and defines
    :meth:`_replace` (a copy with some of them changed) and :meth:`_csv_meta`.

    Attributes
    ----------
    ROWS : str
        Name of the row axis attribute (``"t"``, ``"r"``).
    ROW_HEADER : str
        The CSV header of the row column (``"time_h"``, ``"r_mm"``).
    NOISE_AXIS : int
        The axis along which :meth:`noise_sigma` takes second differences by default.
    """

    ROWS = "rows"
    ROW_HEADER = "rows"
    NOISE_AXIS = 0
    #: Attributes compared by ``==`` besides the axes, values, sigma and mask.
    _EQ = ("kind",)

    x: np.ndarray
    values: np.ndarray
    mask: np.ndarray | None
    sigma: object
    kind: str

    @property
    def shape(self) -> tuple[int, int]:
        """(n_rows, n_x)."""
        return self.values.shape

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """(row centres, x centres): the lattice of ``values``."""
        return getattr(self, self.ROWS), self.x

    @property
    def valid(self) -> np.ndarray:
        """Bool (n_rows, n_x), True where a pixel is used: the complement of ``mask``."""
        return np.ones(self.shape, bool) if self.mask is None else ~self.mask

    def noise_sigma(self, axis: int | None = None) -> float:
        """The noise standard deviation: ``sigma`` (its rms over the pixels when an array),
        else an estimate from the data.

        The estimate is sqrt(mean(d^2) / 6) with d = v[k-1] - 2 v[k] + v[k+1] the second
        difference along ``axis`` (default ``NOISE_AXIS``) over triplets of valid pixels: for
        white noise var(d) = 6 sigma^2, while a record sampled finely changes so little
        from pixel to pixel that the signal adds almost nothing. Noise correlated along the
        axis is not seen.

        Returns
        -------
        float
            nan when no three neighbouring pixels along ``axis`` are valid (a record masked
            almost everywhere): the caller decides (a fit refuses it, an estimate ignores it).

        Raises
        ------
        ValueError
            Fewer than 3 pixels along ``axis``.
        """
        if self.sigma is not None:
            return float(np.sqrt(np.mean(np.square(self.sigma))))
        axis = self.NOISE_AXIS if axis is None else axis
        if axis not in (0, 1):
            raise ValueError(f"axis must be 0 (rows) or 1 (x), got {axis!r}")
        v, ok = np.moveaxis(self.values, axis, 0), np.moveaxis(self.valid, axis, 0)
        if v.shape[0] < 3:
            name = self.ROWS if axis == 0 else "x"
            raise ValueError(f"noise_sigma needs at least 3 pixels along {name} to estimate "
                             "the noise; pass sigma=")
        use = ok[:-2] & ok[1:-1] & ok[2:]
        if not use.any():
            return float("nan")
        d = v[:-2][use] - 2 * v[1:-1][use] + v[2:][use]
        return float(np.sqrt(np.mean(np.square(d)) / 6.0))

    def with_values(self, values, kind: str | None = None):
        """The same lattice, mask, sigma (and time) with other ``values`` (and ``kind``)."""
        return self._replace(values=values, kind=kind or self.kind)

    def _replace(self, **changes):
        raise NotImplementedError

    # ------------------------------------------------------------------ CSV
    def _csv_meta(self) -> list[str]:
        """The comment lines of :meth:`to_csv` (``key=value``)."""
        return []

    def to_csv(self, path) -> Path:
        """Write the record through :func:`mol_drum.io.tables.write_array`: the comment lines
        of its metadata, a header ``ROW_HEADER,x_1,...`` (mm) and one line per row, masked
        pixels as ``nan``; ``from_csv`` reads it back bit for bit."""
        rows, x = self.axes
        values = self.values if self.mask is None else np.where(self.mask, np.nan, self.values)
        return write_array(Path(path), [self.ROW_HEADER, *map(repr, x.tolist())],
                           np.column_stack([rows, values]), comments=self._csv_meta())

    @classmethod
    def _read_csv(cls, path, what: str, first_comment: str | None = None):
        """(comment lines, row centres, x, values, mask) of a :meth:`to_csv` table (empty
        fields, as older files wrote masked pixels, and ``nan`` are masked).

        Raises
        ------
        ValueError
            Naming the file: unreadable, no ``ROW_HEADER`` first column, no data rows,
            ragged rows, or (``first_comment`` given) a first comment line that does not
            start with it.
        """
        path = Path(path)
        try:
            notes, header, table = read_array(path, comments=True)
        except OSError as exc:
            raise ValueError(f"{path}: cannot be read ({exc})") from None
        if first_comment is not None and not (notes and notes[0].startswith(first_comment)):
            raise ValueError(f"{path}: not {what}")
        if header[0].strip() != cls.ROW_HEADER:
            raise ValueError(f"{path}: not {what}: the first column must be "
                             f"'{cls.ROW_HEADER}'")
        try:
            x = [float(v) for v in header[1:]]
        except ValueError as exc:
            raise ValueError(f"{path}: the header must hold x in mm ({exc})") from None
        if not table.shape[0]:
            raise ValueError(f"{path}: no data rows below the header")
        values = table[:, 1:]
        nan = np.isnan(values)
        return notes, table[:, 0], x, values, (nan if nan.any() else None)

    # ------------------------------------------------------------------ equality
    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return (all(_same(getattr(self, k), getattr(other, k)) for k in self._EQ)
                and all(np.array_equal(a, b) for a, b in zip(self.axes, other.axes))
                and _same(self.sigma, other.sigma) and _same(self.mask, other.mask)
                and np.array_equal(self.values, other.values, equal_nan=True))

    __hash__ = None
