"""A study: several records fitted together, with shared parameters and scaling laws.

One record (:class:`Record`) is one experiment: its diagram, its own scene (pulses,
duration, frame interval), optionally a cross-section, its camera (:class:`Photometry`) and
named factors of its conditions (``{"omega": 1.6}``). :func:`fit_study` minimises the sum of
the records' squared residuals (each in its own noise units, as :func:`~mol_drum.inverse.fit`
does for one) over the study's unknowns z (:mod:`.study_map`): a shared path has one value,
a scaled path is base x factor (or base x factor ** exponent, or a callable law), every other
free path is per record.

The fit's own machinery does the work: one :class:`~mol_drum.inverse.forward.Forward` per
record (its camera, flat field, row exposures and Jacobian from forward sensitivities,
:mod:`.jacobian`), the chain rule J = [J_k G_k] through the map, scipy's trust-region
reflective ``least_squares``, the finer-grid check and Gauss-Newton polish of
:class:`~mol_drum.inverse.settings.Polish`, and the correlated-pixel error bars of
:mod:`.uncertainty` with the polish grid's term |shift| / 3. The records' solves at one
point run in parallel over ``executor`` (the sweep's, dask included): the plain solves as
one batch (:func:`~mol_drum.inverse.forward.map_solves`), the Jacobians' sensitivity solves
each submitted from a thread of its own.
"""

from __future__ import annotations

import re
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .._checks import require_number
from ..analysis.diagram import Diagram
from ..model.scene import Scene
from .fitting import FTOL, XTOL, _linear_start, _prepare
from .forward import BudgetExceeded, map_solves
from .photometry import Photometry
from .polish import POLISH_JACOBIAN, polish_steps
from .settings import (
    DEFAULT_FREE,
    FIT_GRID,
    FREE_FLAT,
    FitLimits,
    Free,
    Polish,
    free_of,
    from_flat_keywords,
)
from .study_map import StudyMap, build_map
from .study_result import StudyResult, assemble_study

__all__ = ["Record", "fit_study"]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class Record:
    """One experiment of a study (:func:`fit_study`).

    Not the fit's internal record of one image (:class:`mol_drum.inverse.records.Record`);
    this one is ``mol_drum.inverse.Record``.

    Parameters
    ----------
    diagram : Diagram
        The record's spatio-temporal diagram (``sigma`` weighs it, as in a fit).
    scene : Scene
        Its own scene: pulses, duration, frame interval, and the start of its free values.
    cross_section : CrossSection or (CrossSection, Photometry), optional
        A photo of phi(r, x) fitted jointly with the diagram (as ``fit(cross_section=)``).
    name : str
        Letters, digits, ``_``, ``-``, ``.``: names its per-record parameters
        (``"name:path"``), its column of the summary and its folder.
    factors : dict of str -> float
        The conditions a scaling law reads (``{"omega": 1.6}``, in the law's units).
    photometry : Photometry
        The diagram's camera model (blur, offset/gain, flat field, exposure).
    """

    diagram: Diagram
    scene: Scene
    cross_section: object = None
    name: str = "record"
    factors: dict = field(default_factory=dict)
    photometry: Photometry = Photometry()

    def __post_init__(self):
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise ValueError(f"Record name {self.name!r} is not a name: letters, digits, '_', "
                             "'-' and '.', starting with a letter or digit (it names the "
                             "record's parameters 'name:path' and its folder)")
        if not isinstance(self.diagram, Diagram):
            raise ValueError(f"record {self.name!r}: diagram must be a Diagram, got "
                             f"{type(self.diagram).__name__}")
        if not isinstance(self.scene, Scene):
            raise ValueError(f"record {self.name!r}: scene must be a Scene, got "
                             f"{type(self.scene).__name__}")
        if not isinstance(self.photometry, Photometry):
            raise ValueError(f"record {self.name!r}: photometry must be a Photometry, got "
                             f"{type(self.photometry).__name__}")
        if not isinstance(self.factors, dict):
            raise ValueError(f"record {self.name!r}: factors must be a dict name -> number, "
                             f"got {type(self.factors).__name__}")
        factors = {}
        for key, value in self.factors.items():
            if not isinstance(key, str) or not key:
                raise ValueError(f"record {self.name!r}: a factor's name must be text, got "
                                 f"{key!r}")
            factors[key] = require_number(f"record {self.name!r} factors[{key!r}]", value)
        object.__setattr__(self, "factors", factors)


