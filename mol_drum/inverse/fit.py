"""Least-squares fit of the drum model to a spatio-temporal diagram, with uncertainties.

The fit minimises sum((offset + gain * seen(theta) - data) / sigma)^2 over the valid pixels
with scipy's trust-region reflective ``least_squares`` (``x_scale="jac"``), seen(theta) being
the model's surface phi through the camera (:mod:`.photometry`). Its Jacobian is computed
here: forward differences with absolute steps per parameter (:mod:`.parameters`), the
base solve reused, offset and gain columns analytic, the solves mapped over ``executor``.

Measured fit-grade defaults (the feasibility study, ``studies/inverse-fit.md``): the fit
runs on 172 x (6 + 4) cells with the linear ``kappa`` scheme (smooth in theta, little
numerical diffusion on a coarse grid), then the optimum is checked on 345 x (16 + 12)
``vanleer``, where up to ``polish_steps`` Gauss-Newton steps reusing the coarse Jacobian,
theta <- theta - J_c^+ r_fine(theta), are kept while the fine-grid cost drops. That removes
the coarse grid's bias (up to 2.3 sd on the coarse grid, <= 1.5 sd after one step).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from .._checks import require_choice, require_number
from ..analysis.diagram import Diagram
from ..analysis.diffusivity import paper_estimates
from ..model import paths
from ..model.params import Pulses
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..numerics.schemes import SCHEMES
from .forward import Forward, map_solves
from .parameters import ParameterSpec
from .photometry import Photometry
from .result import FitResult

__all__ = ["fit", "DEFAULT_FREE", "DEFAULT_TIE", "FIT_GRID", "FIT_SCHEME", "POLISH_GRID",
           "POLISH_SCHEME", "CANDIDATES"]

DEFAULT_FREE = ("diffusion.surface_axial", "flow.A", "flow.B", "geometry.surface_thickness")
DEFAULT_TIE = {"diffusion.surface_radial": "diffusion.surface_axial"}
FIT_GRID, FIT_SCHEME = Grid(172, 6, 4), "kappa"
POLISH_GRID, POLISH_SCHEME = Grid(345, 16, 12), "vanleer"

#: Parameters the chi^2 warning considers freeing (the study's model errors).
CANDIDATES = ("diffusion.inner_axial", "diffusion.inner_radial", "diffusion.surface_radial",
              "initial.width")

#: A record shorter than this (h) hardly constrains the layer thickness (study: sd(h)
#: 1.6 mm from 15 min, 0.22 mm from 1 h, 0.06 mm from 2 h).
SHORT_RECORD_H = 2.0

#: Stopping tolerances of least_squares: a relative cost change of 1e-6 is about 0.1 of a
#: chi^2 unit for a 5 h diagram (a one-sd parameter change moves chi^2 by 1), and a relative
#: step of 1e-6 is far below any parameter's sd; tighter only burns solves on the
#: finite-difference noise of the adaptive integrator (measured: 10 rejected steps).
FTOL = XTOL = 1e-6

#: Rows per velocity sample of the paper-style start: 12 min. With 5 % noise a centre
#: scatters by ~0.4 mm per row, and 6-min samples gave A_4 = 4.0 +- 1.5 for a true 1.5,
#: 12-min ones 1.1 +- 0.7 (the pulse paths are smooth on that scale).
START_WINDOW_ROWS = 25

#: A polish step is taken only when Gauss-Newton predicts a cost drop above this (half a
#: chi^2 unit less is not worth a fine solve).
MIN_POLISH_GAIN = 0.25

_DEFAULT_TIE = object()


def fit(diagram: Diagram, scene: Scene | None = None, *, free=DEFAULT_FREE, tie=_DEFAULT_TIE,
        bounds=None, steps=None, photometry: Photometry = Photometry(), start="paper",
        grid: Grid | None = None, scheme: str | None = None, rtol: float = 1e-3,
        polish: Grid | None = POLISH_GRID, polish_scheme: str = POLISH_SCHEME,
        polish_steps: int = 2, executor=None, max_nfev: int = 30,
        progress=None) -> FitResult:
    """Fit the model's free parameters to ``diagram``.

    Parameters
    ----------
    diagram : Diagram
        phi or intensity, tracer bright; ``sigma`` (else estimated: Diagram.noise_sigma)
        weighs the pixels and sets chi^2.
    scene : Scene, optional
        Everything not free (default: the paper scene with the pulse centres of the first
        row, from :func:`~mol_drum.analysis.pulses.track_pulses`).
    free : sequence of str
        Dotted paths (``"flow.A"``: all its entries); any numeric scene parameter.
    tie : dict target -> source
        Kept equal (default D_r^s = D_x^s, dropped when D_r^s itself is freed).
    bounds, steps : dict path -> (low, high) / absolute step, optional
        Override the physical bounds and finite-difference steps.
    photometry : Photometry
        Blur (mm) and how offset/gain are found (default fitted).
    start : "paper", "scene", Scene or dict
        Start values: the paper-style estimates of the diagram (D and Eq. (3) for the free
        D, A, B; the scene's values otherwise), the scene's values, another scene, or a dict
        path -> value over the scene.
    grid, scheme, rtol
        The fit's solves (default 172 x (6 + 4), kappa, 1e-3).
    polish, polish_scheme, polish_steps
        The finer-grid check and polish (default 345 x (16 + 12), vanleer, 2 steps);
        ``polish=None`` skips it (a warning says so).
    executor : concurrent.futures.Executor, optional
        Runs the Jacobian's solves (threads do not help: CVODE holds the GIL).
    max_nfev : int
        Residual evaluations of the optimiser.
    progress : callable(n_solves, cost, stage), optional

    Returns
    -------
    FitResult
    """
    t_start, cpu_start = time.perf_counter(), time.process_time()
    grid, scheme = grid or FIT_GRID, scheme or FIT_SCHEME
    _check_options(diagram, photometry, scheme, polish_scheme, polish, max_nfev, free=free,
                   steps=steps, rtol=rtol, polish_steps=polish_steps, executor=executor,
                   progress=progress)
    warnings: list[str] = []
    scene = _default_scene(diagram) if scene is None else scene
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    scene = _explicit_centres(scene, free)
    if tie is _DEFAULT_TIE:
        named = set(free if not isinstance(free, str) else (free,))
        tie = {t: s for t, s in DEFAULT_TIE.items() if t not in named}
    spec = ParameterSpec.build(scene, free, tie, bounds, steps)
    scene = _start_scene(diagram, scene, spec, start, warnings)
    theta0 = spec.values(scene)
    sigma = diagram.sigma if diagram.sigma is not None else diagram.noise_sigma()
    if not np.all(np.asarray(sigma) > 0):
        raise ValueError("the diagram's noise level is 0 (noise-free data): pass sigma= to "
                         "the Diagram")
    fwd = Forward(diagram, scene, spec, photometry, grid, scheme, rtol, executor, sigma,
                  progress)
    x0, lo, hi = theta0, spec.lower, spec.upper
    if photometry.affine == "fit":
        o0, g0 = _affine_start(fwd, theta0, photometry)
        x0, lo, hi = np.r_[theta0, o0, g0], np.r_[lo, -np.inf, -np.inf], np.r_[hi, np.inf,
                                                                                 np.inf]
    sol = least_squares(fwd.residual, x0, jac=fwd.jacobian, bounds=(lo, hi), method="trf",
                        x_scale="jac", max_nfev=max_nfev, ftol=FTOL, xtol=XTOL)
    names = list(spec.names) + (["photometry.offset", "photometry.gain"]
                                if photometry.affine != "fixed" else [])
    settings = {"free": list(spec.names), "tie": spec.tie,
                "bounds": {nm: [_finite(a), _finite(b)] for nm, a, b in
                           zip(spec.names, spec.lower, spec.upper)},
                "photometry": photometry.to_dict(), "grid": grid.to_dict(),
                "scheme": scheme, "rtol": rtol,
                "polish": polish.to_dict() if polish else None,
                "polish_scheme": polish_scheme if polish else None,
                "start": dict(zip(spec.names, map(float, theta0))),
                "coarse": dict(zip(names if photometry.affine == "fit" else spec.names,
                                   map(float, sol.x))),
                "nfev": int(sol.nfev), "njev": int(sol.njev or 0)}
    J = fwd.full_jacobian(sol.x)
    r_fit = fwd.residual(sol.x)
    check, theta, r_final, s_final = _polish(fwd, sol.x, J, r_fit, polish, polish_scheme,
                                             polish_steps, lo, hi)
    if polish is None:
        warnings.append("no finer-grid check (polish=None): the coarse grid's bias is unknown")
    settings["check"] = check
    res = _build_result(fwd, diagram, names, theta, J, r_final, s_final, sigma, settings)
    # the diagnosis reuses the coarse optimum's Jacobian: one extra solve per candidate
    _warn(warnings, fwd, diagram, spec, sol, sol.x, J, r_fit, res.chi2_dof, r_final.size,
          scene)
    res.warnings = warnings
    res.converged, res.message = bool(sol.status > 0), str(sol.message)
    res.wall_s = time.perf_counter() - t_start
    res.timings = dict(fwd.timings, polish_s=check.pop("polish_s", 0.0) if check else 0.0)
    res.timings["other_s"] = res.wall_s - res.timings["residual_s"] - res.timings["jacobian_s"]
    res.timings["cpu_s"] = time.process_time() - cpu_start        # this process only
    res.n_solves = fwd.n_solves
    return res


def _check_options(diagram, photometry, scheme, polish_scheme, polish, max_nfev, *,
                   free=(), steps=None, rtol=1e-3, polish_steps=2, executor=None,
                   progress=None):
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
    if not (progress is None or callable(progress)
            or callable(getattr(progress, "update", None))):
        raise ValueError(f"progress must be None, a callable or have a callable update, "
                         f"got {type(progress).__name__}")
    for path in (free,) if isinstance(free, str) else (free or ()):
        if isinstance(path, str) and (path.split(".")[0] == "observe"
                                      or path in ("duration", "initial.count")):
            raise ValueError(f"free = {path!r} is not a physical parameter of the drum: a fit "
                             "frees geometry, flow, diffusion or the initial pulses' "
                             "positions and widths, not what is observed or for how long")


def _build_result(fwd, diagram, names, theta, J, r, s, sigma, settings) -> FitResult:
    """Values, covariance (scaled by chi^2/dof), model and residual diagrams at ``theta``."""
    o, g = fwd.affine(theta, s)
    full = np.r_[theta[:fwd.n_phys], o, g] if fwd.photometry.affine != "fixed" else theta
    chi2_dof = float(r @ r) / max(r.size - len(names), 1)
    cov = np.linalg.pinv(J.T @ J) * chi2_dof
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    sv, weakest = _conditioning(J, names)
    settings.update(singular_values=sv, weakest_direction=weakest)
    model_vals = np.zeros(diagram.shape)
    model_vals.ravel()[fwd.valid] = o + g * s
    model = diagram.with_values(model_vals)
    residual = diagram.with_values(np.where(diagram.valid, diagram.values - model_vals,
                                            np.nan))
    fitted = fwd.spec.apply(fwd.scene, theta[:fwd.n_phys])
    fitted = fitted.replace(observe=fwd.user_observe)
    table = lambda M: {a: {b: float(M[i, j]) for j, b in enumerate(names)}  # noqa: E731
                       for i, a in enumerate(names)}
    return FitResult(
        scene=fitted, values=dict(zip(names, map(float, full))),
        stderr=dict(zip(names, map(float, se))), covariance=table(cov),
        correlation=table(corr), chi2_dof=chi2_dof, noise_sigma=float(np.mean(sigma)),
        data=diagram, model=model, residuals=residual, n_solves=fwd.n_solves, wall_s=0.0,
        settings=settings)


def _default_scene(diagram):
    from ..analysis.pulses import track_pulses

    base = Scene.paper()
    c = track_pulses(diagram.window(t=(diagram.t[0], diagram.t[0])), background=True).centre[0]
    c = c[np.isfinite(c)]
    if c.size == 0:
        raise ValueError("no pulse found in the first row of the diagram: pass scene=")
    return base.replace(initial=Pulses(count=int(c.size), centres=tuple(c)))


def _explicit_centres(scene, free):
    """Pulses(centres=None) spells out its centres when they are to be fitted."""
    names = (free,) if isinstance(free, str) else tuple(free)
    if any(n.startswith("initial.centres") for n in names) \
            and isinstance(scene.initial, Pulses) and scene.initial.centres is None:
        c = scene.initial.centres_mm(scene.geometry.length)
        return scene.replace(**{"initial.centres": tuple(map(float, c))})
    return scene


def _start_scene(diagram, scene, spec, start, warnings):
    if isinstance(start, Scene):
        return scene.replace(**{n: paths.get(start, n) for n in spec.names})
    if isinstance(start, dict):
        for name, value in start.items():
            if not all(np.isfinite(np.atleast_1d(np.asarray(value, dtype=float)))):
                raise ValueError(f"start value of {name!r} = {value!r} is not finite: a free "
                                 "parameter needs a finite start")
        return scene.replace(**start)
    if start == "scene":
        return scene
    if start != "paper":
        raise ValueError(f"start must be 'paper', 'scene', a Scene or a dict, got {start!r}")
    want = {}
    try:
        est = paper_estimates(diagram, n_A=len(scene.flow.A), n_B=len(scene.flow.B),
                              window_rows=START_WINDOW_ROWS)
    except (ValueError, np.linalg.LinAlgError) as exc:
        warnings.append(f"paper-style start failed ({exc}); starting from the scene")
        return scene
    D = est.diffusivity.value
    for n in spec.names:
        part, field, k = paths.split(n)
        if part == "flow" and field in ("A", "B") and k is not None:
            v = getattr(est.velocity, field)[k]
            if np.isfinite(v):
                want[n] = float(v)
        elif n in ("diffusion.surface_axial", "diffusion.surface_radial") and np.isfinite(D) \
                and D > 0:
            want[n] = float(D)
    return scene.replace(**want) if want else scene


def _affine_start(fwd, theta, photometry):
    """Offset and gain by linear least squares at the start (the first solve)."""
    r, s, _, _ = fwd.evaluate(np.r_[theta, photometry.offset, photometry.gain], stage="start")
    fwd._last = None
    X = np.column_stack([fwd.w, fwd.w * s])
    coef, *_ = np.linalg.lstsq(X, fwd.w * fwd.d, rcond=None)
    return float(coef[0]), float(coef[1])


def _polish(fwd, theta, J, r, grid, scheme, steps, lo, hi):
    """Finer-grid check and Gauss-Newton polish with the coarse Jacobian J."""
    if grid is None:
        return None, theta, r, fwd._last[1]
    t0 = time.perf_counter()
    r_f, s_f, _, _ = fwd.evaluate(theta, grid, scheme, stage="check")
    best = (0.5 * float(r_f @ r_f), theta, r_f, s_f)
    check = {"grid": f"{grid.nx}x({grid.n_inner}+{grid.n_surface})", "scheme": scheme,
             "cost_coarse": 0.5 * float(r @ r), "cost_at_fit": best[0], "steps_accepted": 0}
    J_step = fwd.jacobian(theta) if fwd.photometry.affine == "varpro" else J
    for _ in range(steps):
        delta = np.linalg.lstsq(J_step, -best[2], rcond=None)[0]
        if 0.5 * float(np.sum((J_step @ delta) ** 2)) < MIN_POLISH_GAIN:
            break
        trial = np.clip(best[1] + delta, lo, hi)
        r_t, s_t, _, _ = fwd.evaluate(trial, grid, scheme, stage="polish")
        cost = 0.5 * float(r_t @ r_t)
        if not cost < best[0]:
            break
        best = (cost, trial, r_t, s_t)
        check["steps_accepted"] += 1
    check["cost_final"] = best[0]
    check["polish_s"] = time.perf_counter() - t0
    return check, best[1], best[2], best[3]


def _warn(warnings, fwd, diagram, spec, sol, theta, J, r, chi2_dof, n, scene):
    span = float(diagram.t[-1] - diagram.t[0])
    if "geometry.surface_thickness" in spec.names and span < SHORT_RECORD_H:
        warnings.append(f"the record ({span:.2g} h) is short for a free "
                        f"geometry.surface_thickness: it shows mainly once tracer has gone "
                        f"round through the bulk (study: sd 1.6 mm from 15 min, 0.06 mm from "
                        f"2 h); fix it or use a longer record")
    limit = 1 + 5 * np.sqrt(2.0 / n)
    if chi2_dof > limit:
        hint = _best_candidate(fwd, spec, theta, J, r, scene)
        warnings.append(f"chi2/dof = {chi2_dof:.4f} is above 1 + 5 sqrt(2/N) = {limit:.4f}: "
                        f"the model misses something the data show (a chi2/dof of 1.04 hid a "
                        f"25 % error in D when bulk diffusion was missing){hint}")
    hit = [nm for nm, a in zip(spec.names, sol.active_mask[:len(spec.names)]) if a != 0]
    if hit:
        warnings.append(f"the fit stopped on a bound of {', '.join(hit)}: widen the bounds "
                        "or fix the parameter")
    if sol.status == 0:
        warnings.append(f"the optimiser stopped after max_nfev = {sol.nfev} evaluations "
                        "without converging")


def _best_candidate(fwd, spec, theta, J, r, scene):
    """'; freeing X would lower chi2 by ...' for the candidate whose column, orthogonal to
    the free ones, best explains the residual (one coarse solve each)."""
    cands = [c for c in CANDIDATES if c not in spec.names and c not in spec.tie
             and paths._is_numeric(paths.get(scene, c))]
    if not cands:
        return ""
    fwd.seen_columns(theta)                    # puts fwd._last at theta
    _, s0, o, g = fwd._last
    Q, _ = np.linalg.qr(J)
    drops = {}
    sc = fwd.spec.apply(fwd.scene, theta[:fwd.n_phys])
    steps = [0.1 if c.startswith("diffusion") else 0.05 for c in cands]
    tasks = [(sc.replace(**{c: float(paths.get(sc, c)) + h}), fwd.grid, fwd.scheme,
              fwd.rtol, fwd.symmetry) for c, h in zip(cands, steps)]
    outs = map_solves(fwd.executor, tasks)
    fwd._count(len(tasks), "diagnose")
    for c, h, out in zip(cands, steps, outs):
        col = g * fwd.w * (fwd.seen(out) - s0) / h
        col -= Q @ (Q.T @ col)
        nn = float(col @ col)
        drops[c] = float(col @ r) ** 2 / nn if nn > 0 else 0.0
    best = max(drops, key=drops.get)
    return (f"; freeing {best} would lower chi2 by about {drops[best]:.0f} "
            f"(of {float(r @ r):.0f}; " + ", ".join(f"{k} {v:.0f}" for k, v in drops.items())
            + ")")


def _conditioning(J, names):
    """Singular values of J with unit-norm columns (largest 1) and the direction in the
    parameters (unit vector, by name) that the data constrain least (study: D against
    offset and gain)."""
    norms = np.sqrt(np.einsum("ij,ij->j", J, J))
    C = (J.T @ J) / np.outer(norms, norms)
    w, V = np.linalg.eigh(C)
    sv = np.sqrt(np.clip(w[::-1], 0, None))
    v = V[:, 0] * np.sign(V[np.argmax(np.abs(V[:, 0])), 0])
    return (sv / sv[0]).tolist(), dict(zip(names, map(float, v)))


def _finite(v):
    return float(v) if np.isfinite(v) else None
