"""The posterior by importance sampling from the fit's Laplace approximation:
:meth:`FitResult.sample(method="importance") <mol_drum.inverse.result.FitResult.sample>`.

The target is the log posterior of :mod:`.posterior` (the fit's residual, its temperatures
and bounds: :class:`~mol_drum.inverse.posterior._Likelihood`). Where the fit's model is
nearly linear over a few sd the posterior is nearly the Gaussian of the fit's optimum, so
independent draws from a slightly wider distribution, each weighted by target / proposal,
need no chain, no burn-in and no autocorrelation time: every draw is one solve, and all
solves are independent, batched (:func:`~mol_drum.run.blocks.solve_many`) and spread over an
executor.

1. **Pilot.** ``n_pilot`` draws from a multivariate Student t (``dof`` degrees of freedom,
   heavier tails than the Gaussian, so that a target wider than the approximation in some
   direction still gets draws there) centred on the optimum with PILOT_SCALE^2 times the
   posterior's Gaussian approximation: the fit's statistical covariance (without the grid
   term, which the likelihood does not hold), each sd moved from the fit's own variance
   inflation to the posterior's single kappa. (The fit's total covariance as the pilot's
   shape kept 3 % of 4,000 draws effective on the 12-parameter recovery fit, whose offset
   and gain carry grid terms of 1.4-2x their statistical sd.)
2. **Proposal.** Their weighted mean and covariance centre and shape the t of the
   ``n_draws`` main draws, widened by PROPOSAL_SCALE (population Monte Carlo's adaptation:
   the proposal follows the posterior, not the fit's sandwich covariance, whose per-parameter
   inflation the posterior's single temperature does not reproduce); the pilot's own t when
   it has fewer than twice the parameters' number of effective draws.
3. **Weights** w_i = p(theta_i | data) / q(theta_i), self-normalised. The effective draws
   are Kish's (sum w)^2 / sum w^2; the Posterior's draws are the main draws resampled by
   their weights (systematic resampling), so its intervals and sd are the weighted ones.

It reports its own convergence: the effective draws, their share of the draws, and the
largest weight's share (a few draws carrying the estimate mean the proposal misses the
posterior: use emcee, ``method="emcee"``). Both are warned about: below
:data:`MIN_EFFICIENCY` of the draws, above :data:`MAX_WEIGHT` times the uniform share.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.special import gammaln

from .._checks import require_number
from ..run.progress import as_progress

__all__ = ["sample_importance", "PILOT_SCALE", "PROPOSAL_SCALE", "DOF", "MIN_EFFICIENCY",
           "MAX_WEIGHT", "BATCH"]

#: The pilot's t scale, in the sd of the posterior's Gaussian approximation.
PILOT_SCALE = 1.1
#: The main proposal's widening of the pilot's weighted covariance.
PROPOSAL_SCALE = 1.1
#: Degrees of freedom of the t proposals (a Gaussian target of 12 parameters keeps 78 % of
#: t_15 draws at scale 1.1 as effective, 59 % of t_7 draws at 1.2).
DOF = 15.0
#: Effective draws below this share of the draws are warned about.
MIN_EFFICIENCY = 0.2
#: One draw carrying more than this many times the uniform share 1 / n_draws is warned
#: about (a proposal that matches: the largest weight was 3x uniform of 6,000 on the
#: recovery fit; one that missed: 100x of 4,000).
MAX_WEIGHT = 20.0
#: Scenes per block-diagonal solve (measured to batch well at the fit grade,
#: ``validation/benchmark/posterior_cost.py``).
BATCH = 16


def sample_importance(res, n_draws: int = 4000, *, n_pilot: int | None = None,
                      executor=None, seed=None, progress=None, grid: str = "fit",
                      batch: bool = True, dof: float = DOF):
    """Draws from the posterior of the fit ``res`` by importance sampling (module docstring).

    Parameters
    ----------
    res : FitResult
    n_draws : int
        Main draws (default 4000), each one solve.
    n_pilot : int, optional
        Pilot draws (default n_draws // 4, at least 40 times the parameters: the proposal's
        covariance is estimated from them).
    executor, seed, progress, grid, batch
        As :func:`mol_drum.inverse.posterior.sample`; ``progress`` is told the draws solved.
    dof : float
        Degrees of freedom of the t proposals (> 2).

    Returns
    -------
    Posterior
        ``sampler="importance"``: ``chain`` (n_draws, 1, n_params) the resampled draws,
        ``n_effective`` Kish's effective draws, ``tau`` n_draws / n_effective for every
        parameter, ``acceptance`` nan, ``weights`` the normalised weights of the main draws.
    """
    from .posterior import _Likelihood, _side_note, posterior_of

    ndim = len(res.values)
    n_draws = require_number("n_draws", n_draws, 4 * ndim, integer=True)
    n_pilot = require_number("n_pilot", max(n_draws // 4, 40 * ndim) if n_pilot is None
                             else n_pilot, 2 * ndim, integer=True)
    dof = require_number("dof", dof, 2, lo_open=True)
    like = _Likelihood(res, grid, executor, batch)
    like.chunks *= 4                # four batches per worker and call: none idles long
    rng = np.random.default_rng(seed)
    report = as_progress(progress)
    total = n_pilot + n_draws
    t0 = time.perf_counter()
    cov = _laplace(res, like)
    pilot, lq = _t_draws(rng, like.centre, PILOT_SCALE ** 2 * cov, dof, n_pilot)
    lp = _log_target(like, pilot, report, 0, total)
    w = _normalised(lp - lq, "pilot")
    if 1.0 / np.sum(w * w) >= 2 * ndim:     # enough effective pilot draws to shape it
        mean = w @ pilot
        dev = pilot - mean
        shape = PROPOSAL_SCALE ** 2 * (dev * w[:, None]).T @ dev
    else:
        mean, shape = like.centre, PILOT_SCALE ** 2 * cov
    draws, lq = _t_draws(rng, mean, shape, dof, n_draws)
    lp = _log_target(like, draws, report, n_pilot, total)
    report.close()
    w = _normalised(lp - lq, "main")
    ess = float(1.0 / np.sum(w * w))
    pick = np.searchsorted(np.cumsum(w), (rng.random() + np.arange(n_draws)) / n_draws)
    pick = np.minimum(pick, n_draws - 1)
    notes = []
    if ess < MIN_EFFICIENCY * n_draws:
        notes.append(f"importance sampling kept {ess:.0f} effective draws of {n_draws} "
                     f"({ess / n_draws:.0%}, below {MIN_EFFICIENCY:.0%}): the posterior is "
                     "far from the fit's Gaussian; sample it with method='emcee'")
    if w.size and w.max() * n_draws > MAX_WEIGHT:
        notes.append(f"one draw carries {w.max():.1%} of the weight ({w.max() * n_draws:.3g}"
                     f" times the uniform share, above {MAX_WEIGHT:g}): the intervals rest "
                     "on a few draws; draw more, or use method='emcee'")
    notes += _side_note(like)
    for note in notes:
        warnings.warn(note, RuntimeWarning, stacklevel=3)
    chain = draws[pick][:, None, :] + like.shift
    tau = float(n_draws / ess) if ess > 0 else float("inf")
    return posterior_of(res, like, chain=chain, log_prob=lp[pick][:, None],
                        tau={n: tau for n in like.names}, acceptance=float("nan"),
                        n_effective=ess, burn=0, wall_s=time.perf_counter() - t0,
                        notes=notes, sampler="importance", weights=w)


def _laplace(res, like):
    """The posterior's Gaussian approximation at the optimum: the fit's statistical
    covariance (its covariance less the grid term, which the likelihood does not hold), each
    parameter's sd moved from the fit's inflation to the posterior's single kappa."""
    em = res.diagnostics.get("error_model") or {}
    grid = np.array([float((em.get("stderr_grid") or {}).get(n, 0.0)) for n in like.names])
    stat = 0.5 * (like.cov + like.cov.T) - np.diag(grid ** 2)
    infl = np.array([like.inflation[n] for n in like.names])
    d = np.sqrt(like.kappa / np.clip(infl, 1e-12, None))
    return stat * np.outer(d, d)


