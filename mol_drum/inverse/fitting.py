"""Least-squares fit of the drum model to a spatio-temporal diagram (and optionally a
cross-section photo), with uncertainties that hold for a camera's pixels.

The fit minimises the sum of squared residuals, each record in its own noise units,
r = (offset(x) + gain(x) * seen(theta) - data) / sigma, with scipy's trust-region reflective
``least_squares`` (``x_scale="jac"``), seen(theta) being the model's phi through the camera
(:mod:`.photometry`). Its Jacobian is computed in :mod:`.forward`: forward differences with
absolute steps per parameter (:mod:`.parameters`), the base solve reused, the photometric
columns analytic, the solves mapped over ``executor``.

Defaults: the fit runs on 172 x (6 + 4) cells with the linear ``kappa`` scheme (measured
fit-grade, the feasibility study ``studies/inverse-fit.md``), then the optimum is checked on
the default solve's grid and scheme, 600 x (28 + 21) ``rational3``, where up to
``Polish.steps`` Gauss-Newton steps with that grid's own Jacobian, projected on the bounds,
are kept while the fine-grid cost drops. The error bars
(:mod:`.uncertainty`) are corrected for the residuals' measured pixel correlation and carry
a systematic term for the polish grid's own bias; a profile over the layer thickness
(:func:`.start.thickness_basins`) looks for a second basin.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..analysis.consistency import check_section
from ..analysis.diagram import Diagram
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..run.budget import MemoryEstimate, check_memory, estimate_memory
from ..run.progress import as_progress
from .assemble import build_result
from .diagnose import SHORT_RECORD_H, chi2_warnings, residual_structure
from .forward import BudgetExceeded, Forward, camera_parameters
from .parameters import ParameterSpec
from .photometry import Photometry
from .polish import MIN_POLISH_GAIN, polish_fit
from .records import fit_records
from .result import FitResult
from .settings import (
    DEFAULT_FREE,
    DEFAULT_TIE,
    FIT_GRID,
    FIT_SCHEME,
    FIT_SOLVER,
    POLISH_GRID,
    POLISH_SCHEME,
    TIME_BUDGET_S,
    FitLimits,
    FitSettings,
    Free,
    Polish,
    check_fit_options,
    finite_or_none,
    free_of,
    from_flat_keywords,
)
from .start import BASIN_CHI2, default_scene, explicit_centres, start_scene, thickness_basins

__all__ = ["fit", "DEFAULT_FREE", "DEFAULT_TIE", "FIT_GRID", "FIT_SCHEME", "FIT_SOLVER",
           "POLISH_GRID", "POLISH_SCHEME", "TIME_BUDGET_S", "Free", "Polish", "FitLimits"]

#: Stopping tolerances of least_squares: a relative cost change of 1e-6 is about 0.1 of a
#: chi^2 unit for a 5 h diagram, and a relative step of 1e-6 is far below any parameter's
#: sd; tighter only burns solves on the integrator's finite-difference noise.
FTOL = XTOL = 1e-6


def fit(diagram: Diagram, scene: Scene | None = None, *, free: Free | tuple = DEFAULT_FREE,
        photometry: Photometry = Photometry(), start="paper", grid: Grid | None = None,
        solver=None, polish: Polish | None = Polish(), cross_section=None,
        limits: FitLimits = FitLimits(), executor=None, progress=None,
        jacobian: str = "sensitivities", **deprecated) -> FitResult:
    """Fit the model's free parameters to ``diagram`` (and ``cross_section``).

    Parameters
    ----------
    diagram : Diagram
        phi or intensity, tracer bright; ``sigma`` (else estimated: Diagram.noise_sigma)
        weighs the pixels and sets chi^2.
    scene : Scene, optional
        Everything not free (default: the paper scene with the pulse centres of the first
        row, from :func:`~mol_drum.analysis.pulses.track_pulses`).
    free : Free or sequence of str
        The fitted parameters: :class:`~mol_drum.inverse.settings.Free` (dotted paths, with
        their ties, bounds and finite-difference steps), or the paths alone
        (``"flow.A"``: all its entries; any numeric scene parameter, and
        ``"photometry.blur_mm"`` / ``"cross_section.blur_mm"``, the cameras' blur, mm), with
        the default tie D_r^s = D_x^s (dropped when D_r^s itself is freed).
    photometry : Photometry
        The diagram's camera: blur (mm), offset/gain and the flat field (default fitted).
    start : "paper", "scene", Scene, dict or PaperEstimates
        Start values: the paper-style estimates of the diagram (checked against the tracks'
        speeds, :func:`~mol_drum.inverse.start.plausible_velocity`; a free thickness from
        the cross-section's boundary, :func:`~mol_drum.analysis.layers.estimate_thickness`),
        the estimates already made (``paper_estimates(diagram, section)``), the scene's
        values, another scene, or a dict path -> value over the scene.
    grid, solver : Grid, Solver
        The fit's solves (default 172 x (6 + 4), ``Solver(scheme="kappa", rtol=1e-3)``).
    polish : Polish or None
        The finer-grid check and polish (default ``Polish()``: 600 x (28 + 21), the fit's
        Solver with rational3, 2 steps); None skips it (a warning says so).
    cross_section : CrossSection or (CrossSection, Photometry), optional
        A photo of phi(r, x) at its ``t_h`` (h) and its camera (default: no blur, offset
        and gain fitted), fitted jointly: its residuals in its own noise units (``sigma``,
        else estimated) beside the diagram's.
    limits : FitLimits
        Evaluations, wall time, the thickness profile and Broyden updates (default
        ``FitLimits()``: 30, 600 s, both on).
    executor : concurrent.futures.Executor, optional
        Runs the Jacobian's solves (threads do not help: CVODE holds the GIL).
    progress : Progress, optional
        ``update(done_solves, total_estimate, stage=..., cost=..., unit="solves")`` and
        ``close()`` (:mod:`mol_drum.run.progress`).
    jacobian : {"sensitivities", "fd"}
        The scene parameters' Jacobian columns: from one solve with forward sensitivities
        (:mod:`.jacobian`, default; ``cvode-band`` falls back to differences), or by
        forward differences, one solve per parameter (the reference).
    **deprecated
        The former flat keywords (``tie``, ``bounds``, ``steps``, ``scheme``,
        ``integrator``, ``rtol``, ``atol``, ``polish_scheme``, ``polish_steps``,
        ``cross_section_photometry``, ``max_nfev``, ``time_budget_s``, ``basins``,
        ``broyden``), mapped onto the objects above with a DeprecationWarning
        (:func:`~mol_drum.inverse.settings.from_flat_keywords`).

    Returns
    -------
    FitResult
    """
    clock = (time.perf_counter(), time.process_time())
    if grid is not None and not isinstance(grid, Grid):
        raise ValueError(f"grid must be a Grid, e.g. Grid(172, 6, 4), or None; got "
                         f"{type(grid).__name__} {grid!r:.60}")
    solver, polish, section, limits = from_flat_keywords(deprecated, solver, polish,
                                                         cross_section, limits)
    job = _prepare(diagram, scene, free_of(free, deprecated), photometry, start,
                   grid or FIT_GRID, solver, polish, section, limits, executor, progress,
                   clock[0], jacobian)
    return _finish(job, _optimise(job), clock)


@dataclass
class _Job:
    """A prepared fit: the forward map, its start and bounds, and what is collected."""

    diagram: Diagram
    scene: Scene
    spec: ParameterSpec
    fwd: Forward
    settings: FitSettings
    theta0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    progress: object
    warnings: list = field(default_factory=list)
    diagnostics: dict = field(default_factory=dict)


def _prepare(diagram, scene, free: Free, photometry, start, grid, solver, polish, section,
             limits, executor, progress, t_start, jacobian="sensitivities") -> _Job:
    """Checks, the free parameters and their start, the records and the forward map."""
    check_fit_options(diagram, photometry, executor=executor, progress=progress)
    progress = as_progress(progress)
    warnings: list[str] = []
    scene = default_scene(diagram) if scene is None else scene
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    cameras = camera_parameters()
    camera_names = [n for n in free.paths if n in cameras]
    scene_names = [n for n in free.paths if n not in cameras]
    if "cross_section.blur_mm" in camera_names and section is None:
        raise ValueError("free names cross_section.blur_mm but no cross_section= is given")
    scene = explicit_centres(scene, scene_names)
    spec = ParameterSpec.build(scene, scene_names, free.tie, free.bounds, free.steps)
    scene = start_scene(diagram, scene, spec, start, warnings,
                        None if section is None else section[0])
    records = fit_records(diagram, photometry, section, scene)
    check_section(None if section is None else section[0], diagram=diagram,
                  geometry=scene.geometry)
    deadline = None if limits.time_budget_s is None else t_start + limits.time_budget_s
    fwd = Forward(records, scene, spec, camera_names, grid, solver, executor, progress,
                  deadline, total=5 * (len(spec.names) + 1) + 8, jacobian=jacobian)
    fwd.broyden = limits.broyden
    check_memory(fit_memory(fwd, scene, grid, solver, polish), what="this fit")
    theta0 = np.r_[spec.values(scene), [r.photometry.blur_mm for r in records
                                        for n in camera_names if n.startswith(r.prefix)]]
    lo = np.r_[spec.lower, [cameras[n].fit_range(scene)[0] for n in camera_names]]
    hi = np.r_[spec.upper, [cameras[n].fit_range(scene)[1] for n in camera_names]]
    settings = FitSettings(
        free=tuple(spec.names) + tuple(camera_names), tie=dict(spec.tie),
        bounds={nm: (finite_or_none(a), finite_or_none(b))
                for nm, a, b in zip(fwd.names, lo, hi)},
        start=dict(zip(fwd.names, map(float, theta0))), photometry=photometry, grid=grid,
        solver=solver, polish=polish, limits=limits,
        section_photometry=None if section is None else records[1].photometry,
        section_t_h=None if section is None else float(section[0].t_h))
    return _Job(diagram, scene, spec, fwd, settings, theta0, lo, hi, progress, warnings)


def fit_memory(fwd: Forward, scene: Scene, grid: Grid, solver, polish) -> MemoryEstimate:
    """The memory of a fit, for the check before its first solve: the larger of its solves
    (the fit grid's with the Jacobian's sensitivities when it uses them, n_scene + 1 blocks;
    the polish grid's, one block) beside the Jacobian and its copies (four arrays of pixels
    by columns: J, the full J with the camera's linear coefficients, the optimiser's and
    the SVD's). A guard against the absurd (a diagram of 10^7 pixels, 10^3 parameters), not
    a prediction to the megabyte: it was not measured against a fit's peak."""
    blocks = 1 + fwd.n_scene if fwd.jacobian_method == "sensitivities" else 1
    runs = [(estimate_memory(scene, grid, integrator=solver.build_integrator()), blocks)]
    if polish is not None:
        fine = polish.solver_for(solver)
        runs.append((estimate_memory(scene, polish.grid, integrator=fine.build_integrator()),
                     1))
    est, k = max(runs, key=lambda r: r[1] * sum(b for b, _ in r[0].solver.values()))
    columns = fwd.n_phys + fwd.n_affine
    return MemoryEstimate(
        solver={name: (k * b, why) for name, (b, why) in est.solver.items()},
        records=est.records,
        output={"Jacobian and its copies": (4 * 8 * fwd.d.size * columns,
                                            "the data's pixels and the free parameters")})


@dataclass
class _Found:
    """Where the optimiser ended, and the final (polished) point."""

    theta: np.ndarray           # the coarse optimum
    theta_final: np.ndarray     # after the polish
    r_fit: np.ndarray
    r_final: np.ndarray
    c_final: list
    J: np.ndarray               # in the optimiser's parameters, at theta
    J_full: np.ndarray          # with every record's linear coefficients
    check: dict | None
    status: int
    message: str
    active: np.ndarray
    ran_out: bool = False
    J_final: np.ndarray | None = None   # full Jacobian at theta_final (the polish grid's)


def _optimise(job: _Job) -> _Found:
    """The local fit, the second basin, and the finer-grid check and polish; or, when the
    time budget runs out, the best point reached."""
    fwd, limits, polish = job.fwd, job.settings.limits, job.settings.polish
    try:
        x0 = _linear_start(fwd, job.theta0)
        lo, hi = (np.r_[v, np.full(fwd.n_affine, s)] for v, s in
                  ((job.lo, -np.inf), (job.hi, np.inf)))
        sol = _minimise(fwd, x0, lo, hi, limits.max_nfev)
        if limits.basins:
            sol = _second_basin(fwd, sol, lo, hi, limits.max_nfev, job.warnings,
                                job.diagnostics)
        theta = sol.x
        job.diagnostics.update(coarse=dict(zip(fwd.names, map(float, theta))),
                               nfev=int(sol.nfev), njev=int(sol.njev or 0),
                               broyden_updates=fwd.n_broyden)
        J = fwd.jacobian(theta)
        J_full = fwd.full_jacobian(theta)
        _, _, s_fit, c_fit = fwd.at(theta)
        r_fit = fwd.w * (fwd.model(s_fit, c_fit) - fwd.d)
        check, theta_f, r_final, c_final, J_fine = polish_fit(fwd, theta, r_fit, c_fit, polish,
                                                           lo, hi)
        return _Found(theta, theta_f, r_fit, r_final, c_final, J, J_full, check,
                      sol.status, str(sol.message), sol.active_mask,
                      J_final=J_full if J_fine is None else J_fine)
    except BudgetExceeded:
        fwd.deadline = None         # the result needs the best point's Jacobian
        theta = fwd.best[1]
        J = fwd.jacobian(theta)
        J_full = fwd.full_jacobian(theta)
        _, _, s_fit, c_final = fwd.at(theta)
        r = fwd.w * (fwd.model(s_fit, c_final) - fwd.d)
        message = (f"time budget of {limits.time_budget_s:g} s exhausted after "
                   f"{fwd.n_solves} solves; the values are the best point reached, not an "
                   "optimum")
        job.warnings.append(message)
        return _Found(theta, theta, r, r, c_final, J, J_full, None, 0, message,
                      np.zeros(theta.size), ran_out=True)


def _finish(job: _Job, found: _Found, clock) -> FitResult:
    """The error bars, the diagnostics and warnings, the timings: the FitResult, built
    once."""
    fwd, diagnostics, warnings = job.fwd, job.diagnostics, job.warnings
    if job.settings.polish is None:
        warnings.append("no finer-grid check (polish=None): the coarse grid's bias is unknown")
    diagnostics["check"] = check = found.check
    J_final = found.J_full if found.J_final is None else found.J_final
    fields = build_result(fwd, found.theta_final, found.r_final, found.c_final,
                          J_final, check, diagnostics, warnings,
                          bounds=(job.lo, job.hi, fwd.fd_steps(found.theta_final[:fwd.n_phys])))
    diagnostics["structure"] = structure = residual_structure(
        *_first_record_residual(fwd, found.r_final))
    if not found.ran_out:
        _record_warnings(warnings, job.diagram, job.spec, found.active, fwd, found.theta,
                         found.J_full, found.r_fit, fields["chi2_dof"], diagnostics,
                         structure, job.scene)
        if found.status == 0:
            warnings.append(f"the optimiser stopped after max_nfev = "
                            f"{job.settings.limits.max_nfev} evaluations without converging")
    job.progress.close()
    wall_s = time.perf_counter() - clock[0]
    timings = dict(fwd.timings, polish_s=check.pop("polish_s", 0.0) if check else 0.0)
    timings["other_s"] = wall_s - timings["residual_s"] - timings["jacobian_s"]
    timings["cpu_s"] = time.process_time() - clock[1]        # this process only
    return FitResult(**fields, n_solves=fwd.n_solves, wall_s=wall_s, timings=timings,
                     converged=bool(found.status > 0), message=found.message,
                     warnings=tuple(warnings), settings=job.settings,
                     diagnostics=diagnostics)


def _linear_start(fwd, theta_phys):
    """The fitted linear coefficients by weighted least squares at the start (one solve)."""
    theta_phys = np.asarray(theta_phys, float)[:fwd.n_phys]
    if not fwd.n_affine:
        return theta_phys
    _, _, s, _ = fwd.evaluate(np.r_[theta_phys, np.zeros(fwd.n_affine)], stage="start")
    fwd.best = (np.inf, None)      # that point had no coefficients yet
    parts = [rec.solve_linear(s[sl]) for rec, sl, f in
             zip(fwd.records, fwd.slices, fwd.fit_linear) if f]
    return np.r_[theta_phys, np.concatenate(parts)]


def _minimise(fwd, x0, lo, hi, max_nfev):
    """The local fit. The optimiser's Jacobians after the first are Broyden updates when
    ``fwd.broyden``; then the exact Jacobian at its end checks it: Gauss-Newton steps with
    it (one solve each, at most 2) are taken while they predict a cost drop above
    :data:`MIN_POLISH_GAIN` and deliver one (an approximate Jacobian can stop the optimiser
    early on ftol)."""
    before = fwd.n_broyden
    sol = least_squares(fwd.residual, x0, jac=lambda x: fwd.jacobian(x, exact=False),
                        bounds=(lo, hi), method="trf", x_scale="jac", max_nfev=max_nfev,
                        ftol=FTOL, xtol=XTOL)
    if fwd.n_broyden == before or sol.status <= 0:
        return sol
    J = fwd.jacobian(sol.x)
    r = fwd.residual(sol.x)
    for _ in range(2):
        delta = np.linalg.lstsq(J, -r, rcond=None)[0]
        if 0.5 * float(np.sum((J @ delta) ** 2)) < MIN_POLISH_GAIN:
            break
        trial = np.clip(sol.x + delta, lo, hi)
        r_t = fwd.residual(trial)
        if not 0.5 * float(r_t @ r_t) < 0.5 * float(r @ r):
            break
        sol.x, r = trial, r_t
        sol.cost = 0.5 * float(r @ r)
        fwd.keep_jacobian(trial)
    fwd.at(sol.x)
    return sol


def _second_basin(fwd, sol, lo, hi, max_nfev, warnings, diagnostics):
    """The thickness profile; a local fit from the best other basin when its first-order
    profile cost comes within :data:`BASIN_CHI2` of the optimum (or below)."""
    J = fwd.jacobian(sol.x)
    found = thickness_basins(fwd, sol.x, J, sol.cost, lo, hi)
    if not found:
        return sol
    diagnostics["basins"] = [{"thickness_mm": h, "profile_cost": c} for h, c in found]
    h_alt, c_alt = min(found, key=lambda hc: hc[1])
    if c_alt > sol.cost + BASIN_CHI2 / 2:
        return sol
    i = fwd.spec.names.index("geometry.surface_thickness")
    x0 = np.array(sol.x, float)
    x0[i] = h_alt
    alt = _minimise(fwd, x0, lo, hi, max_nfev)
    best, other = (alt, sol) if alt.cost < sol.cost else (sol, alt)
    gap = 2 * (other.cost - best.cost)
    diagnostics["second_basin"] = {"thickness_mm": float(other.x[i]), "delta_chi2": gap}
    if gap < BASIN_CHI2 and abs(other.x[i] - best.x[i]) > 0.05 * best.x[i]:
        warnings.append(f"another basin of geometry.surface_thickness at "
                        f"{other.x[i]:.3g} mm is within {gap:.2g} chi2 units of the best "
                        f"({best.x[i]:.3g} mm): the data do not decide between them")
    return best


def _first_record_residual(fwd, r):
    rec, sl = fwd.records[0], fwd.slices[0]
    img = np.zeros(rec.shape)
    img.ravel()[rec.valid.ravel()] = r[sl]
    return img, rec.valid


def _record_warnings(warnings, diagram, spec, active, fwd, theta, J, r, chi2_dof, diagnostics,
                     structure, scene):
    span = float(diagram.t[-1] - diagram.t[0])
    if "geometry.surface_thickness" in spec.names and span < SHORT_RECORD_H \
            and len(fwd.records) == 1:
        warnings.append(f"the record ({span:.2g} h) is short for a free "
                        f"geometry.surface_thickness: it shows mainly once tracer has gone "
                        f"round through the bulk (study: sd 1.6 mm from 15 min, 0.06 mm from "
                        f"2 h); fix it, add a cross_section, or use a longer record")
    diagnostics["candidates"] = chi2_warnings(warnings, fwd, spec, theta, J, r, chi2_dof,
                                              scene, structure)
