"""Least-squares fit of the drum model to a spatio-temporal diagram (and optionally a
cross-section photo), with uncertainties that hold for a camera's pixels.

The fit minimises the sum of squared residuals, each record in its own noise units,
r = (offset(x) + gain(x) * seen(theta) - data) / sigma, with scipy's trust-region reflective
``least_squares`` (``x_scale="jac"``), seen(theta) being the model's phi through the camera
(:mod:`.photometry`). Its Jacobian is computed in :mod:`.forward`: forward differences with
absolute steps per parameter (:mod:`.parameters`), the base solve reused, the photometric
columns analytic, the solves mapped over ``executor``.

Measured fit-grade defaults (the feasibility study, ``studies/inverse-fit.md``): the fit
runs on 172 x (6 + 4) cells with the linear ``kappa`` scheme, then the optimum is checked on
345 x (16 + 12) ``vanleer``, where up to ``polish_steps`` Gauss-Newton steps reusing the
coarse Jacobian are kept while the fine-grid cost drops. The error bars
(:mod:`.uncertainty`) are corrected for the residuals' measured pixel correlation and carry
a systematic term for the polish grid's own bias; a profile over the layer thickness
(:func:`.start.thickness_basins`) looks for a second basin.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from .._checks import require_choice, require_number
from ..analysis.diagram import Diagram
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..numerics.method import Solver
from ..numerics.schemes import SCHEMES
from ..run.progress import as_progress
from .assemble import build_result
from .diagnose import SHORT_RECORD_H, chi2_warnings, residual_structure
from .forward import CAMERA_PARAMETERS, BudgetExceeded, Forward, Record
from .parameters import ParameterSpec
from .photometry import Photometry
from .result import FitResult
from .start import BASIN_CHI2, default_scene, explicit_centres, start_scene, thickness_basins

__all__ = ["fit", "DEFAULT_FREE", "DEFAULT_TIE", "FIT_GRID", "FIT_SCHEME", "FIT_SOLVER",
           "POLISH_GRID", "POLISH_SCHEME", "TIME_BUDGET_S"]

DEFAULT_FREE = ("diffusion.surface_axial", "flow.A", "flow.B", "geometry.surface_thickness")
DEFAULT_TIE = {"diffusion.surface_radial": "diffusion.surface_axial"}
FIT_GRID, FIT_SCHEME = Grid(172, 6, 4), "kappa"
FIT_SOLVER = Solver(scheme=FIT_SCHEME, rtol=1e-3)
POLISH_GRID, POLISH_SCHEME = Grid(345, 16, 12), "vanleer"

#: Stopping tolerances of least_squares: a relative cost change of 1e-6 is about 0.1 of a
#: chi^2 unit for a 5 h diagram, and a relative step of 1e-6 is far below any parameter's
#: sd; tighter only burns solves on the integrator's finite-difference noise.
FTOL = XTOL = 1e-6

#: A polish step is taken only when Gauss-Newton predicts a cost drop above this.
MIN_POLISH_GAIN = 0.25

#: Default wall-time budget of a fit (s): a start so bad that every solve is stiff ends
#: with a message instead of running for hours (a normal 12-parameter fit: 5-25 s).
TIME_BUDGET_S = 600.0

_DEFAULT_TIE = object()


def fit(diagram: Diagram, scene: Scene | None = None, *, free=DEFAULT_FREE, tie=_DEFAULT_TIE,
        bounds=None, steps=None, photometry: Photometry = Photometry(), start="paper",
        grid: Grid | None = None, solver: Solver | None = None, scheme: str | None = None,
        integrator: str | None = None, rtol: float | None = None, atol: float | None = None,
        polish: Grid | None = POLISH_GRID,
        polish_scheme: str = POLISH_SCHEME, polish_steps: int = 2, cross_section=None,
        cross_section_photometry: Photometry | None = None, basins: bool = True,
        broyden: bool = True, time_budget_s: float | None = TIME_BUDGET_S, executor=None,
        max_nfev: int = 30, progress=None) -> FitResult:
    """Fit the model's free parameters to ``diagram`` (and ``cross_section``).

    Parameters
    ----------
    diagram : Diagram
        phi or intensity, tracer bright; ``sigma`` (else estimated: Diagram.noise_sigma)
        weighs the pixels and sets chi^2.
    scene : Scene, optional
        Everything not free (default: the paper scene with the pulse centres of the first
        row, from :func:`~mol_drum.analysis.pulses.track_pulses`).
    free : sequence of str
        Dotted paths (``"flow.A"``: all its entries); any numeric scene parameter, and
        ``"photometry.blur_mm"`` / ``"cross_section.blur_mm"`` (the cameras' blur, mm).
    tie : dict target -> source
        Kept equal (default D_r^s = D_x^s, dropped when D_r^s itself is freed).
    bounds, steps : dict path -> (low, high) / absolute step, optional
        Override the physical bounds and finite-difference steps of scene parameters.
    photometry : Photometry
        The diagram's camera: blur (mm), offset/gain and the flat field (default fitted).
    start : "paper", "scene", Scene or dict
        Start values: the paper-style estimates of the diagram (checked against the tracks'
        speeds, :func:`~mol_drum.inverse.start.plausible_velocity`), the scene's values,
        another scene, or a dict path -> value over the scene.
    grid, solver
        The fit's solves (default 172 x (6 + 4), ``Solver(scheme="kappa", rtol=1e-3)``);
        ``scheme``, ``integrator``, ``rtol``, ``atol`` override those fields of ``solver``.
    polish, polish_scheme, polish_steps
        The finer-grid check and polish (default 345 x (16 + 12), vanleer, 2 steps);
        ``polish=None`` skips it (a warning says so).
    cross_section : CrossSection, optional
        A photo of phi(r, x) at ``cross_section.t_h`` (h), fitted jointly: its residuals
        in its own noise units (``sigma``, else estimated) beside the diagram's.
    cross_section_photometry : Photometry, optional
        Its camera (default: no blur, offset and gain fitted).
    basins : bool
        Profile the cost over the layer thickness for a second basin (default True, when
        the thickness is free: 5 coarse solves).
    broyden : bool
        The optimiser's Jacobians after the first are Broyden updates (no solves); the
        error bars always use finite differences at the optimum.
    time_budget_s : float or None
        Wall time after which no new solve starts (default 600 s); the fit then ends, not
        converged, with a message.
    executor : concurrent.futures.Executor, optional
        Runs the Jacobian's solves (threads do not help: CVODE holds the GIL).
    max_nfev : int
        Residual evaluations of the optimiser.
    progress : Progress, optional
        ``update(done_solves, total_estimate, stage=..., cost=..., unit="solves")`` and
        ``close()`` (:mod:`mol_drum.run.progress`).

    Returns
    -------
    FitResult
    """
    t_start, cpu_start = time.perf_counter(), time.process_time()
    grid = FIT_GRID if grid is None else grid
    for label, value in (("grid", grid), ("polish", polish)):
        if value is not None and not isinstance(value, Grid):
            raise ValueError(f"{label} must be a Grid, e.g. Grid(172, 6, 4), or None; got "
                             f"{type(value).__name__} {value!r:.60}")
    solver = _solver(solver, scheme=scheme, integrator=integrator, rtol=rtol, atol=atol)
    _check_options(diagram, photometry, solver.scheme, polish_scheme, polish, max_nfev,
                   free=free, steps=steps, rtol=solver.rtol, polish_steps=polish_steps,
                   executor=executor, progress=progress, time_budget_s=time_budget_s)
    progress = as_progress(progress)
    warnings: list[str] = []
    scene = default_scene(diagram) if scene is None else scene
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    names = (free,) if isinstance(free, str) else tuple(free)
    camera_names = [n for n in names if n in CAMERA_PARAMETERS]
    scene_names = [n for n in names if n not in CAMERA_PARAMETERS]
    if "cross_section.blur_mm" in camera_names and cross_section is None:
        raise ValueError("free names cross_section.blur_mm but no cross_section= is given")
    scene = explicit_centres(scene, scene_names)
    if tie is _DEFAULT_TIE:
        tie = {t: s for t, s in DEFAULT_TIE.items() if t not in set(scene_names)}
    spec = ParameterSpec.build(scene, scene_names, tie, bounds, steps)
    scene = start_scene(diagram, scene, spec, start, warnings)
    records = _records(diagram, photometry, cross_section, cross_section_photometry, scene)
    deadline = None if time_budget_s is None else t_start + time_budget_s
    fwd = Forward(records, scene, spec, camera_names, grid, solver, executor, progress,
                  deadline, total=5 * (len(spec.names) + 1) + 8)
    fwd.broyden = bool(broyden)
    theta0 = np.r_[spec.values(scene), [r.photometry.blur_mm for r in records
                                        for n in camera_names if n.startswith(r.prefix)]]
    lo = np.r_[spec.lower, [CAMERA_PARAMETERS[n][0][0] for n in camera_names]]
    hi = np.r_[spec.upper, [CAMERA_PARAMETERS[n][0][1] for n in camera_names]]
    settings = {"free": list(spec.names) + camera_names, "tie": spec.tie,
                "bounds": {nm: [_finite(a), _finite(b)] for nm, a, b in
                           zip(fwd.names, lo, hi)},
                "photometry": photometry.to_dict(), "grid": grid.to_dict(),
                "scheme": solver.scheme, "rtol": solver.rtol, "solver": solver.to_dict(),
                "polish": polish.to_dict() if polish else None,
                "polish_scheme": polish_scheme if polish else None,
                "polish_steps": int(polish_steps), "time_budget_s": time_budget_s,
                "start": dict(zip(fwd.names, map(float, theta0)))}
    if cross_section is not None:
        settings["cross_section_photometry"] = records[1].photometry.to_dict()
        settings["cross_section_t_h"] = float(cross_section.t_h)
    ran_out = False
    try:
        x0 = _linear_start(fwd, theta0)
        lo, hi = (np.r_[v, np.full(fwd.n_affine, s)] for v, s in ((lo, -np.inf), (hi, np.inf)))
        sol = _minimise(fwd, x0, lo, hi, max_nfev)
        if basins:
            sol = _second_basin(fwd, sol, lo, hi, max_nfev, warnings, settings)
        theta, status, message = sol.x, sol.status, str(sol.message)
        settings.update(coarse=dict(zip(fwd.names, map(float, theta))), nfev=int(sol.nfev),
                        njev=int(sol.njev or 0), broyden_updates=fwd.n_broyden)
        J = fwd.jacobian(theta)
        J_full = fwd.full_jacobian(theta)
        _, _, s_fit, c_fit = fwd.at(theta)
        r_fit = fwd.w * (fwd.model(s_fit, c_fit) - fwd.d)
        check, theta_f, r_final, c_final = _polish(fwd, theta, J, r_fit, c_fit, polish,
                                                   polish_scheme, polish_steps, lo, hi)
        active = sol.active_mask
    except BudgetExceeded:
        fwd.deadline, ran_out = None, True      # the result needs the best point's Jacobian
        theta = theta_f = fwd.best[1]
        J = fwd.jacobian(theta)
        J_full = fwd.full_jacobian(theta)
        _, _, s_fit, c_final = fwd.at(theta)
        r_fit = r_final = fwd.w * (fwd.model(s_fit, c_final) - fwd.d)
        check, status, active = None, 0, np.zeros(theta.size)
        message = (f"time budget of {time_budget_s:g} s exhausted after {fwd.n_solves} "
                   f"solves; the values are the best point reached, not an optimum")
        warnings.append(message)
    if polish is None:
        warnings.append("no finer-grid check (polish=None): the coarse grid's bias is unknown")
    settings["check"] = check
    res = build_result(fwd, theta_f, r_final, c_final, J_full, check, settings,
                       warnings)
    res.settings["structure"] = structure = residual_structure(
        *_first_record_residual(fwd, r_final))
    if not ran_out:
        _record_warnings(warnings, diagram, spec, active, fwd, theta, J_full, r_fit, res,
                         structure, scene)
        if status == 0:
            warnings.append(f"the optimiser stopped after max_nfev = {max_nfev} evaluations "
                            "without converging")
    res.warnings = warnings
    res.converged, res.message = bool(status > 0), message
    progress.close()
    res.wall_s = time.perf_counter() - t_start
    res.timings = dict(fwd.timings, polish_s=check.pop("polish_s", 0.0) if check else 0.0)
    res.timings["other_s"] = res.wall_s - res.timings["residual_s"] - res.timings["jacobian_s"]
    res.timings["cpu_s"] = time.process_time() - cpu_start        # this process only
    res.n_solves = fwd.n_solves
    return res


def _solver(solver, **fields) -> Solver:
    if solver is None:
        solver = FIT_SOLVER
    if not isinstance(solver, Solver):
        raise ValueError(f"solver must be a Solver or None, got {type(solver).__name__}")
    over = {k: v for k, v in fields.items() if v is not None}
    return Solver(**dict(solver.to_dict(), **over)) if over else solver


def _check_options(diagram, photometry, scheme, polish_scheme, polish, max_nfev, *,
                   free=(), steps=None, rtol=1e-3, polish_steps=2, executor=None,
                   progress=None, time_budget_s=None):
    """The fit's options, before any solve: each refusal a ValueError naming the option."""
    if not isinstance(diagram, Diagram):
        raise ValueError(f"diagram must be a Diagram, got {type(diagram).__name__}")
    if not isinstance(photometry, Photometry):
        raise ValueError(f"photometry must be a Photometry, got {type(photometry).__name__}")
    for name, s in (("scheme", scheme), ("polish_scheme", polish_scheme)):
        require_choice(name, s, SCHEMES)
    if polish is not None and not isinstance(polish, Grid):
        raise ValueError(f"polish must be a Grid or None, got {type(polish).__name__}")
    require_number("max_nfev", max_nfev, 1, integer=True)
    require_number("rtol", rtol, 0, 1, lo_open=True, hi_open=True)
    require_number("polish_steps", polish_steps, 0, integer=True)
    if steps is not None and not isinstance(steps, dict):
        raise ValueError(f"steps must be a dict {{path: absolute step}}, got {steps!r}")
    for path, h in (steps or {}).items():
        require_number(f"steps[{path!r}]", h, 0, lo_open=True)
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must be None or a concurrent.futures.Executor (with "
                         f"submit), got {type(executor).__name__}")
    for path in (free,) if isinstance(free, str) else (free or ()):
        if isinstance(path, str) and (path.split(".")[0] == "observe"
                                      or path in ("duration", "initial.count")):
            raise ValueError(f"free = {path!r} is not a physical parameter of the drum: a fit "
                             "frees geometry, flow, diffusion or the initial pulses' "
                             "positions and widths, not what is observed or for how long")
    if time_budget_s is not None:
        require_number("time_budget_s", time_budget_s, 0, lo_open=True, unit="s")


def _records(diagram, photometry, cs, cs_photometry, scene):
    L = scene.geometry.length
    sigma = diagram.sigma if diagram.sigma is not None else diagram.noise_sigma()
    if not np.all(np.asarray(sigma) > 0):
        raise ValueError("the diagram's noise level is 0 (noise-free data): pass sigma= to "
                         "the Diagram")
    out = [Record("diagram", diagram, sigma, photometry,
                  (float(diagram.x_edges[0]), float(diagram.x_edges[-1])))]
    if cs is None:
        return out
    for attr in ("x", "r", "values", "t_h"):
        if not hasattr(cs, attr):
            raise ValueError(f"cross_section must be a CrossSection (x, r, values, mask, "
                             f"sigma, t_h), got {type(cs).__name__} without {attr!r}")
    cs_photometry = cs_photometry or Photometry()
    if not isinstance(cs_photometry, Photometry):
        raise ValueError("cross_section_photometry must be a Photometry, got "
                         f"{type(cs_photometry).__name__}")
    s_cs = cs.sigma if cs.sigma is not None else _section_sigma(cs)
    if not s_cs > 0:
        raise ValueError("the cross-section's noise level is 0: pass it a sigma")
    out.append(Record("section", cs, s_cs, cs_photometry, (0.0, L)))
    return out


def _section_sigma(cs) -> float:
    """sqrt(mean(d^2) / 6), d the second difference along x (the diagram's estimator)."""
    v = np.asarray(cs.values, float)
    ok = np.ones(v.shape, bool) if cs.mask is None else np.asarray(cs.mask, bool)
    d = v[:, :-2] - 2 * v[:, 1:-1] + v[:, 2:]
    m = ok[:, :-2] & ok[:, 1:-1] & ok[:, 2:]
    return float(np.sqrt(np.mean(np.square(d[m])) / 6.0))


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


def _second_basin(fwd, sol, lo, hi, max_nfev, warnings, settings):
    """The thickness profile; a local fit from the best other basin when its first-order
    profile cost comes within :data:`BASIN_CHI2` of the optimum (or below)."""
    J = fwd.jacobian(sol.x)
    found = thickness_basins(fwd, sol.x, J, sol.cost, lo, hi)
    if not found:
        return sol
    settings["basins"] = [{"thickness_mm": h, "profile_cost": c} for h, c in found]
    h_alt, c_alt = min(found, key=lambda hc: hc[1])
    if c_alt > sol.cost + BASIN_CHI2 / 2:
        return sol
    i = fwd.spec.names.index("geometry.surface_thickness")
    x0 = np.array(sol.x, float)
    x0[i] = h_alt
    alt = _minimise(fwd, x0, lo, hi, max_nfev)
    best, other = (alt, sol) if alt.cost < sol.cost else (sol, alt)
    gap = 2 * (other.cost - best.cost)
    settings["second_basin"] = {"thickness_mm": float(other.x[i]), "delta_chi2": gap}
    if gap < BASIN_CHI2 and abs(other.x[i] - best.x[i]) > 0.05 * best.x[i]:
        warnings.append(f"another basin of geometry.surface_thickness at "
                        f"{other.x[i]:.3g} mm is within {gap:.2g} chi2 units of the best "
                        f"({best.x[i]:.3g} mm): the data do not decide between them")
    return best


def _polish(fwd, theta, J, r, coefs, grid, scheme, steps, lo, hi):
    """Finer-grid check and Gauss-Newton polish with the coarse Jacobian J; also the
    predicted step that remains (to judge whether the polish converged)."""
    if grid is None:
        return None, theta, r, coefs
    t0 = time.perf_counter()
    fine = (grid, scheme)
    r_f, _, _, c_f = fwd.evaluate(theta, fine, stage="check")
    best = (0.5 * float(r_f @ r_f), theta, r_f, c_f)
    check = {"grid": f"{grid.nx}x({grid.n_inner}+{grid.n_surface})", "scheme": scheme,
             "cost_coarse": 0.5 * float(r @ r), "cost_at_fit": best[0], "steps_accepted": 0}
    remaining = np.zeros_like(theta)
    for k in range(steps + 1):
        delta = np.linalg.lstsq(J, -best[2], rcond=None)[0]
        remaining = delta
        if k == steps or 0.5 * float(np.sum((J @ delta) ** 2)) < MIN_POLISH_GAIN:
            break
        trial = np.clip(best[1] + delta, lo, hi)
        r_t, _, _, c_t = fwd.evaluate(trial, fine, stage="polish")
        cost = 0.5 * float(r_t @ r_t)
        if not cost < best[0]:
            break
        best = (cost, trial, r_t, c_t)
        check["steps_accepted"] += 1
    check.update(cost_final=best[0], polish_s=time.perf_counter() - t0,
                 shift=(best[1] - theta).tolist(), remaining=remaining.tolist())
    return check, best[1], best[2], best[3]


def _first_record_residual(fwd, r):
    rec, sl = fwd.records[0], fwd.slices[0]
    img = np.zeros(rec.shape)
    img.ravel()[rec.valid.ravel()] = r[sl]
    return img, rec.valid


def _record_warnings(warnings, diagram, spec, active, fwd, theta, J, r, res, structure,
                     scene):
    span = float(diagram.t[-1] - diagram.t[0])
    if "geometry.surface_thickness" in spec.names and span < SHORT_RECORD_H \
            and len(fwd.records) == 1:
        warnings.append(f"the record ({span:.2g} h) is short for a free "
                        f"geometry.surface_thickness: it shows mainly once tracer has gone "
                        f"round through the bulk (study: sd 1.6 mm from 15 min, 0.06 mm from "
                        f"2 h); fix it, add a cross_section, or use a longer record")
    res.settings["candidates"] = chi2_warnings(warnings, fwd, spec, theta, J, r,
                                               res.chi2_dof, scene, structure)
    hit = [nm for nm, a in zip(fwd.names, active[:fwd.n_phys]) if a != 0]
    if hit:
        warnings.append(f"the fit stopped on a bound of {', '.join(hit)}: widen the bounds "
                        "or fix the parameter")


def _finite(v):
    return float(v) if np.isfinite(v) else None
