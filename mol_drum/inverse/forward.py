"""The forward map of a fit: parameters -> solves -> cameras -> weighted residuals, and its
Jacobian by finite differences whose solves go through any ``concurrent.futures.Executor``.

A fit has one or two *records*: the surface diagram, and optionally a cross-section photo
at one time (:class:`Record`). Each has its own camera, noise level and linear photometric
coefficients (offset(x), gain(x)); their residuals, each in its own noise units, are
stacked into one vector.

Every solve is the module-level :func:`solve_task` of a picklable task tuple, mapped by
:func:`map_solves` (the one place that touches the executor), so the results are bitwise
the same whatever runs them: CVODE is deterministic and the cameras are applied here.
"""

from __future__ import annotations

import dataclasses
import time
import warnings

import numpy as np

from .._checks import require_choice
from ..batch.executor import map_values
from ..model.meta import ParamInfo, info_of
from ..model.params import Observe
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..run.solve import solve
from .jacobian import JACOBIANS, sensitivity_columns, supports_sensitivities
from .parameters import ParameterSpec
from .photometry import Photometry
from .records import Record, model_times

__all__ = ["solve_task", "map_solves", "Forward", "Record", "model_times", "BudgetExceeded",
           "camera_parameters"]

#: The records' prefixes of a camera's free parameters (``"photometry.blur_mm"``).
CAMERA_PREFIXES = ("photometry", "cross_section")


def camera_parameters() -> dict[str, ParamInfo]:
    """The free parameters of a camera rather than the scene, ``"photometry.blur_mm"`` and
    ``"cross_section.blur_mm"``, with their metadata as :class:`Photometry` declares them
    (``model.meta.param``: fit bounds, finite-difference step, unit)."""
    blur = next(f for f in dataclasses.fields(Photometry) if f.name == "blur_mm")
    return {f"{p}.blur_mm": info_of(blur, p + ".") for p in CAMERA_PREFIXES}


def __getattr__(name):
    if name == "CAMERA_PARAMETERS":        # deprecated: the table became the declarations
        warnings.warn("inverse.forward.CAMERA_PARAMETERS is deprecated: use "
                      "camera_parameters() (Photometry's meta.param declarations)",
                      DeprecationWarning, stacklevel=2)
        return {n: (i.fit_range(None), i.step(0.0)) for n, i in camera_parameters().items()}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: A Broyden update replaces the finite differences only for a step of at most this many
#: finite-difference steps in every parameter (near the optimum; far from it the secant
#: of one step says little about the columns).
BROYDEN_MAX_STEPS = 5.0


class BudgetExceeded(RuntimeError):
    """The fit's time budget ran out (raised before a solve, caught by the fit)."""


def solve_task(task):
    """One forward solve: ``(scene, grid, Solver, symmetry)`` -> (x, diagram, r,
    snapshot at the cross-section's time or None)."""
    scene, grid, solver, symmetry = task
    res = solve(scene, grid, solver=solver, symmetry=symmetry)
    snap = res.snapshots[min(res.snapshots, key=lambda k: abs(k - scene.observe.snapshots[0]))] \
        if scene.observe.snapshots else None
    return res.x, res.diagram, res.r, snap


def map_solves(executor, tasks) -> list:
    """``solve_task`` over ``tasks``, in order: serially (``executor`` None, so a failing solve
    raises its own exception), or through the batch machinery of sweeps
    (:func:`mol_drum.batch.executor.map_values`: a lost process-pool worker is retried once;
    a failed solve is a :class:`~mol_drum.batch.executor.BatchError` naming it)."""
    if executor is None:
        return [solve_task(t) for t in tasks]
    return map_values(solve_task, tasks, executor)