def fit_study(records, *, free: Free | tuple = DEFAULT_FREE, shared=(), scale=None,
              start=None, grid=None, solver=None, polish: Polish | None = Polish(),
              limits: FitLimits = FitLimits(), executor=None, jacobian: str = "sensitivities",
              **deprecated) -> StudyResult:
    """Fit ``records`` together, with ``shared`` and ``scale``-d parameters.

    Parameters
    ----------
    records : sequence of Record
        At least one; distinct names.
    free : Free or sequence of str
        The paths freed in every record, with their ties, bounds and steps (as
        ``fit(free=)``; ``"photometry.blur_mm"`` too); each record starts from its own
        scene's values.
    shared : sequence of str
        Free paths with one value for all records (``"geometry.surface_thickness"``).
    scale : dict path -> law, optional
        Free paths that follow a law of the records' factors: ``"omega"`` (base x
        factor, the base fitted), ``("omega", "power")`` (base x factor ** exponent, both
        fitted; the exponent is named ``"path^omega"``), or a callable
        ``(base, factors) -> value`` (factors: the record's dict), alone or with its
        formula as text, ``(callable, "base * omega ** 0.5")`` (a
        :class:`~mol_drum.inverse.study_map.Law`: the study folder records both).
    start : dict study name -> value, optional
        Start of any study parameter (:attr:`StudyResult.values` names); default the mean
        over the records of their scenes' values (divided by the factors for a base).
    grid, solver, polish, limits : as :func:`~mol_drum.inverse.fit`
        The fit's grid and Solver, the finer-grid check and polish (None skips it), and
        the optimiser's evaluations and time budget (``basins`` and ``broyden`` are not
        used by a study).
    executor : concurrent.futures.Executor, optional
        Runs the records' solves in parallel.
    jacobian : {"sensitivities", "fd"}
        As :func:`~mol_drum.inverse.fit`.
    **deprecated
        The former ``tie=``, ``bounds=``, ``steps=`` (now ``Free``'s), with a
        DeprecationWarning.

    Returns
    -------
    StudyResult

    Raises
    ------
    ValueError
        Bad records, a shared or scaled path that is not free, a missing factor, or any
        option :func:`~mol_drum.inverse.fit` refuses.
    """
    clock = (time.perf_counter(), time.process_time())
    records = _check_records(records)
    shared = (shared,) if isinstance(shared, str) else tuple(shared)
    scale = dict(scale or {})
    unknown = sorted(set(deprecated) - set(FREE_FLAT))
    if unknown:
        raise TypeError(f"fit_study() got unexpected keyword argument(s) {unknown}")
    solver, polish, _, limits = from_flat_keywords(deprecated, solver, polish, None, limits)
    free = free_of(free, deprecated)
    jobs = []
    for rec in records:
        section = from_flat_keywords({}, solver, None, rec.cross_section, limits)[2]
        jobs.append(_prepare(rec.diagram, rec.scene, free, rec.photometry, "scene",
                             grid or FIT_GRID, solver, polish, section, limits, executor,
                             None, clock[0], jacobian))
    study = StudyForward(records, jobs, executor)
    starts = study.starts()
    smap = build_map(records, [j.fwd for j in jobs], starts, shared, scale, start)
    study.smap = smap
    found = study.optimise(limits.max_nfev, polish)
    return assemble_study(study, found, dict(shared=shared, scale=scale), clock)


