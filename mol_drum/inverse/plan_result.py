"""The value of a planned experiment (:func:`mol_drum.inverse.planning.plan`): the predicted
error bars from the Fisher information, with the nuisance parameters eliminated by the Schur
complement, and the table and figure of alternatives (:meth:`Plan.compare`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_number
from ..model import paths
from .forward import camera_parameters

__all__ = ["Plan", "PlanComparison", "marginal_covariance", "LINEAR_LIMIT"]

#: A predicted sd above this share of its parameter's value is warned about: the Fisher
#: prediction is the fit's linearisation at the planned point, and at 0.5 h of the test
#: scene (thickness 3.9 +- 1.7 mm predicted, 44 %) the fit ended at 8.6 +- 4.0 mm
#: (tests/inverse/test_plan.py); at 1 h (14 %) the two agreed to 5 %.
LINEAR_LIMIT = 0.25


def _assemble(blocks, p: int) -> np.ndarray:
    """The whole F of the records' blocks: each (p + k_i) square, sharing the first p
    (physical) parameters, their own k_i nuisance parameters on the diagonal after."""
    sizes = [b.shape[0] - p for b in blocks]
    F = np.zeros((p + sum(sizes),) * 2)
    at = p
    for b, k in zip(blocks, sizes):
        idx = np.r_[np.arange(p), np.arange(at, at + k)]
        F[np.ix_(idx, idx)] += b
        at += k
    return F


def marginal_covariance(F: np.ndarray, p: int) -> np.ndarray:
    """Covariance of the first ``p`` parameters of the Fisher information ``F`` with the
    others nuisance: the inverse of the Schur complement F_tt - F_ta F_aa^-1 F_at (columns
    scaled to unit diagonal first; a parameter without information gets an infinite sd)."""
    d = np.sqrt(np.clip(np.diag(F), 0, None))
    scale = np.where(d > 0, d, 1.0)
    Fn = F / np.outer(scale, scale)
    S = Fn[:p, :p]
    if F.shape[0] > p:
        S = S - Fn[:p, p:] @ np.linalg.solve(Fn[p:, p:], Fn[p:, :p])
    cov = np.linalg.pinv(0.5 * (S + S.T), hermitian=True) / np.outer(scale[:p], scale[:p])
    blind = d[:p] == 0
    cov[blind, :] = cov[:, blind] = np.nan
    cov[blind, blind] = np.inf
    return cov


@dataclass(frozen=True, eq=False)
class Plan:
    """The predicted error bars of a planned experiment (:func:`plan`).

    Attributes
    ----------
    experiment : ~mol_drum.inverse.planning.Experiment
        What was planned (the scene, camera, noise, grid).
    duration : float
        Length of the record (h).
    names : tuple of str
        The free parameters.
    values : dict
        Their planned values (the scene's).
    stderr : dict
        Predicted sd per parameter (its unit).
    correlation : dict of dict
        Predicted correlations.
    fisher : ndarray
        F of the physical parameters after the nuisance parameters' Schur complement (the
        inverse of the covariance).
    nuisance : tuple of str
        The eliminated offset and gain terms.
    pixels : (int, int)
        Pixels of the diagram and of the section (0 without).
    warnings : tuple of str
        Parameters whose predicted sd exceeds :data:`LINEAR_LIMIT` of their value (the
        prediction, linear, is then poor: the fit may end far away, with other error bars).
    """

    experiment: object
    duration: float
    names: tuple
    values: dict
    stderr: dict
    correlation: dict
    fisher: np.ndarray
    nuisance: tuple
    pixels: tuple
    warnings: tuple = ()

    @classmethod
    def _of(cls, exp, duration, blocks, names, pixels) -> "Plan":
        p = len(names)
        cov = marginal_covariance(_assemble(blocks, p), p)
        se = np.sqrt(np.diag(cov))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se, se)
        cams = camera_parameters()
        values = {n: float(exp.blur_mm if n == "photometry.blur_mm" else
                           exp.section("blur_mm") if n in cams else paths.get(exp.scene, n))
                  for n in names}
        loose = [f"the predicted sd of {n} is {s / abs(values[n]):.0%} of its value: the "
                 "linear prediction is poor there (the fit may end far from the planned "
                 "value, with other error bars); plan a longer record or a section"
                 for n, s in zip(names, se) if values[n] and s > LINEAR_LIMIT * abs(values[n])]
        return cls(exp, float(duration), tuple(names), values,
                   dict(zip(names, map(float, se))),
                   {a: {b: float(corr[i, j]) for j, b in enumerate(names)}
                    for i, a in enumerate(names)},
                   np.linalg.pinv(cov) if np.all(np.isfinite(cov)) else np.full_like(cov, np.nan),
                   tuple(exp.nuisance_names(pixels[1] > 0)), tuple(pixels), tuple(loose))

    def summary(self) -> str:
        """The plan as text: the experiment, then value +- predicted sd per parameter."""
        e = self.experiment
        units = "phi" if e.gain is None else f"intensity, gain {e.gain:g}, offset/gain fitted"
        head = (f"plan: {self.duration:g} h, a row every {e.every_h * 3600:.3g} s, "
                f"{self.pixels[0]} pixels of {e.pixel_mm:g} mm, noise {e.noise:g} ({units}), "
                f"blur {e.blur_mm:g} mm")
        if self.pixels[1]:
            at = self.duration if e.cross_section_at == "end" else e.cross_section_at
            head += f"; section at {at:g} h, {self.pixels[1]} pixels"
        lines = [head, "  predicted sd (white pixels, no grid term):"]
        for n in self.names:
            v, s = self.values[n], self.stderr[n]
            rel = f" ({100 * s / abs(v):.2g} %)" if v else ""
            lines.append(f"  {n:30s} {v:10.5g} +- {s:.3g}{rel}")
        pairs = [(a, b, self.correlation[a][b]) for i, a in enumerate(self.names)
                 for b in self.names[i + 1:] if abs(self.correlation[a][b]) > 0.5]
        for a, b, c in sorted(pairs, key=lambda q: -abs(q[2]))[:5]:
            lines.append(f"  correlation {a} / {b}: {c:+.2f}")
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def vs_duration(self, durations) -> "PlanComparison":
        """Predicted sd of this experiment at each of ``durations`` (h): one solve."""
        return self.compare([{}], durations=durations)

    def compare(self, variants, durations=None) -> "PlanComparison":
        """Alternatives to this plan, tabulated.

        Parameters
        ----------
        variants : sequence of dict, or dict label -> dict
            Changes to this experiment: keys of :data:`EXPERIMENT_KEYS` (``every_h``,
            ``cross_section_at``, ``noise``, ...) or dotted scene paths (``"duration"``,
            ``"initial.count"``, ``"initial.width"``, ``"initial.centres"``); ``{}`` is this
            plan. A ``"label"`` key names a variant (default: its changes).
        durations : sequence of float, optional
            Durations (h) at which each variant is also planned (one solve per variant),
            for :meth:`PlanComparison.figure` and :meth:`PlanComparison.required`.

        Returns
        -------
        PlanComparison
        """
        if isinstance(variants, dict):
            variants = [{**v, "label": k} for k, v in variants.items()]
        labels, curves = [], []
        for v in variants:
            if not isinstance(v, dict):
                raise ValueError(f"variants must be dicts of changes, got {type(v).__name__}")
            exp = self.experiment.changed(v)
            own = exp.scene.duration
            ds = sorted({own, *([] if durations is None else
                                [float(d) for d in np.atleast_1d(durations)])})
            plans = exp.plans(ds)
            labels.append(str(v.get("label", ", ".join(f"{k}={_text(w)}" for k, w in v.items())
                                     or "this plan")))
            curves.append((plans[ds.index(own)], tuple(plans)))
        return PlanComparison(tuple(labels), tuple(c[0] for c in curves),
                              tuple(c[1] for c in curves))


@dataclass(frozen=True, eq=False)
class PlanComparison:
    """Plans of alternative experiments (:meth:`Plan.compare`).

    Attributes
    ----------
    labels : tuple of str
    plans : tuple of Plan
        Each variant at its own duration.
    curves : tuple of tuple of Plan
        Each variant at every duration asked (and its own), by duration.
    """

    labels: tuple
    plans: tuple
    curves: tuple

    def summary(self) -> str:
        """A table of predicted sd: one row per parameter, one column per variant (at its
        own duration), or per duration for a single variant's curve
        (:meth:`Plan.vs_duration`)."""
        names = self.plans[0].names
        if len(self.plans) == 1 and len(self.curves[0]) > 1:
            cols = [(f"{p.duration:g} h", p) for p in self.curves[0]]
        else:
            cols = list(zip(self.labels, self.plans))
        width = max(10, *(len(h) for h, _ in cols)) + 2
        lines = [f"{'predicted sd':30s}" + "".join(f"{h:>{width}s}" for h, _ in cols)]
        if len(cols) == len(self.plans) and len(self.plans) > 1:
            lines.append(f"{'duration (h)':30s}" + "".join(f"{p.duration:>{width}.4g}"
                                                           for _, p in cols))
        for n in names:
            lines.append(f"{n:30s}" + "".join(f"{p.stderr.get(n, np.nan):>{width}.3g}"
                                              for _, p in cols))
        return "\n".join(lines)

    def sd(self, name: str, variant: int = 0):
        """(durations, predicted sd of ``name``) of a variant's curve."""
        curve = self.curves[variant]
        return (np.array([p.duration for p in curve]),
                np.array([p.stderr[name] for p in curve]))

    def required(self, name: str, sd: float, variant: int = 0) -> float | None:
        """The shortest duration (h) at which the predicted sd of ``name`` reaches ``sd``,
        interpolated in log sd between the curve's durations; None if it does not within
        them (the sd need not fall monotonically: the first crossing counts)."""
        sd = require_number("sd", sd, 0.0, lo_open=True)
        t, s = self.sd(name, variant)
        ok = np.nonzero(s <= sd)[0]
        if not ok.size:
            return None
        k = int(ok[0])
        if k == 0:
            return float(t[0])
        a, b = np.log(s[k - 1]), np.log(s[k])
        return float(t[k - 1] + (t[k] - t[k - 1]) * (a - np.log(sd)) / (a - b))

    def figure(self, names=None, target: dict | None = None):
        """matplotlib Figure: the predicted sd of each of ``names`` (default every
        parameter) against the duration, one line per variant, log scale; ``target``
        {name: sd} draws wanted precisions."""
        from matplotlib.figure import Figure

        from ..io.figures import WIDTH_IN

        names = list(self.plans[0].names if names is None else names)
        cols = min(3, len(names))
        rows = -(-len(names) // cols)
        fig = Figure(figsize=(WIDTH_IN, 2.3 * rows + 0.4), layout="constrained")
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
        for ax, n in zip(axes, names):
            for k, lab in enumerate(self.labels):
                t, s = self.sd(n, k)
                ax.plot(t, s, "o-" if t.size > 1 else "o", ms=3, label=lab)
            if target and n in target:
                ax.axhline(target[n], color="0.4", ls="--", lw=1)
            ax.set_yscale("log")
            ax.set_title(_title(n), fontsize=8)
            ax.set_xlabel("duration (h)")
        axes[0].set_ylabel("predicted sd")
        for ax in axes[len(names):]:
            ax.set_visible(False)
        if len(self.labels) > 1:
            fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center",
                       ncols=min(3, len(self.labels)), fontsize=7)
        return fig


def _title(name: str) -> str:
    """A panel's title: the path's last part and its unit (``surface_thickness (mm)``)."""
    from ..model.meta import param_info

    try:
        unit = param_info(name).unit
    except (KeyError, ValueError):
        unit = "mm" if name.endswith("blur_mm") else ""
    last = name.split(".", 1)[-1]
    return f"{last} ({unit})" if unit else last


def _text(value) -> str:
    """A variant's value for its label: numbers to 4 significant digits."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_text(v) for v in value) + ")"
    return str(value)