class Forward:
    """Residuals r = w (offset(x) + gain(x) * seen(theta) - data) over all records.

    Parameters
    ----------
    records : list of Record
    scene : Scene
        Everything that is not free; its observe/duration are replaced to hit the data rows
        (and the cross-section's time).
    spec : ParameterSpec
        The free scene parameters.
    camera_names : sequence of str
        Free camera parameters (:func:`camera_parameters`), after the scene's in theta.
    grid : Grid
    solver : Solver
    executor : concurrent.futures.Executor or None
    progress : Progress
        ``update(n_solves, total_estimate, stage=..., cost=..., unit="solves")``.
    deadline : float or None
        ``time.perf_counter()`` after which no new solve starts (:class:`BudgetExceeded`),
        once a first residual has been evaluated.
    jacobian : {"sensitivities", "fd"}
        The scene parameters' columns: from one solve with forward sensitivities
        (:mod:`.jacobian`; default, except with ``cvode-band``, which cannot integrate
        them), or by forward differences, one solve per parameter.
    """

    def __init__(self, records, scene: Scene, spec: ParameterSpec, camera_names,
                 grid: Grid, solver, executor, progress, deadline=None, total=50,
                 jacobian: str = "sensitivities"):
        jacobian = require_choice("jacobian", jacobian, JACOBIANS)
        tied = [*spec.names, *spec.tie]
        self.jacobian_method = (jacobian if supports_sensitivities(solver.integrator, tied)
                                else "fd")
        diagram = records[0].data
        every, duration = model_times(diagram.t)
        snaps = ()
        if len(records) > 1:
            t_h = float(records[1].data.t_h)
            snaps = (t_h,)
            duration = max(duration, t_h)
        self.user_observe = scene.observe
        self.scene = scene.replace(duration=duration,
                                   observe=Observe(diagram_every=every, snapshots=snaps,
                                                   mass=False))
        self.model_t = self.scene.observe.diagram_times(self.scene.duration)
        self.records, self.spec, self.camera_names = records, spec, tuple(camera_names)
        self.grid, self.executor = grid, executor
        self.solver = solver
        self.symmetry = False if any(n.startswith(("flow.B", "initial.centres"))
                                     for n in spec.names) else None
        self.n_scene = len(spec.names)
        self.n_phys = self.n_scene + len(self.camera_names)
        self.fit_linear = [rec.photometry.affine == "fit" for rec in records]
        self.n_affine = sum(rec.n_linear for rec, f in zip(records, self.fit_linear) if f)
        sizes = [rec.d.size for rec in records]
        self.slices = [slice(a, b) for a, b in zip(np.cumsum([0] + sizes[:-1]),
                                                   np.cumsum(sizes))]
        self.w = np.concatenate([rec.w for rec in records])
        self.d = np.concatenate([rec.d for rec in records])
        self.progress, self.deadline, self.total = progress, deadline, total
        self.n_solves = 0
        self.timings = {"residual_s": 0.0, "jacobian_s": 0.0}
        self.best = (np.inf, None)  # (cost, theta) of the lowest residual evaluated
        self.broyden, self.n_broyden = False, 0
        self._last = None          # (theta bytes, solved, seen vector, coefficient list)
        self._jac = None           # (theta bytes, seen columns, exact?, theta_phys, seen)
        self._solved = None        # (scene parameters and grid, solve_task output): a
        # change of the linear coefficients or of the camera alone needs no new solve

    def on(self, grid: Grid, solver, jacobian: str | None = None) -> "Forward":
        """The same fit solved on ``grid`` with ``solver`` (the finer-grid polish): the
        records, parameters, executor, progress and deadline shared, the caches and the
        timings its own (its solve count goes on from this one's); ``jacobian`` (default
        this one's) its Jacobian's method."""
        other = Forward.__new__(Forward)
        other.__dict__.update(self.__dict__)
        tied = [*self.spec.names, *self.spec.tie]
        method = self.jacobian_method if jacobian is None else require_choice(
            "jacobian", jacobian, JACOBIANS)
        other.jacobian_method = (method if supports_sensitivities(solver.integrator, tied)
                                 else "fd")
        other.grid, other.solver = grid, solver
        other.timings = {"residual_s": 0.0, "jacobian_s": 0.0}
        other.best, other.broyden, other.n_broyden = (np.inf, None), False, 0
        other._last = other._jac = other._solved = None
        return other

    # ------------------------------------------------------------------ names and pieces
    @property
    def names(self) -> list[str]:
        """Parameter names of theta: scene, camera, then the fitted linear coefficients."""
        out = list(self.spec.names) + list(self.camera_names)
        for rec, f in zip(self.records, self.fit_linear):
            if f:
                out += rec.linear_names
        return out

    def task(self, theta_phys, fine=None):
        """The solve of ``theta_phys``; ``fine`` = (Grid, Solver) of a finer-grid check."""
        grid, solver = (self.grid, self.solver) if fine is None else fine
        return (self.spec.apply(self.scene, theta_phys[:self.n_scene]), grid, solver,
                self.symmetry)

    def blurs(self, theta_phys) -> list[float]:
        out = []
        for rec in self.records:
            name = f"{rec.prefix}.blur_mm"
            out.append(float(theta_phys[self.n_scene + self.camera_names.index(name)])
                       if name in self.camera_names else rec.photometry.blur_mm)
        return out

    def seen(self, solved, theta_phys) -> np.ndarray:
        """Stacked phi_seen of all records for a ``solve_task`` output."""
        return np.concatenate([rec.seen(solved, b, self.model_t)
                               for rec, b in zip(self.records, self.blurs(theta_phys))])

    def linear(self, theta, s) -> list:
        """Each record's linear coefficients for theta and the stacked phi_seen ``s``."""
        out, k = [], self.n_phys
        for rec, sl, f in zip(self.records, self.slices, self.fit_linear):
            part = theta[k:k + rec.n_linear] if f else None
            k += rec.n_linear if f else 0
            out.append(rec.coefficients(part, s[sl]))
        return out

    def model(self, s, coefs) -> np.ndarray:
        return np.concatenate([rec.intensity(s[sl], c) for rec, sl, c in
                               zip(self.records, self.slices, coefs)])

    def _count(self, n, stage, cost=float("nan")):
        self.n_solves += n
        self.total = max(self.total, self.n_solves + 1)
        self.progress.update(self.n_solves, self.total, stage=stage, cost=cost,
                             unit="solves")

    def _check_budget(self):
        if self.deadline is not None and self.best[1] is not None \
                and time.perf_counter() > self.deadline:
            raise BudgetExceeded(f"the time budget ran out after {self.n_solves} solves")

    def solve_batch(self, tasks, stage):
        self._check_budget()
        outs = map_solves(self.executor, tasks)
        self._count(len(tasks), stage)
        return outs

    # ------------------------------------------------------------------ least squares
    def evaluate(self, theta, fine=None, stage="residual"):
        """(residual vector, solved, seen, coefficients) at ``theta`` (optionally on the
        finer grid and Solver ``fine``)."""
        theta = np.asarray(theta, float)
        self._check_budget()
        start = time.perf_counter()
        key = (theta[:self.n_scene].tobytes(), fine)
        reused = self._solved is not None and self._solved[0] == key
        solved = self._solved[1] if reused else solve_task(self.task(theta[:self.n_phys], fine))
        self._solved = (key, solved)
        s = self.seen(solved, theta[:self.n_phys])
        coefs = self.linear(theta, s)
        r = self.w * (self.model(s, coefs) - self.d)
        self.timings["residual_s"] += time.perf_counter() - start
        cost = 0.5 * float(r @ r)
        self._count(0 if reused else 1, stage, cost)
        if fine is None and cost < self.best[0]:
            self.best = (cost, theta.copy())
        return r, solved, s, coefs

    def residual(self, theta):
        r, solved, s, coefs = self.evaluate(theta)
        self._last = (np.asarray(theta, float).tobytes(), solved, s, coefs)
        return r

    def at(self, theta):
        """Make theta the cached point (one solve unless it already is)."""
        theta = np.asarray(theta, float)
        if self._last is None or self._last[0] != theta.tobytes():
            self.residual(theta)
        return self._last

    def seen_columns(self, theta, exact=True):
        """d phi_seen / d theta_phys (N, n_phys); cached. By forward differences, or, when
        ``exact`` is False and :attr:`broyden` is set, by a Broyden update of the last
        columns (no solve): the secant condition on phi_seen, the change of the columns
        smallest in the norm scaled by the finite-difference steps. Camera parameters need
        no solve either way: the base solve is seen through the changed camera."""
        theta = np.asarray(theta, float)
        key, solved, s0, _ = self.at(theta)
        phys = theta[:self.n_phys]
        h = self.fd_steps(phys)
        if self._jac is not None and self._jac[0] == key and (self._jac[2] or not exact):
            return self._jac[1]
        if not exact and self.broyden and self._jac is not None:
            _, S, _, phys0, s_old = self._jac
            step = (phys - phys0) / np.abs(h)
            if np.any(step != 0) and np.max(np.abs(step)) <= BROYDEN_MAX_STEPS:
                y = s0 - s_old - S @ (phys - phys0)
                S = S + np.outer(y, step / np.abs(h)) / float(step @ step)
                self._jac = (key, S, False, phys.copy(), s0)
                self.n_broyden += 1
                return S
        start = time.perf_counter()
        if self.jacobian_method == "sensitivities" and self.n_scene:
            self._check_budget()
            cols = list(sensitivity_columns(self, phys, self.executor).T)
            self._count(1, "jacobian")
        else:
            tasks = []
            for j in range(self.n_scene):
                th = phys.copy()
                th[j] += h[j]
                tasks.append(self.task(th))
            outs = self.solve_batch(tasks, "jacobian") if tasks else []
            cols = [(self.seen(out, phys) - s0) / hj for out, hj in zip(outs, h)]
        for j in range(self.n_scene, self.n_phys):
            th = phys.copy()
            th[j] += h[j]
            cols.append((self.seen(solved, th) - s0) / h[j])
        cols = np.column_stack(cols)
        self.timings["jacobian_s"] += time.perf_counter() - start
        self._jac = (key, cols, True, phys.copy(), s0)
        return cols

    def keep_jacobian(self, theta):
        """Take the exact columns computed last as those of ``theta`` (a Gauss-Newton step
        away: the error bars then use the Jacobian of the step's start)."""
        key = self.at(theta)[0]
        if self._jac is not None and self._jac[2]:
            self._jac = (key,) + self._jac[1:]

    def fd_steps(self, phys):
        hs = self.spec.fd_steps(phys[:self.n_scene])
        infos = camera_parameters()
        hc = np.array([infos[n].step(v) for n, v in zip(self.camera_names,
                                                         phys[self.n_scene:])])
        back = phys[self.n_scene:] + hc > np.array([infos[n].fit_range(self.scene)[1]
                                                    for n in self.camera_names])
        hc[back] = -hc[back]
        return np.r_[hs, hc]

    def _phys_jacobian(self, theta, exact=True):
        S = self.seen_columns(theta, exact)
        _, _, s0, coefs = self._last
        g = np.concatenate([rec.gain_at_pixels(c) * rec.exposure(rec.design(s0[sl]) @ c)
                            for rec, sl, c in zip(self.records, self.slices, coefs)])
        return (g * self.w)[:, None] * S, s0

    def _linear_columns(self, s0, which):
        """Analytic columns of the linear coefficients of the records in ``which``."""
        cols = []
        for rec, sl, keep in zip(self.records, self.slices, which):
            if not keep:
                continue
            block = np.zeros((self.d.size, rec.n_linear))
            X = rec.design(s0[sl])
            c = self._last[3][self.records.index(rec)]
            block[sl] = (rec.w * rec.exposure(X @ c))[:, None] * X
            cols.append(block)
        return cols

    def jacobian(self, theta, exact=True):
        """Jacobian of :meth:`residual` (N, n_phys + n_affine); ``exact=False`` allows a
        Broyden update (the optimiser's iterations)."""
        J, s0 = self._phys_jacobian(np.asarray(theta, float), exact)
        for rec, sl in zip(self.records, self.slices):
            if rec.photometry.affine == "varpro":
                Q, _ = np.linalg.qr(rec.w[:, None] * rec.design(s0[sl]))
                J[sl] -= Q @ (Q.T @ J[sl])
        return self._project(np.column_stack([J] + self._linear_columns(s0, self.fit_linear)),
                             s0)

    def _project(self, J, s0):
        coefs = self._last[3]
        for rec, sl, c in zip(self.records, self.slices, coefs):
            J[sl] = rec.project_rows(J[sl], s0[sl], c)
        return J

    def full_jacobian(self, theta):
        """Jacobian in the physical parameters and every record's linear coefficients
        (varpro's eliminated columns put back; "fixed" ones left out), for the covariance."""
        J, s0 = self._phys_jacobian(np.asarray(theta, float))
        which = [rec.photometry.affine != "fixed" for rec in self.records]
        return self._project(np.column_stack([J] + self._linear_columns(s0, which)), s0)

    def full_names(self) -> list[str]:
        out = list(self.spec.names) + list(self.camera_names)
        for rec in self.records:
            if rec.photometry.affine != "fixed":
                out += rec.linear_names
        return out
