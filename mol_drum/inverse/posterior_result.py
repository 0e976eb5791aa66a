"""The outcome of :func:`mol_drum.inverse.posterior.sample`: the draws, their credible
intervals, the chain's convergence, a summary and a corner-style figure."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Posterior", "QUANTILES"]

#: The credible levels reported (%): the central 68 % and 95 % intervals and the median.
QUANTILES = (2.5, 16.0, 50.0, 84.0, 97.5)


@dataclass(frozen=True)
class Posterior:
    """Draws from a fit's posterior (:meth:`mol_drum.inverse.result.FitResult.sample`).

    Attributes
    ----------
    names : tuple of str
        The parameters, as in ``FitResult.values`` (physical, then photometric).
    chain : ndarray (n_kept, n_walkers, n_params)
        The kept steps of every walker (burn-in discarded), moved by ``shift``.
    log_prob : ndarray (n_kept, n_walkers)
        Their log posterior (up to a constant).
    tau : dict name -> float
        emcee's integrated autocorrelation time per parameter (steps).
    acceptance : float
        Mean acceptance fraction of the walkers (0.2-0.5 is healthy).
    n_effective : float
        Independent draws: n_kept * n_walkers / max(tau).
    burn : int
        Steps discarded at the start.
    temperature : dict record -> float
        T_k of each record (its chi^2 is divided by it): chi^2/dof times ``kappa``.
    kappa : float
        The effective-noise factor of correlated pixels (geometric mean of ``inflation``).
    inflation : dict name -> float
        The fit's variance inflation per parameter (:mod:`mol_drum.inverse.uncertainty`).
    shift : dict name -> float
        Added to every draw: the polish's shift when sampled on the fit's grid, else 0.
    method : str
        Grid and scheme of the solves.
    n_evaluations, n_failed : int
        Log-posterior evaluations with a solve, and those whose solve failed.
    wall_s, solve_s : float
        Wall time of the chain and of its solves (s).
    batched : bool
        Walkers solved in block-diagonal batches (:func:`~mol_drum.run.blocks.solve_many`).
    fit_values, fit_stderr : dict name -> float
        The fit's values and statistical sd (no grid term), for comparison.
    warnings : tuple of str
    widened : dict name -> float
        The sd of the Gaussian added to every draw by :meth:`with_systematics` (empty: the
        draws are the chain's own).
    sampler : str
        ``"emcee"`` (a chain: ``tau`` and ``acceptance`` are emcee's) or ``"importance"``
        (:mod:`mol_drum.inverse.importance`: ``chain`` is (n_draws, 1, n_params) of draws
        resampled by their weights, ``tau`` n_draws / n_effective, ``acceptance`` nan).
    weights : ndarray or None
        ``"importance"``: the normalised weights of the main draws.
    """

    names: tuple
    chain: np.ndarray
    log_prob: np.ndarray
    tau: dict
    acceptance: float
    n_effective: float
    burn: int
    temperature: dict
    kappa: float
    inflation: dict
    shift: dict
    method: str
    n_evaluations: int
    n_failed: int
    wall_s: float
    solve_s: float
    batched: bool
    fit_values: dict = field(default_factory=dict)
    fit_stderr: dict = field(default_factory=dict)
    warnings: tuple = ()
    widened: dict = field(default_factory=dict)
    sampler: str = "emcee"
    weights: np.ndarray | None = None

    def with_systematics(self, systematics, seed=None) -> "Posterior":
        """These draws widened by what the likelihood does not hold: the grid term and the
        systematic spread of :meth:`FitResult.systematics
        <mol_drum.inverse.result.FitResult.systematics>`.

        The chain samples the fit's own likelihood, so its intervals are the *statistical*
        ones (its sd matches the fit's statistical sd where the posterior is Gaussian). The
        systematic variants are other camera models, grids and subsets of the record, not
        other values of this likelihood's parameters: no chain of it can reach them. Each
        draw here gains an independent Gaussian of sd sqrt(total_stderr^2 - fit_stderr^2)
        per parameter (the grid term and the spread, in quadrature as ``total_stderr``
        takes them), so that where the posterior is Gaussian its 68 % interval is the
        total ± (marginals only: the systematic parts of different parameters are taken as
        independent).

        Parameters
        ----------
        systematics : Systematics
            Of the fit this posterior was drawn from (its ``total_stderr``).
        seed : int, optional
            Of the added Gaussian draws.

        Returns
        -------
        Posterior
            With the widened chain and ``widened`` (the added sd per parameter; the
            photometric coefficients, which have no total, are left as they are).

        Raises
        ------
        ValueError
            ``systematics`` has no total for any parameter of this posterior, or it is
            already widened.
        """
        if self.widened:
            raise ValueError("systematics: this posterior is already widened "
                             "(with_systematics was applied to it)")
        total = getattr(systematics, "total_stderr", None) or {}
        add = {}
        for n in self.names:
            t, s = total.get(n, np.nan), self.fit_stderr.get(n, np.nan)
            if np.isfinite(t) and np.isfinite(s):
                add[n] = float(np.sqrt(max(t * t - s * s, 0.0)))
        if not add:
            raise ValueError("systematics holds no total_stderr of this posterior's "
                             f"parameters ({', '.join(self.names)})")
        sd = np.array([add.get(n, 0.0) for n in self.names])
        rng = np.random.default_rng(seed)
        chain = self.chain + rng.standard_normal(self.chain.shape) * sd
        return dataclasses.replace(self, chain=chain, widened=add)

    @property
    def samples(self) -> np.ndarray:
        """All kept draws, (n_kept * n_walkers, n_params), columns in :attr:`names`."""
        return self.chain.reshape(-1, len(self.names))

    def draws(self, name: str) -> np.ndarray:
        """The draws of one parameter; KeyError naming the known ones."""
        if name not in self.names:
            raise KeyError(f"{name!r} is not a parameter of this posterior: {list(self.names)}")
        return self.samples[:, self.names.index(name)]

    @property
    def intervals(self) -> dict:
        """name -> {level: value} at :data:`QUANTILES` (%)."""
        q = np.percentile(self.samples, QUANTILES, axis=0)
        return {n: dict(zip(QUANTILES, map(float, q[:, j]))) for j, n in enumerate(self.names)}

    @property
    def mean(self) -> dict:
        return dict(zip(self.names, map(float, self.samples.mean(axis=0))))

    @property
    def sd(self) -> dict:
        return dict(zip(self.names, map(float, self.samples.std(axis=0, ddof=1))))

    @property
    def seconds_per_evaluation(self) -> float:
        """Wall time per log-posterior evaluation (s)."""
        return self.wall_s / max(self.n_evaluations, 1)

    def summary(self) -> str:
        """A table of medians and credible intervals beside the fit's values ± sd, and the
        chain's convergence."""
        n_kept, n_walkers = self.chain.shape[:2]
        if self.sampler == "importance":
            how = (f"{n_kept} importance draws from the fit's Laplace approximation, "
                   f"{self.n_effective:.0f} effective ({self.n_effective / n_kept:.0%}), "
                   f"largest weight {np.max(self.weights):.2%}")
        else:
            how = (f"{n_walkers} walkers x {n_kept} kept steps (burn {self.burn}), "
                   f"acceptance {self.acceptance:.2f}, max tau {max(self.tau.values()):.3g} "
                   f"steps, {self.n_effective:.0f} effective draws")
        lines = [f"mol_drum posterior: {len(self.names)} parameters, {how}; "
                 f"{self.n_evaluations} evaluations on {self.method} "
                 f"({'batched' if self.batched else 'one by one'}), {self.wall_s:.1f} s "
                 f"({1e3 * self.seconds_per_evaluation:.3g} ms each)",
                 "  likelihood: chi2 / T per record, T = " + ", ".join(
                     f"{k} {v:.3g}" for k, v in self.temperature.items())
                 + f" (chi2/dof x pixel-correlation factor {self.kappa:.3g})"]
        width = max(len(n) for n in self.names)
        lines.append(f"  {'':<{width}}  {'median':>11}  {'68 % interval':>25}  "
                     f"{'95 % interval':>25}  {'fit ± stat sd':>22}  sd ratio   tau")
        iv, sd = self.intervals, self.sd
        for n in self.names:
            q = iv[n]
            fs = self.fit_stderr.get(n, float("nan"))
            ratio = sd[n] / fs if fs > 0 else float("nan")
            lines.append(f"  {n:<{width}}  {q[50.0]:11.5g}  [{q[16.0]:11.5g}, {q[84.0]:11.5g}]"
                         f"  [{q[2.5]:11.5g}, {q[97.5]:11.5g}]  "
                         f"{self.fit_values.get(n, float('nan')):11.5g} ± {fs:<8.3g}  "
                         f"{ratio:8.3f}  {self.tau[n]:5.3g}")
        if any(abs(v) > 0 for v in self.shift.values()):
            lines.append("  draws moved by the polish's shift (sampled on the fit's grid)")
        if self.widened:
            lines.append("  draws widened by the grid term and the systematic spread "
                         "(with_systematics), sd " + ", ".join(
                             f"{n} {v:.3g}" for n, v in self.widened.items()))
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def figure(self, names=None, max_points: int = 2000):
        """matplotlib Figure: a corner plot of ``names`` (default all): histograms on the
        diagonal with the 16/50/84 % lines and the fit's value, pairwise scatter below."""
        from matplotlib.figure import Figure

        names = list(self.names if names is None else names)
        idx = [self.names.index(n) for n in names]
        s = self.samples[:, idx]
        rng = np.random.default_rng(0)
        pts = s[rng.choice(len(s), min(max_points, len(s)), replace=False)]
        k = len(names)
        size = min(1.6 * k + 1.0, 22.0)
        fig = Figure(figsize=(size, size), layout="constrained")
        axes = fig.subplots(k, k, squeeze=False)
        for i in range(k):
            for j in range(k):
                ax = axes[i][j]
                if j > i:
                    ax.set_axis_off()
                    continue
                if i == j:
                    ax.hist(s[:, i], bins=40, color="0.5", histtype="stepfilled")
                    for q in np.percentile(s[:, i], (16, 50, 84)):
                        ax.axvline(q, color="k", lw=0.7, ls="--")
                    ax.axvline(self.fit_values.get(names[i], np.nan), color="C3", lw=0.9)
                    ax.set_yticks([])
                else:
                    ax.plot(pts[:, j], pts[:, i], ",", color="k", alpha=0.4)
                    ax.plot(self.fit_values.get(names[j], np.nan),
                            self.fit_values.get(names[i], np.nan), "+", color="C3")
                ax.tick_params(labelsize=6)
                if i == k - 1:
                    ax.set_xlabel(names[j], fontsize=7)
                else:
                    ax.set_xticklabels([])
                if j == 0 and i > 0:
                    ax.set_ylabel(names[i], fontsize=7)
                elif j > 0:
                    ax.set_yticklabels([])
        how = ("importance sampling" if self.sampler == "importance"
               else f"acceptance {self.acceptance:.2f}")
        fig.suptitle(f"posterior: {self.n_effective:.0f} effective draws, {how} (red: the "
                     "fit)", fontsize=9)
        return fig
