"""The outcome of a run: named arrays, the scene that made them and the solver's work."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..numerics.grid import Grid
from ..numerics.integrators import get_integrator, integrator_spec
from ..model.scene import Scene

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
    scheme : str
    method : str
        The integrator (and its options) that made the run.
    rtol, atol : float
    stats : dict
        Work and size: ``n`` unknowns, ``bandwidth`` (lband, uband), ``steps``, ``nfev``,
        ``njev``, ``wall_s`` and what else the integrator reports.
    success : bool
    message : str
    integrator : str
        The registered name of the integrator (a key of ``mol_drum.INTEGRATORS``, from
        :func:`~mol_drum.numerics.integrators.integrator_spec`); "" when the integrator is
        not a registered one.
    integrator_options : dict
        The options that, given to ``INTEGRATORS[integrator]``, rebuild the integrator
        (empty for a registered configuration as it is).
    x_faces : ndarray, shape (n_x + 1,)
        Axial cell faces (mm), the edges of ``x``.
    r_faces : ndarray, shape (n_r + 1,)
        Radial cell faces (mm), the edges of ``r``; r_b is one of them.
    volumes : ndarray, shape (n_r, n_x)
        Cell volumes pi (r_{j+1}^2 - r_j^2) dx_k (mm^3), the weights of a field's integral.

    A Result made without ``x_faces``, ``r_faces`` or ``volumes`` (e.g. loaded from a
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
    scheme: str
    method: str
    rtol: float
    atol: float
    stats: dict = field(default_factory=dict)
    success: bool = True
    message: str = "completed"
    integrator: str = ""
    integrator_options: dict = field(default_factory=dict)
    x_faces: np.ndarray | None = None
    r_faces: np.ndarray | None = None
    volumes: np.ndarray | None = None

    def __post_init__(self):
        if self.x_faces is None or self.r_faces is None or self.volumes is None:
            mesh = self.grid.build(self.scene.geometry)
            for name in ("x_faces", "r_faces", "volumes"):
                if getattr(self, name) is None:
                    setattr(self, name, getattr(mesh, name))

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

    def repeatable_integrator(self, name: str | None = None) -> str:
        """The registry name that repeats this run's integrator, all a scene file holds.

        Parameters
        ----------
        name : str, optional
            A registry name the caller means to write instead (e.g. the alias the user
            typed); it must have the same configuration as this run's integrator.

        Raises
        ------
        ValueError
            The integrator is not registered, needs options besides its name
            (``integrator_options``), or is not the one ``name`` builds: a saved scene.toml
            would rerun another method.
        """
        if not self.integrator:
            raise ValueError(f"the integrator of this run, {self.method}, is not one of "
                             "mol_drum.INTEGRATORS, so a saved scene.toml could not repeat "
                             "it; refusing to save")
        if self.integrator_options:
            raise ValueError(f"the integrator of this run is {self.integrator!r} with options "
                             f"{self.integrator_options}, which the [solver] table of "
                             "scene.toml cannot hold (it names the integrator only), so a "
                             "rerun would use another method; refusing to save (solve with "
                             "a registered integrator without options to save the run)")
        if name is None or name == self.integrator:
            return self.integrator
        if _identity(name) != _identity(self.integrator):
            raise ValueError(f"integrator {name!r} is not the integrator of this run, "
                             f"{self.integrator!r} ({self.method}); refusing to save it")
        return name

    def to_csv(self, folder) -> list:
        """Write the CSV tables into ``folder``; see :func:`mol_drum.export.write_csv`."""
        from ..io.export import write_csv
        return write_csv(self, folder)

    def save(self, folder, **options) -> list:
        """Save to ``folder`` for :func:`mol_drum.load`; see :func:`mol_drum.export.save`."""
        from ..io.export import save
        return save(self, folder, **options)

    def summary(self) -> str:
        """A few lines for a terminal."""
        s = self.stats
        lines = [
            f"mol_drum run: {self.scheme} advection, {self.method}",
            f"  grid      nx={self.grid.nx}, n_inner={self.grid.n_inner}, "
            f"n_surface={self.grid.n_surface}: {s.get('n', '?')} unknowns"
            f"{' (half drum, mirror plane at L/2)' if str(s.get('domain', '')).startswith('half') else ''}"
            f", bandwidth {s.get('bandwidth', '?')}",
            f"  run       {self.scene.duration:g} h simulated in {s.get('wall_s', float('nan')):.2f} s"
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
        return (f"Result(scheme={self.scheme!r}, method={self.method!r}, n={self.stats.get('n')}, "
                f"diagram={self.diagram.shape}, snapshots={sorted(self.snapshots)}, "
                f"mass_drift={self.mass_drift:.2e}, wall_s={self.stats.get('wall_s', 0):.2f})")


def _identity(name: str):
    """The (name, options) identity of a registered integrator name (ValueError if unknown)."""
    return integrator_spec(get_integrator(name))
