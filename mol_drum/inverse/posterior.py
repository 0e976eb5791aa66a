"""The posterior of a fit by Markov chain Monte Carlo: :meth:`FitResult.sample
<mol_drum.inverse.result.FitResult.sample>` (emcee, the optional ``[bayes]`` extra; with
``method="importance"``, independent weighted draws instead, :mod:`.importance`, which needs
no emcee).

The likelihood is the fit's own: the residual it minimised, r = w (model(theta) - data) on
every record (:class:`~mol_drum.inverse.forward.Forward` rebuilt from the FitResult as
:func:`mol_drum.inverse.fit` builds it; the row exposure factors, when fitted, solved in
closed form at every draw as in the fit), with one temperature per record,

    log p(theta | data) = -1/2 sum_k chi2_k(theta) / T_k + const,   T_k = s_k^2 kappa,

inside the fit's bounds (flat priors there, ``FitSettings.bounds``; the photometric
coefficients unbounded). s_k^2 is the record's chi^2/dof at the fit (the noise level the fit's
covariance is scaled by) and kappa the *effective-noise* factor of correlated pixels: the
geometric mean over the sampled parameters of the fit's variance inflation
(:mod:`.uncertainty`: sandwich / independent-pixel variance). A Gaussian likelihood with
independent pixels would give s^2 (J^T J)^-1; scaling chi^2 by 1 / kappa widens it as the
fit's sandwich does, exactly when the inflation is the same for every parameter (white noise:
kappa = 1) and on average otherwise; the per-parameter inflations are kept
(``Posterior.inflation``) so the difference can be read. The fit's grid term (|finer-grid
shift| / 3) is not in the posterior: compare its sd with ``error_model.stderr_statistical``.

Where: by default on the fit's grid and Solver (the fit grade, ``grid="fit"``). Its optimum
is the coarse one; the draws are moved by the polish's shift (polished values - coarse
optimum, ``Posterior.shift``), as the fit's own error bars take the coarse Jacobian around
the polished values. ``grid="polish"`` samples on the polish grid, no shift (slower).

The walkers start in a Gaussian ball around the optimum, ``ball`` times the fit's covariance;
each half-ensemble of emcee's stretch move is one call (``vectorize=True``), its scenes
solved in one block-diagonal run (:func:`~mol_drum.run.blocks.solve_many`; measured faster
than one by one, ``validation/benchmark/posterior_cost.py``), split over ``executor``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .._checks import require_choice, require_flag, require_number
from ..batch.executor import map_values
from ..run.blocks import solve_many
from ..run.progress import as_progress
from .posterior_result import QUANTILES, Posterior

__all__ = ["sample", "posterior_of", "Posterior", "QUANTILES", "MIN_TAU_LENGTH", "BALL",
           "METHODS"]

#: A chain shorter than this many autocorrelation times is warned about (emcee's advice).
MIN_TAU_LENGTH = 50
#: Default radius of the walkers' start, in the fit's standard deviations.
BALL = 0.1
GRIDS = ("fit", "polish")
#: The samplers of :func:`sample`.
METHODS = ("emcee", "importance")


def sample(res, n_walkers: int | None = None, n_steps: int = 2000, *, burn: int | None = None,
           executor=None, seed=None, progress=None, grid: str = "fit", ball: float = BALL,
           batch: bool = True, method: str = "emcee", n_draws: int | None = None,
           **importance) -> Posterior:
    """Draws from the posterior of the fit ``res`` (see the module docstring).

    Parameters
    ----------
    res : FitResult
    n_walkers : int, optional
        At least twice the number of parameters (default four times: the half-ensembles
        solved together are then large enough to batch well).
    n_steps : int
        Steps of every walker (default 2000), the first ``burn`` discarded.
    burn : int, optional
        Default ``n_steps // 4``.
    executor : concurrent.futures.Executor, optional
        Each half-ensemble is split into one batch per worker (``_max_workers``, else 2).
    seed : int, optional
        Of the start ball and of emcee's moves (reproducible draws).
    progress : Progress, optional
        ``update(step, n_steps, stage="sample", unit="steps")``.
    grid : {"fit", "polish"}
        The fit's grid and Solver (default) or the polish's.
    ball : float
        Start radius in the fit's sd (default 0.1).
    batch : bool
        Solve each half-ensemble in one :func:`~mol_drum.run.blocks.solve_many` run
        (default), or one scene at a time.
    method : {"emcee", "importance"}
        emcee's ensemble chain (default), or independent draws from the fit's Laplace
        approximation weighted by the posterior
        (:func:`mol_drum.inverse.importance.sample_importance`: ``n_draws`` solves, no
        chain; for a posterior close to Gaussian). With ``"importance"`` the chain's options
        (``n_walkers``, ``n_steps``, ``burn``, ``ball``) are refused.
    n_draws : int, optional
        ``method="importance"``: its main draws (default 4000).
    **importance
        ``method="importance"``: ``n_pilot``, ``dof`` of
        :func:`~mol_drum.inverse.importance.sample_importance`.

    Returns
    -------
    Posterior
    """
    method = require_choice("method", method, METHODS)
    if method == "importance":
        chain_opts = {k: v for k, v in (("n_walkers", n_walkers), ("burn", burn))
                      if v is not None}
        if n_steps != 2000:
            chain_opts["n_steps"] = n_steps
        if ball != BALL:
            chain_opts["ball"] = ball
        if chain_opts:
            raise ValueError(f"{', '.join(chain_opts)}: options of method='emcee's chain; "
                             "method='importance' takes n_draws, n_pilot and dof")
        from .importance import sample_importance

        grid = require_choice("grid", grid, GRIDS)
        _check_grid(res, grid)
        return sample_importance(res, 4000 if n_draws is None else n_draws,
                                 executor=executor, seed=seed, progress=progress, grid=grid,
                                 batch=require_flag("batch", batch), **importance)
    if n_draws is not None or importance:
        raise ValueError(f"{', '.join(['n_draws'] * (n_draws is not None) + list(importance))}"
                         ": options of method='importance', not of method='emcee'")
    try:
        import emcee
    except ImportError:
        raise ImportError("FitResult.sample needs emcee: pip install 'mol_drum[bayes]'") \
            from None
    grid = require_choice("grid", grid, GRIDS)
    _check_grid(res, grid)
    ndim = len(res.values)                  # every value is sampled
    n_walkers = require_number("n_walkers", 4 * ndim if n_walkers is None else n_walkers,
                               2 * ndim, integer=True)
    n_steps = require_number("n_steps", n_steps, 10, integer=True)
    burn = n_steps // 4 if burn is None else require_number("burn", burn, 0, n_steps - 10,
                                                            integer=True)
    ball = require_number("ball", ball, 0, lo_open=True)
    like = _Likelihood(res, grid, executor, require_flag("batch", batch))
    rng = np.random.default_rng(seed)
    p0 = like.start(n_walkers, ball, rng)
    sampler = emcee.EnsembleSampler(n_walkers, ndim, like, vectorize=True)
    sampler.random_state = np.random.RandomState(rng.integers(2**31)).get_state()
    progress = as_progress(progress)
    t0 = time.perf_counter()
    for k, _ in enumerate(sampler.sample(p0, iterations=n_steps), 1):
        progress.update(k, n_steps, stage="sample", unit="steps")
    progress.close()
    return _posterior(res, like, sampler, burn, time.perf_counter() - t0)


def _check_grid(res, grid):
    if grid == "polish" and res.settings.polish is None:
        raise ValueError("grid = 'polish' but the fit had no polish (polish=None): use "
                         "grid='fit'")


def _side_note(like) -> list[str]:
    """The warning of draws whose solve failed (probability 0)."""
    return ([f"{like.n_failed} draws whose solve failed were given probability 0"]
            if like.n_failed else [])


def _posterior(res, like, sampler, burn, wall_s) -> Posterior:
    """The frozen result of a finished run: the kept chain moved by the shift, emcee's
    autocorrelation times and acceptance, the warnings."""
    chain = sampler.get_chain(discard=burn) + like.shift
    lp = sampler.get_log_prob(discard=burn)
    tau = np.asarray(sampler.get_autocorr_time(discard=burn, tol=0), float)
    n_kept, n_walkers = chain.shape[:2]
    acceptance = float(np.mean(sampler.acceptance_fraction))
    notes = []
    worst = float(np.nanmax(tau))
    if not n_kept >= MIN_TAU_LENGTH * worst:
        notes.append(f"the chain ({n_kept} kept steps) is shorter than {MIN_TAU_LENGTH} "
                     f"autocorrelation times ({MIN_TAU_LENGTH} x {worst:.3g} steps): the "
                     "autocorrelation time, the effective draws and the tails are not "
                     "reliable; run more steps")
    if acceptance < 0.1:
        notes.append(f"acceptance fraction {acceptance:.2g} is below 0.1: the walkers "
                     "hardly move (a multimodal or badly scaled posterior)")
    notes += _side_note(like)
    for note in notes:
        warnings.warn(note, RuntimeWarning, stacklevel=3)
    return posterior_of(res, like, chain=chain, log_prob=lp,
                        tau=dict(zip(like.names, tau.tolist())), acceptance=acceptance,
                        n_effective=float(n_kept * n_walkers / worst), burn=int(burn),
                        wall_s=wall_s, notes=notes)


def posterior_of(res, like, *, chain, log_prob, tau, acceptance, n_effective, burn, wall_s,
                 notes, sampler="emcee", weights=None) -> Posterior:
    """The :class:`Posterior` of draws ``chain`` of ``like`` (the fit ``res``'s likelihood)
    with a sampler's own convergence figures."""
    em = res.diagnostics.get("error_model") or {}
    return Posterior(
        names=tuple(like.names), chain=chain, log_prob=log_prob, tau=tau,
        acceptance=acceptance, n_effective=float(n_effective), burn=int(burn),
        temperature=dict(like.temperature), kappa=like.kappa,
        inflation=dict(like.inflation), shift=dict(zip(like.names, like.shift.tolist())),
        method=like.method, n_evaluations=like.n_evals, n_failed=like.n_failed,
        wall_s=float(wall_s), solve_s=float(like.solve_s), batched=like.batch,
        fit_values={n: res.values[n] for n in like.names},
        fit_stderr={n: float(em.get("stderr_statistical", res.stderr).get(n, res.stderr[n]))
                    for n in like.names},
        warnings=tuple(notes), sampler=sampler, weights=weights)


class _Likelihood:
    """The fit's log posterior over all its parameters (physical, then the photometric
    coefficients), vectorised over walkers."""

    def __init__(self, res, grid, executor, batch):
        self.fwd = rebuild_forward(res, grid)
        fwd = self.fwd
        self.names = fwd.full_names()
        self.executor, self.batch = executor, batch
        self.chunks = 1 if executor is None else max(1, int(getattr(executor, "_max_workers",
                                                                    2) or 2))
        bounds = res.settings.bounds
        self.lo = np.array([_side(bounds.get(n), 0, -np.inf) for n in self.names])
        self.hi = np.array([_side(bounds.get(n), 1, np.inf) for n in self.names])
        em = res.diagnostics.get("error_model") or {}
        infl = em.get("variance_inflation") or {}
        self.inflation = {n: float(infl.get(n, 1.0)) for n in self.names}
        vals = np.array(list(self.inflation.values()))
        self.kappa = float(np.exp(np.mean(np.log(np.clip(vals, 1e-12, None)))))
        self.temperature = {rec.prefix: float(res.chi2_dof_records.get(rec.prefix, res.chi2_dof))
                            * self.kappa for rec in fwd.records}
        self.t = np.array([self.temperature[rec.prefix] for rec in fwd.records])
        g, s = fwd.grid, fwd.solver
        self.method = f"{g.nx}x({g.n_inner}+{g.n_surface}) {s.scheme}"
        self.n_evals = self.n_failed = 0
        self.solve_s = 0.0
        values = np.array([res.values[n] for n in self.names])
        self.centre = self._centre(res, values) if grid == "fit" else values
        self.shift = values - self.centre
        self.cov = np.array([[res.covariance[a][b] for b in self.names] for a in self.names])

    def _centre(self, res, values):
        """The optimum on the fit's grid: the coarse physical values, their photometric
        coefficients (the fit's if it kept them, else solved by least squares there)."""
        fwd, coarse = self.fwd, res.diagnostics.get("coarse") or {}
        out = np.array([coarse.get(n, v) for n, v in zip(self.names, values)])
        missing = [n for n in self.names[fwd.n_phys:] if n not in coarse]
        if missing and coarse:
            solved = solve_scenes([fwd.task(out[:fwd.n_phys])[0]], fwd, self.executor, False)
            s = fwd.seen(solved[0], out[:fwd.n_phys])
            k = fwd.n_phys
            for rec, sl in zip(fwd.records, fwd.slices):
                if rec.photometry.affine != "fixed":
                    out[k:k + rec.n_linear] = rec.solve_linear(s[sl])
                    k += rec.n_linear
        return out

    def start(self, n_walkers, ball, rng) -> np.ndarray:
        """Walkers in the ball of ``ball`` fit sd around the centre, inside the bounds."""
        w, V = np.linalg.eigh(0.5 * (self.cov + self.cov.T))
        root = V * np.sqrt(np.clip(w, 0, None))
        sd = np.sqrt(np.clip(np.diag(self.cov), 0, None))
        p = self.centre + ball * rng.standard_normal((n_walkers, len(self.names))) @ root.T
        p += 1e-6 * ball * sd * rng.standard_normal(p.shape)   # a degenerate direction
        span = self.hi - self.lo
        margin = np.where(np.isfinite(span), 1e-9 * span, 0.0)
        return np.clip(p, self.lo + margin, self.hi - margin)

    def __call__(self, thetas) -> np.ndarray:
        thetas = np.atleast_2d(thetas)
        out = np.full(len(thetas), -np.inf)
        inside = np.nonzero(np.all((thetas >= self.lo) & (thetas <= self.hi), axis=1))[0]
        if not inside.size:
            return out
        fwd = self.fwd
        t0 = time.perf_counter()
        scenes, ok = [], []
        for i in inside:
            try:
                scenes.append(fwd.task(thetas[i, :fwd.n_phys])[0])
                ok.append(i)
            except ValueError:          # a tie or a derived field left its valid range
                self.n_failed += 1
        solved = solve_scenes(scenes, fwd, self.executor, self.batch, self.chunks)
        self.solve_s += time.perf_counter() - t0
        self.n_evals += len(scenes)
        for i, sol in zip(ok, solved):
            if sol is None:
                self.n_failed += 1
                continue
            out[i] = -0.5 * float(self.chi2(thetas[i], sol) @ (1.0 / self.t))
        for rec in fwd.records:       # a free blur: one camera per draw, not kept
            if len(rec._cameras) > 64:
                rec._cameras.clear()
        return out

    def chi2(self, theta, solved) -> np.ndarray:
        """chi^2 of each record at the full parameter vector ``theta``."""
        fwd = self.fwd
        s = fwd.seen(solved, theta[:fwd.n_phys])
        coefs, k = [], fwd.n_phys
        for rec, sl in zip(fwd.records, fwd.slices):
            if rec.photometry.affine == "fixed":
                coefs.append(rec.coefficients(None, s[sl]))
            else:
                coefs.append(theta[k:k + rec.n_linear])
                k += rec.n_linear
        r = fwd.w * (fwd.model(s, coefs) - fwd.d)
        # not r @ r: a threaded BLAS dot costs 40x more on a loaded machine (measured)
        return np.array([float(np.sum(np.square(r[sl]))) for sl in fwd.slices])


def _side(pair, k, default) -> float:
    """One side of a bound as FitSettings keeps it (None: unbounded)."""
    return default if pair is None or pair[k] is None else float(pair[k])


def rebuild_forward(res, grid: str = "fit"):
    """The fit's :class:`~mol_drum.inverse.forward.Forward` rebuilt from a FitResult (its
    data, cross-section, scene and settings) as :func:`mol_drum.inverse.fit` builds it,
    on the fit's grid and Solver (``grid="fit"``) or the polish's."""
    from .fitting import _prepare
    from .forward import camera_parameters
    from .settings import FitLimits, Free

    st = res.settings
    cameras = camera_parameters()
    scene_names = [n for n in st.free if n not in cameras]
    bounds = {n: st.bounds[n] for n in scene_names
              if n in st.bounds and None not in st.bounds[n]}
    section = None if res.section_data is None else (res.section_data,
                                                     st.section_photometry)
    g, solver = (st.grid, st.solver) if grid == "fit" else st.fitted_method()
    job = _prepare(res.data, res.scene, Free(st.free, tie=dict(st.tie), bounds=bounds),
                   photometry=st.photometry, start="scene", grid=g, solver=solver,
                   polish=st.polish, section=section,
                   limits=FitLimits(time_budget_s=None, basins=False), executor=None,
                   progress=None, t_start=time.perf_counter())
    return job.fwd


def solve_scenes(scenes, fwd, executor=None, batch=True, chunks=1) -> list:
    """``solve_task``-like outputs (x, diagram, r, snapshot) of ``scenes`` on the forward
    map's grid and Solver: one :func:`~mol_drum.run.blocks.solve_many` run per chunk
    (``batch``), else one solve each; None for a scene whose solve failed."""
    if not scenes:
        return []
    if batch:
        n = min(chunks, len(scenes))
        parts = [list(p) for p in np.array_split(np.arange(len(scenes)), n)]
        tasks = [([scenes[i] for i in p], fwd.grid, fwd.solver, fwd.symmetry) for p in parts]
    else:
        tasks = [([s], fwd.grid, fwd.solver, fwd.symmetry) for s in scenes]
    if executor is None:
        outs = [solve_chunk(t) for t in tasks]
    else:
        outs = map_values(solve_chunk, tasks, executor)
    return [o for part in outs for o in part]


def solve_chunk(task) -> list:
    """``(scenes, grid, Solver, symmetry)`` -> a list of (x, diagram, r, snapshot) or None:
    one block-diagonal run; when it fails, each scene alone (a failing one gives None)."""
    scenes, grid, solver, symmetry = task
    try:
        return [_solved(r) for r in solve_many(scenes, grid, solver=solver, symmetry=symmetry)]
    except Exception:               # noqa: BLE001 - one bad walker must not end the chain
        if len(scenes) == 1:
            return [None]
    return [solve_chunk(([s], grid, solver, symmetry))[0] for s in scenes]


def _solved(result):
    """What :func:`~mol_drum.inverse.forward.solve_task` returns, from a Result."""
    snaps = result.scene.observe.snapshots
    snap = result.snapshots[min(result.snapshots, key=lambda k: abs(k - snaps[0]))] \
        if snaps else None
    return result.x, result.diagram, result.r, snap