def _t_draws(rng, mean, cov, dof, n):
    """n draws of the multivariate t(mean, cov, dof) and their log density (cov may be
    singular in a direction the fit does not determine: a tiny floor keeps it proper)."""
    p = mean.size
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    vals = np.clip(vals, 1e-12 * max(vals.max(), 1e-300), None)
    z = rng.standard_normal((n, p))
    g = rng.chisquare(dof, n) / dof
    y = (z / np.sqrt(g)[:, None]) * np.sqrt(vals)
    x = mean + y @ vecs.T
    maha = np.sum((y / np.sqrt(vals)) ** 2, axis=1)
    logq = (gammaln((dof + p) / 2) - gammaln(dof / 2) - 0.5 * p * np.log(dof * np.pi)
            - 0.5 * np.sum(np.log(vals)) - 0.5 * (dof + p) * np.log1p(maha / dof))
    return x, logq


def _log_target(like, thetas, report, done, total):
    """The log posterior of ``thetas`` in batches (one progress step each)."""
    out = np.empty(len(thetas))
    step = BATCH * like.chunks
    for k in range(0, len(thetas), step):
        out[k:k + step] = like(thetas[k:k + step])
        report.update(done + min(k + step, len(thetas)), total, stage="sample",
                      unit="draws")
    return out


def _normalised(logw, which):
    """Self-normalised weights of the log weights (0 where the target is 0); a ValueError
    when no ``which`` ("pilot" or "main") draw has a finite posterior."""
    finite = np.isfinite(logw)
    if not finite.any():
        raise ValueError(f"importance sampling: no {which} draw has a finite posterior "
                         "(every draw outside the bounds, or every solve failed)")
    w = np.zeros(logw.size)
    w[finite] = np.exp(logw[finite] - logw[finite].max())
    return w / w.sum()
