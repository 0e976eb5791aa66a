"""The outcome of a run: named arrays, the scene that made them and the solver's work."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..model.scene import Scene
from ..numerics.grid import Grid
from ..numerics.method import Solver

__all__ = ["Result"]


@dataclass
class Result:
    """A finished run.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        Axial cell centres (mm).
    r : ndarray, shape (n_r,)
        Radial cell centres (mm).
    diagram_times : ndarray, shape (n_t,)
        Times of the diagram rows (h).
    diagram : ndarray, shape (n_t, n_x)
        phi in the outermost cell row (the surface the camera sees), dimensionless.
    snapshots : dict of float -> ndarray, shape (n_r, n_x)
        phi(r, x) at the requested times (h).
    mass_times : ndarray, shape (n_m,)
        Times of the total-tracer record (h).
    mass : ndarray, shape (n_m,)
        Total tracer int phi 2 pi r dr dx (mm^3).
    scene : Scene
    grid : Grid
    solver : Solver
        How the run was solved, the whole method: scheme, integrator (registry name) and
        its options, rtol, atol. A run not made by :func:`~mol_drum.run.solve.solve` (the
        explicit baseline) holds an object with the same attributes.
    stats : dict
        Work and size: ``n`` unknowns, ``bandwidth`` (lband, uband), ``steps``, ``nfev``,
        ``njev``, ``wall_s`` and what else the integrator reports.
    x_faces : ndarray, shape (n_x + 1,)
        Axial cell faces (mm), the edges of ``x``.
    r_faces : ndarray, shape (n_r + 1,)
        Radial cell faces (mm), the edges of ``r``; r_b is one of them.
    volumes : ndarray, shape (n_r, n_x)
        Cell volumes pi (r_{j+1}^2 - r_j^2) dx_k (mm^3), the weights of a field's integral.
    sensitivities : dict of str -> ndarray, shape (n_t, n_x)
        d diagram / d p for every parameter path of ``solve(..., sensitivities=...)``
        (1/unit of p); empty otherwise.
    sensitivity_snapshots : dict of str -> dict of float -> ndarray, shape (n_r, n_x)
        d phi(r, x) / d p at the snapshot times, per parameter path.

    ``scheme``, ``rtol``, ``atol``, ``integrator`` and ``integrator_options`` read
    ``solver``. A Result made without ``x_faces``, ``r_faces`` or ``volumes`` (e.g. loaded from a
    result.npz that lacks them) gets those of ``grid`` on ``scene.geometry``.
    """

    x: np.ndarray
    r: np.ndarray
    diagram_times: np.ndarray
    diagram: np.ndarray
    snapshots: dict
    mass_times: np.ndarray
    mass: np.ndarray
    scene: Scene
    grid: Grid
    solver: Solver
    stats: dict = field(default_factory=dict)
    x_faces: np.ndarray | None = None
    r_faces: np.ndarray | None = None
    volumes: np.ndarray | None = None
    sensitivities: dict = field(default_factory=dict)
    sensitivity_snapshots: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.x_faces is None or self.r_faces is None or self.volumes is None:
            mesh = self.grid.build(self.scene.geometry)
            for name in ("x_faces", "r_faces", "volumes"):
                if getattr(self, name) is None:
                    setattr(self, name, getattr(mesh, name))

    @property
    def scheme(self) -> str:
        """The advection scheme (``solver.scheme``)."""
        return self.solver.scheme

    @property
    def rtol(self) -> float:
        """Relative tolerance (``solver.rtol``)."""
        return self.solver.rtol

    @property
    def atol(self) -> float:
        """Absolute tolerance (``solver.atol``)."""
        return self.solver.atol

    @property
    def integrator(self) -> str:
        """The registered name of the integrator (``solver.integrator``, a key of
        ``mol_drum.INTEGRATORS``)."""
        return self.solver.integrator

    @property
    def integrator_options(self) -> dict:
        """The options given to ``INTEGRATORS[integrator]`` (``solver.options``)."""
        return dict(getattr(self.solver, "options", {}))

    @property
    def method(self) -> str:
        """Deprecated: the method as text; read :attr:`solver`."""
        warnings.warn("Result.method is deprecated: read Result.solver", DeprecationWarning,
                      stacklevel=2)
        return _method_text(self.solver)

    @property
    def success(self) -> bool:
        """Deprecated: always True (a failed run raises instead of returning a Result)."""
        warnings.warn("Result.success is deprecated: a failed run raises IntegrationError",
                      DeprecationWarning, stacklevel=2)
        return True

    @property
    def message(self) -> str:
        """Deprecated: always "completed" (a failed run raises instead)."""
        warnings.warn("Result.message is deprecated: a failed run raises IntegrationError",
                      DeprecationWarning, stacklevel=2)
        return "completed"

    @property
    def is_surface(self) -> np.ndarray:
        """Layer mask of the radial cell rows, shape (n_r,): True in the surface layer
        r_b < r < r_s, False in the inner layer r_i < r < r_b (r_b is a face of the grid)."""
        return np.arange(self.r_faces.size - 1) >= self.grid.n_inner

    @property
    def drift_curve(self) -> np.ndarray:
        """(M(t) - M(0)) / M(0) at ``mass_times``, the relative tracer drift, shape (n_m,);
        nan throughout when M(0) = 0 (no tracer)."""
        if self.mass.size == 0 or self.mass[0] == 0:
            return np.full(self.mass.shape, np.nan)
        return (self.mass - self.mass[0]) / self.mass[0]

    @property
    def mass_drift(self) -> float:
        """max |M(t) - M(0)| / |M(0)| over the record (nan without a record or tracer)."""
        if self.mass.size == 0 or self.mass[0] == 0:
            return float("nan")
        return float(np.max(np.abs(self.drift_curve)))

    @property
    def phi_range(self) -> tuple[float, float]:
        """(min, max) of phi over everything kept: the over/undershoot of the scheme."""
        kept = [a.ravel() for a in (self.diagram, *self.snapshots.values()) if a.size]
        if not kept:
            return float("nan"), float("nan")
        allv = np.concatenate(kept)
        return float(allv.min()), float(allv.max())

    @property
    def final(self) -> np.ndarray:
        """The last snapshot phi(r, x), shape (n_r, n_x)."""
        if not self.snapshots:
            raise ValueError("this run kept no snapshot (Observe(snapshots=()))")
        return self.snapshots[max(self.snapshots)]

    def to_csv(self, folder, **options) -> list:
        """Write the CSV tables into ``folder``; see :func:`mol_drum.io.export.write_csv`."""
        from ..io.export import write_csv
        return write_csv(self, folder, **options)

    def save(self, folder, **options) -> list:
        """Save to ``folder`` for :func:`mol_drum.load`; see :func:`mol_drum.io.export.save`."""
        from ..io.export import save
        return save(self, folder, **options)

    def summary(self) -> str:
        """A few lines for a terminal."""
        s = self.stats
        half = (" (half drum, mirror plane at L/2)"
                if str(s.get("domain", "")).startswith("half") else "")
        lines = [
            f"mol_drum run: {self.scheme} advection, {_method_text(self.solver)}",
            f"  grid      nx={self.grid.nx}, n_inner={self.grid.n_inner}, "
            f"n_surface={self.grid.n_surface}: {s.get('n', '?')} unknowns"
            f"{half}"
            f", bandwidth {s.get('bandwidth', '?')}",
            f"  run       {self.scene.duration:g} h simulated in "
            f"{s.get('wall_s', float('nan')):.2f} s"
            f" wall; {s.get('steps', '?')} steps, {s.get('nfev', '?')} rhs evaluations, "
            f"{s.get('njev', '?')} Jacobian evaluations",
            f"  kept      {self.diagram.shape[0]} diagram rows, {len(self.snapshots)} snapshot(s), "
            f"{self.mass.size} tracer values",
            f"  tracer    relative drift {self.mass_drift:.2e}",
        ]
        lo, hi = self.phi_range
        lines.append(f"  range     phi in [{lo:.4g}, {hi:.4g}] (over/undershoot of the scheme)")
        return "\n".join(lines)

    def __repr__(self):
        return (f"Result(solver={self.solver!r}, n={self.stats.get('n')}, "
                f"diagram={self.diagram.shape}, snapshots={sorted(self.snapshots)}, "
                f"mass_drift={self.mass_drift:.2e}, wall_s={self.stats.get('wall_s', 0):.2f})")



def _method_text(solver) -> str:
    """``cvode (krylov_dim=10), rtol 0.001, atol 1e-06``: the integrator part of a Solver
    (the explicit baseline's method holds its own ``description``)."""
    text = getattr(solver, "description", None)
    if text:
        return text
    options = ", ".join(f"{k}={v!r}" for k, v in getattr(solver, "options", {}).items())
    return (f"{solver.integrator}{f' ({options})' if options else ''}, "
            f"rtol {solver.rtol:g}, atol {solver.atol:g}")
