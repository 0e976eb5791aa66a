"""What the benchmark runs: the candidates (method x grid x tolerance) and the grid ladder."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...numerics.grid import Grid
from ...numerics.integrators import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    INTEGRATORS,
    superlu_available,
)
from ...numerics.schemes import DEFAULT_SCHEME, SCHEMES

__all__ = ["Candidate", "ladder_grid", "candidates", "with_defaults", "BASE_GRID",
           "SOLVE_DEFAULTS", "CVODE_SOLVERS", "BASELINE", "same_tolerance"]

#: The base of the benchmark's grid ladder (level 0): 345 x (16 + 12), cells of about 1 mm
#: as in the paper. Not mol_drum's default grid (:data:`mol_drum.numerics.grid.DEFAULT_GRID`).
BASE_GRID = Grid(345, 16, 12)
#: The method :func:`mol_drum.solve` uses when not told otherwise.
SOLVE_DEFAULTS = {"scheme": DEFAULT_SCHEME, "integrator": DEFAULT_INTEGRATOR,
                  "rtol": DEFAULT_RTOL, "atol": DEFAULT_ATOL}
#: The CVODE linear-solver configurations compared (names of mol_drum.INTEGRATORS).
CVODE_SOLVERS = ("cvode", "cvode-gmres", "cvode-band", "cvode-sparse")
#: The explicit baseline's family and integrator label (:mod:`mol_drum.verification.baseline`).
BASELINE = "baseline"


@dataclass(frozen=True)
class Candidate:
    """One run of the benchmark.

    Attributes
    ----------
    family : {"mol", "baseline"}
        mol_drum's method of lines, or the paper's explicit finite differences.
    scheme : str
        Advection scheme (``"upwind"`` for the baseline, which has its own FD code).
    integrator : str
        A name of :data:`mol_drum.INTEGRATORS`, or ``"baseline"``.
    grid : Grid
    rtol, atol : float or None
        Tolerances (None for the baseline).
    symmetry : bool or None
        Passed to :func:`mol_drum.solve`: False (default) solves the whole drum, as the
        baseline does, so every candidate does the same work per cell; True or None let a
        mirror-symmetric scene be solved on half the drum.
    """

    family: str
    scheme: str
    integrator: str
    grid: Grid
    rtol: float | None = None
    atol: float | None = None
    symmetry: bool | None = False

    @property
    def curve(self) -> str:
        """The work-precision curve this run belongs to."""
        if self.family == BASELINE:
            return "baseline explicit FD"
        half = "" if self.symmetry is False else " (half drum)"
        return f"{self.scheme} / {self.integrator}{half}"

    @property
    def label(self) -> str:
        """The curve, the grid and the tolerance, for log lines."""
        g = self.grid
        tol = "" if self.rtol is None else f" rtol={self.rtol:g}"
        return f"{self.curve} {g.nx}x({g.n_inner}+{g.n_surface}){tol}"

    @property
    def row(self) -> dict:
        """The columns of a benchmark row that say which run it is."""
        g = self.grid
        return {"curve": self.curve, "family": self.family, "scheme": self.scheme,
                "integrator": self.integrator, "nx": g.nx, "n_inner": g.n_inner,
                "n_surface": g.n_surface, "N": g.n, "rtol": self.rtol, "atol": self.atol}


def ladder_grid(level: int, base: Grid = BASE_GRID) -> Grid:
    """The grid ``2**level`` times finer than ``base`` in x and in both radial layers.

    Counts are rounded half up and at least 1. From :data:`BASE_GRID`: level 0 is
    345 x (16 + 12) (9,660 unknowns), -2 is 86 x (4 + 3), 3 is 2760 x (128 + 96) (618,240
    unknowns; cells of 0.125 mm in x, 0.128 mm (inner) and 0.0375 mm (surface) in r).
    """
    f = 2.0 ** level
    return Grid(*(max(1, int(math.floor(n * f + 0.5)))
                  for n in (base.nx, base.n_inner, base.n_surface)))


def candidates(levels, rtols, integrators=None, schemes=None, include_baseline=True,
               atol_ratio: float = 1e-3, extra_rtols=(), extra_for=("cvode",)
               ) -> list[Candidate]:
    """Every benchmark run: schemes x integrators x grids x tolerances, plus the baseline.

    Parameters
    ----------
    levels : sequence of int
        Grid ladder levels (see :func:`ladder_grid`).
    rtols : sequence of float
        Relative tolerances; atol = ``atol_ratio`` * rtol (phi is of order 1).
    integrators : sequence of str, optional
        Default: the CVODE solvers available in this build and "scipy-bdf".
    schemes : sequence of str, optional
        Default: every scheme of :data:`mol_drum.SCHEMES`.
    include_baseline : bool
        Add the explicit baseline over the same grids.
    extra_rtols, extra_for : sequence
        Further tolerances run only with the integrators ``extra_for`` (the tolerance barely
        moves the errors, which are set by the scheme and the grid).

    Returns
    -------
    list of Candidate
        Ordered curve by curve, coarse to fine, so a curve can stop when it gets too slow.
    """
    if integrators is None:
        integrators = [n for n in CVODE_SOLVERS
                       if n in INTEGRATORS and (n != "cvode-sparse" or superlu_available())]
        integrators.append("scipy-bdf")
    schemes = sorted(SCHEMES) if schemes is None else list(schemes)
    out = []
    if include_baseline:
        out += [Candidate(BASELINE, "upwind", BASELINE, ladder_grid(lv)) for lv in levels]
    for scheme in schemes:
        for integ in integrators:
            tols = list(rtols) + [t for t in extra_rtols if integ in extra_for]
            for rtol in tols:
                out += [Candidate("mol", scheme, integ, ladder_grid(lv), float(rtol),
                                  float(rtol) * atol_ratio) for lv in levels]
    return out


def with_defaults(cands, levels, defaults: dict = SOLVE_DEFAULTS) -> list[Candidate]:
    """``cands`` plus the default method's curve over ``levels`` if none of them is on it
    (the ratios are quoted for the default)."""
    if any(is_method(c.row, defaults) for c in cands):
        return list(cands)
    return list(cands) + [Candidate("mol", defaults["scheme"], defaults["integrator"],
                                    ladder_grid(lv), defaults["rtol"], defaults["atol"])
                          for lv in levels]


def is_method(row: dict, method: dict) -> bool:
    """Whether a benchmark row is a mol_drum run of ``method`` (scheme, integrator, rtol)."""
    return (row.get("family") == "mol" and row.get("scheme") == method["scheme"]
            and row.get("integrator") == method["integrator"]
            and same_tolerance(row.get("rtol"), method["rtol"]))


def same_tolerance(a, b) -> bool:
    """Whether two tolerances (float, or None / text as read from a CSV) are equal."""
    try:
        return abs(float(a) - float(b)) <= 1e-12 * abs(float(b))
    except (TypeError, ValueError):
        return False
