"""Finite-volume grid of the annulus r_i < r < r_s, 0 < x < L (mm).

Two uniform radial layers, ``n_inner`` cells across r_i..r_b and ``n_surface`` across
r_b..r_s, so r_b is always a face; ``nx`` uniform cells along x. Geometry lives in the
measures (FiPy, PyBaMM): exact annular cell volumes and r-weighted face areas, never a 1/r at
nodes, so sum(volume * dphi/dt) = 0 is exact for any conservative flux.

Unknowns are ordered with r fastest, ``index(j_r, k_x) = k_x * n_r + j_r``, so a stencil
reaching one axial neighbour has half-bandwidth n_r.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_number
from ..model.meta import Range, param, validate
from ..model.params import DictRoundTrip, Geometry

__all__ = ["Grid", "Mesh", "DEFAULT_GRID"]


@dataclass(frozen=True)
class Grid(DictRoundTrip):
    """Cell counts of a mesh; build it on a geometry with :meth:`build`.

    Parameters
    ----------
    nx : int
        Axial cells over the drum length (default 600: 0.575 mm on the paper's drum).
    n_inner : int
        Radial cells across the inner layer r_i..r_b (default 28: 0.586 mm).
    n_surface : int
        Radial cells across the surface layer r_b..r_s (default 21: 0.171 mm).

    The default is the coarsest grid on which the default scheme meets 2 % diagram and 20 %
    cross-section error on the paper scene; 345 x (16 + 12), the paper-like 1 mm grid,
    misses the second (``python validation/defaults.py`` prints both errors for both grids;
    validation/benchmark/README.md).
    """

    nx: int = param(600, kind="int", unit="", label="n_x", bounds=Range(1),
                    meaning="axial cells over the length")
    n_inner: int = param(28, kind="int", unit="", label="n_inner", bounds=Range(1),
                         meaning="radial cells across the inner layer r_i..r_b")
    n_surface: int = param(21, kind="int", unit="", label="n_surface", bounds=Range(1),
                           meaning="radial cells across the surface layer r_b..r_s")

    def __post_init__(self):
        validate(self)

    @classmethod
    def from_spacing(cls, geometry: Geometry, dx: float, dr_inner: float,
                     dr_surface: float) -> "Grid":
        """The grid with cells no larger than ``dx``, ``dr_inner``, ``dr_surface`` (mm).

        Counts are rounded up, so the resolution is kept when the geometry changes: a
        sweep over ``geometry.surface_thickness`` with a fixed ``n_surface`` would coarsen
        a thicker layer (3.6 mm in 21 cells is 0.17 mm; 6 mm in 21 cells 0.29 mm).
        ``Grid.from_spacing(Geometry(), *DEFAULT_SPACING)`` is :data:`DEFAULT_GRID`.
        """
        sizes = {"dx": dx, "dr_inner": dr_inner, "dr_surface": dr_surface}
        for name, h in sizes.items():
            require_number(name, h, 0, lo_open=True, unit="mm")     # a cell size
        inner = geometry.r_boundary - geometry.r_inner
        # a relative 1e-9 slack so that a spacing that divides a length exactly is not
        # rounded up by one cell through floating-point noise
        count = lambda length, h: max(1, int(np.ceil(length / h * (1 - 1e-9))))  # noqa: E731
        return cls(count(geometry.length, dx), count(inner, dr_inner),
                   count(geometry.surface_thickness, dr_surface))

    def spacing(self, geometry: Geometry) -> tuple[float, float, float]:
        """Cell sizes (dx, dr_inner, dr_surface) in mm of this grid on ``geometry``."""
        return (geometry.length / self.nx,
                (geometry.r_boundary - geometry.r_inner) / self.n_inner,
                geometry.surface_thickness / self.n_surface)

    @property
    def n_r(self) -> int:
        """Radial cells in all."""
        return self.n_inner + self.n_surface

    @property
    def n(self) -> int:
        """Unknowns nx * n_r."""
        return self.nx * self.n_r

    def build(self, geometry: Geometry, x_range: tuple | None = None) -> "Mesh":
        """The mesh of ``geometry``; ``x_range`` (mm) restricts it to part of the drum
        with the same cell size (used for the half-domain of a mirror-symmetric scene)."""
        lo, hi = (0.0, geometry.length) if x_range is None else map(float, x_range)
        nx = self.nx if x_range is None else int(round(self.nx * (hi - lo) / geometry.length))
        if nx < 1:
            raise ValueError(f"x_range {x_range} holds no cell of the grid")
        r_faces = np.concatenate([
            np.linspace(geometry.r_inner, geometry.r_boundary, self.n_inner + 1),
            np.linspace(geometry.r_boundary, geometry.r_outer, self.n_surface + 1)[1:]])
        return Mesh(r_faces=r_faces, x_faces=np.linspace(lo, hi, nx + 1),
                    n_inner=self.n_inner)


class Mesh:
    """Cell and face measures of a built grid (all lengths mm, areas mm^2, volumes mm^3).

    Attributes
    ----------
    r_faces : ndarray, shape (n_r + 1,)
    x_faces : ndarray, shape (n_x + 1,)
    r_centres, x_centres : ndarray, shapes (n_r,), (n_x,)
    volumes : ndarray, shape (n_r, n_x)
        pi (r_{j+1}^2 - r_j^2) dx_k.
    area_r : ndarray, shape (n_r + 1, n_x)
        Radial faces, 2 pi r_f dx_k.
    area_x : ndarray, shape (n_r,)
        Axial faces, pi (r_{j+1}^2 - r_j^2).
    is_surface : ndarray of bool, shape (n_r,)
        Cells of the surface layer (r > r_b).
    """

    def __init__(self, r_faces: np.ndarray, x_faces: np.ndarray, n_inner: int):
        self.r_faces = np.asarray(r_faces, dtype=float)
        self.x_faces = np.asarray(x_faces, dtype=float)
        self.n_inner = int(n_inner)
        self.n_r = self.r_faces.size - 1
        self.n_x = self.x_faces.size - 1
        self.n = self.n_r * self.n_x
        self.r_centres = 0.5 * (self.r_faces[1:] + self.r_faces[:-1])
        self.x_centres = 0.5 * (self.x_faces[1:] + self.x_faces[:-1])
        self.dx = np.diff(self.x_faces)
        self.area_x = np.pi * np.diff(self.r_faces**2)
        self.area_r = 2 * np.pi * self.r_faces[:, None] * self.dx[None, :]
        self.volumes = self.area_x[:, None] * self.dx[None, :]
        self.is_surface = np.arange(self.n_r) >= self.n_inner

    def __repr__(self):
        return (f"Mesh(n_x={self.n_x}, n_r={self.n_r} ({self.n_inner} inner + "
                f"{self.n_r - self.n_inner} surface), n={self.n})")

    def index(self, j_r, k_x):
        """Flat index of cell (j_r, k_x); r varies fastest, so lband = uband = n_r."""
        return np.asarray(k_x) * self.n_r + np.asarray(j_r)

    def flatten(self, field: np.ndarray) -> np.ndarray:
        """(n_r, n_x) field -> state vector (n,) in cell order."""
        return np.ascontiguousarray(np.asarray(field).T).reshape(-1)

    def unflatten(self, y: np.ndarray) -> np.ndarray:
        """State vector (n,) -> field (n_r, n_x) (a view where possible)."""
        return np.asarray(y).reshape(self.n_x, self.n_r).T

    @property
    def volume_vector(self) -> np.ndarray:
        """Cell volumes in state order, shape (n,) (mm^3)."""
        return self.flatten(self.volumes)


#: The default grid: 600 x (28 + 21) cells (29,400 unknowns; 14,700 on the half drum).
DEFAULT_GRID = Grid()