def _check_records(records) -> list:
    records = [records] if isinstance(records, Record) else list(records)
    if not records:
        raise ValueError("records must hold at least one Record")
    for r in records:
        if not isinstance(r, Record):
            raise ValueError(f"records must be mol_drum.inverse.Record objects, got "
                             f"{type(r).__name__}")
    names = [r.name for r in records]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"record names repeat ({', '.join(twice)}): give each Record its "
                         "own name=")
    return records


class StudyForward:
    """The stacked residuals of all records at the study's z, and their Jacobian.

    Attributes
    ----------
    records : list of Record
    jobs : list
        Each record's prepared fit (:func:`mol_drum.inverse.fit`'s ``_prepare``: its
        Forward ``fwd``, start, bounds and settings).
    smap : StudyMap
    n_solves : int
        The batched solves (each Forward counts its own besides).
    """

    def __init__(self, records, jobs, executor):
        self.records, self.jobs, self.executor = records, jobs, executor
        self.fwds = [j.fwd for j in jobs]
        self.smap: StudyMap | None = None
        self.n_solves = 0
        self.best = (np.inf, None)

    def starts(self) -> list:
        """Per record (theta0 with its fitted linear coefficients, lower, upper)."""
        thetas = [np.asarray(j.theta0, float) for j in self.jobs]
        self.presolve([np.r_[t, np.zeros(f.n_affine)] for t, f in zip(thetas, self.fwds)])
        return [(_linear_start(f, t), j.lo, j.hi) for f, t, j in
                zip(self.fwds, thetas, self.jobs)]

    def presolve(self, thetas, fine=None) -> None:
        """Solve the records whose solve at ``thetas`` is not cached, as one batch over the
        executor; each Forward then reuses its solve (serially: nothing to batch)."""
        if self.executor is None:
            return
        todo = []
        for fwd, th in zip(self.fwds, thetas):
            key = (np.asarray(th, float)[:fwd.n_scene].tobytes(), fine)
            cached = fwd._solved            # Forward's cache of its last solve
            if cached is None or cached[0] != key:
                todo.append((fwd, key, fwd.task(np.asarray(th, float)[:fwd.n_phys], fine)))
        if len(todo) < 2:
            return
        fwd0 = self.fwds[0]
        fwd0._check_budget()
        for (fwd, key, _), out in zip(todo, map_solves(self.executor, [t[2] for t in todo])):
            fwd._solved = (key, out)
        self.n_solves += len(todo)

    def thetas(self, z) -> list:
        return [self.smap.theta(k, z) for k in range(len(self.fwds))]

    def evaluate(self, z, fine=None) -> list:
        """Per record (r, solved, seen, coefficients) at z (on ``fine`` = (Grid, Solver))."""
        thetas = self.thetas(np.asarray(z, float))
        self.presolve(thetas, fine)
        return [fwd.evaluate(th, fine, stage="study") for fwd, th in zip(self.fwds, thetas)]

    def residual(self, z) -> np.ndarray:
        thetas = self.thetas(np.asarray(z, float))
        self.presolve(thetas)
        r = np.concatenate([fwd.residual(th) for fwd, th in zip(self.fwds, thetas)])
        cost = 0.5 * float(r @ r)
        if cost < self.best[0]:
            self.best = (cost, np.array(z, float))
        return r

    def jacobian(self, z) -> np.ndarray:
        """J = [J_k(theta_k) G_k(z)]: the chain rule through the study's map."""
        z = np.asarray(z, float)
        thetas = self.thetas(z)
        self.presolve(thetas)
        for fwd, th in zip(self.fwds, thetas):
            fwd.at(th)

        def block(k):
            return self.fwds[k].jacobian(thetas[k]) @ self.smap.derivative(k, z)

        if self.executor is None or len(self.fwds) == 1:
            return np.vstack([block(k) for k in range(len(self.fwds))])
        # each thread only waits for its sensitivity solve on the executor
        with ThreadPoolExecutor(len(self.fwds)) as pool:
            return np.vstack(list(pool.map(block, range(len(self.fwds)))))

    def optimise(self, max_nfev, polish) -> dict:
        """The local fit from the map's start, then the finer-grid check and polish; or,
        when the time budget runs out, the best point reached."""
        m = self.smap
        lo, hi = np.array(m.lower), np.array(m.upper)
        z0 = np.clip(np.array(m.z0), lo, hi)
        try:
            sol = least_squares(self.residual, z0, jac=self.jacobian, bounds=(lo, hi),
                                method="trf", x_scale="jac", max_nfev=max_nfev, ftol=FTOL,
                                xtol=XTOL)
            z, status, message, active = sol.x, int(sol.status), str(sol.message), \
                sol.active_mask
        except BudgetExceeded:
            for fwd in self.fwds:
                fwd.deadline = None
            z = z0 if self.best[1] is None else self.best[1]
            status, active = 0, np.zeros(len(m.names))
            message = "time budget exhausted: the values are the best point reached"
        if status == 0 and message.startswith("time budget"):
            polish = None               # as a fit: no polish after the budget ran out
        if polish is None:
            self.jacobian(z)            # the error bars' columns, the records in parallel
        evals = self.evaluate(z)
        try:
            check, z_final, evals_final, J_full = self.polish(z, evals, polish, lo, hi)
        except BudgetExceeded:          # as a fit: the coarse point, not a half polish
            for fwd in self.fwds:
                fwd.deadline = None
            self.jacobian(z)
            check, z_final, evals_final, J_full = None, z, self.evaluate(z), None
            status, message = 0, "time budget exhausted in the polish: the values are the " \
                "coarse grid's optimum"
        return dict(z=z, z_final=z_final, evals=evals_final, check=check, status=status,
                    message=message, active=active, ran_out=status == 0 and
                    message.startswith("time budget"), J_full=J_full)

    def on(self, grid, solver, jacobian=None) -> "StudyForward":
        """The same study solved on ``grid`` with ``solver`` (each record's
        :meth:`Forward.on <mol_drum.inverse.forward.Forward.on>`), the map shared."""
        other = StudyForward(self.records, self.jobs, self.executor)
        other.fwds = [f.on(grid, solver, jacobian) for f in self.fwds]
        other.smap = self.smap
        return other

    def polish(self, z, evals, polish, lo, hi):
        """The finer-grid check and polish, as a fit's:
        :func:`~mol_drum.inverse.polish.polish_steps` on the study's stacked residual with
        the polish grid's own Jacobian through the map
        (:data:`~mol_drum.inverse.polish.POLISH_JACOBIAN`) -> (check, z, per record
        evaluations at z, per record full Jacobians at the coarse z); with ``polish``
        None: (None, z, ``evals``, None)."""
        if polish is None:
            return None, z, evals, None
        fine = self.on(polish.grid, polish.solver, POLISH_JACOBIAN)
        full = {}

        def jacobian(x):
            J = fine.jacobian(x)
            full["J"] = [f.full_jacobian(th) for f, th in zip(fine.fwds, fine.thetas(x))]
            return J

        r_coarse = np.concatenate([e[0] for e in evals])
        try:
            check, z_f, _, _ = polish_steps(fine.residual, jacobian, z, lo, hi, polish,
                                            0.5 * float(r_coarse @ r_coarse),
                                            fine.fwds[0].jacobian_method)
            evals_f = fine.evaluate(z_f)
        finally:                        # the solves count even when the budget runs out
            self.n_solves += fine.n_solves
            for fwd, f in zip(self.fwds, fine.fwds):
                fwd.n_solves = f.n_solves
                for key, v in f.timings.items():
                    fwd.timings[key] += v
        return check, z_f, evals_f, full["J"]
