"""The warnings of a fit that point at a cause.

* A short record with the thickness free.
* chi^2/dof above 1 + 5 sqrt(2/N): which model parameter, freed, would explain the excess
  (one extra coarse solve per candidate of :data:`CANDIDATES`); when none explains at
  least half of it, the noise model or the photometry is the likely culprit, and the
  residual's structure is shown: its trend along x (a flat field), the scatter of its row
  means (flicker), and its lag-1 autocorrelation along t and x (correlated pixels).
* Bounds hit, no convergence.
"""

from __future__ import annotations

import numpy as np

from ..model import paths

__all__ = ["CANDIDATES", "SHORT_RECORD_H", "chi2_warnings", "residual_structure",
           "conditioning", "EXPLAINS"]

#: Parameters the chi^2 warning considers freeing (the study's model errors).
CANDIDATES = ("diffusion.inner_axial", "diffusion.inner_radial", "diffusion.surface_radial",
              "initial.width")

#: A record shorter than this (h) hardly constrains the layer thickness (study: sd(h)
#: 1.6 mm from 15 min, 0.22 mm from 1 h, 0.06 mm from 2 h).
SHORT_RECORD_H = 2.0

#: A candidate is offered as the remedy when it explains at least this share of the excess
#: chi^2, and mentioned at all only above :data:`MENTION`.
EXPLAINS, MENTION = 0.5, 0.01


def residual_structure(res: np.ndarray, valid: np.ndarray) -> dict:
    """Structure of a residual image in noise units (n_t, n_x).

    Returns
    -------
    dict
        ``column_trend``: the change of the column means across the image (noise units,
        from a straight-line fit) and ``column_trend_z`` its ratio to its own sd;
        ``row_flicker``: var(row means) / the white-noise expectation (1: none);
        ``rho_t``, ``rho_x``: lag-1 autocorrelation along t and x.
    """
    r = np.where(valid, res, np.nan)
    n_t, n_x = r.shape
    col = np.nanmean(r, axis=0)
    row = np.nanmean(r, axis=1)
    var = float(np.nanvar(r))
    xi = np.linspace(-1, 1, n_x)
    ok = np.isfinite(col)
    slope = float(np.polyfit(xi[ok], col[ok], 1)[0]) if ok.sum() > 2 else 0.0
    se_slope = np.sqrt(var / n_t / max(float(np.sum(xi[ok] ** 2)), 1e-300))
    flicker = float(np.nanvar(row) / (var / n_x)) if var > 0 else 1.0

    def lag1(a, b):
        m = np.isfinite(a) & np.isfinite(b)
        return float(np.sum(a[m] * b[m]) / np.sqrt(np.sum(a[m] ** 2) * np.sum(b[m] ** 2))) \
            if m.sum() > 2 else 0.0

    return {"column_trend": 2 * slope, "column_trend_z": slope / se_slope if se_slope else 0.0,
            "row_flicker": flicker, "rho_t": lag1(r[1:], r[:-1]), "rho_x": lag1(r[:, 1:],
                                                                              r[:, :-1])}


def chi2_warnings(warnings, fwd, spec, theta, J, r, chi2_dof, scene, structure) -> dict:
    """Append the chi^2 warning (if chi^2/dof is high); returns the candidates' drops."""
    n = r.size
    limit = 1 + 5 * np.sqrt(2.0 / n)
    if chi2_dof <= limit:
        return {}
    chi2 = float(r @ r)
    excess = chi2 - (n - J.shape[1])
    drops = _candidate_drops(fwd, spec, theta, J, r, scene)
    head = (f"chi2/dof = {chi2_dof:.4f} is above 1 + 5 sqrt(2/N) = {limit:.4f} "
            f"(excess chi2 {excess:.0f})")
    best = max(drops, key=drops.get) if drops else None
    if best is not None and drops[best] >= EXPLAINS * excess:
        others = ", ".join(f"{k} {v:.0f}" for k, v in drops.items()
                           if k != best and v >= MENTION * excess)
        warnings.append(f"{head}: the model misses something the data show (a chi2/dof of "
                        f"1.04 hid a 25 % error in D when bulk diffusion was missing); "
                        f"freeing {best} would lower chi2 by about {drops[best]:.0f}"
                        + (f" ({others})" if others else ""))
        return drops
    s = structure
    named = ", ".join(f"{k} {v:.0f}" for k, v in drops.items() if v >= MENTION * excess)
    hints = []
    if abs(s["column_trend_z"]) > 3:
        hints.append("illumination='linear' or 'quadratic' for the column trend")
    if s["row_flicker"] > 3:
        hints.append("a flickering exposure (row means scatter)")
    if max(s["rho_t"], s["rho_x"]) > 0.1:
        hints.append("correlated pixels, which also bias the noise estimate from the data: "
                     "pass sigma= measured elsewhere, or bin to the native lattice")
    warnings.append(
        f"{head}: no model parameter explains most of it"
        + (f" (best: {named})" if named else " (each candidate under 1 %)")
        + ": the noise model or the photometry is likely wrong. Residual structure: column "
        f"trend {s['column_trend']:+.3g} noise sd across x ({s['column_trend_z']:+.1f} sd), "
        f"row means scattered {s['row_flicker']:.3g}x as much as white noise would, lag-1 "
        f"autocorrelation {s['rho_t']:.2f} along t and {s['rho_x']:.2f} along x"
        + (f"; suspect {'; '.join(hints)}" if hints else ""))
    return drops


def _candidate_drops(fwd, spec, theta, J, r, scene) -> dict:
    """chi^2 drop of freeing each candidate: its column, orthogonal to the free ones,
    against the residual (one coarse solve each)."""
    cands = [c for c in CANDIDATES if c not in spec.names and c not in spec.tie
             and paths._is_numeric(paths.get(scene, c))]
    if not cands:
        return {}
    _, _, s0, coefs = fwd.at(theta)
    g = np.concatenate([rec.gain_at_pixels(c) for rec, c in zip(fwd.records, coefs)])
    Q, _ = np.linalg.qr(J)
    sc = spec.apply(fwd.scene, theta[:fwd.n_scene])
    steps = [0.1 if c.startswith("diffusion") else 0.05 for c in cands]
    tasks = [(sc.replace(**{c: float(paths.get(sc, c)) + h}), fwd.grid, fwd.solver,
              fwd.symmetry) for c, h in zip(cands, steps)]
    outs = fwd.solve_batch(tasks, "diagnose")
    drops = {}
    for c, h, out in zip(cands, steps, outs):
        col = g * fwd.w * (fwd.seen(out, theta[:fwd.n_phys]) - s0) / h
        col -= Q @ (Q.T @ col)
        nn = float(col @ col)
        drops[c] = float(col @ r) ** 2 / nn if nn > 0 else 0.0
    return drops


def conditioning(J, names):
    """Singular values of J with unit-norm columns (largest 1) and the direction in the
    parameters (unit vector, by name) that the data constrain least (study: D against
    offset and gain)."""
    norms = np.sqrt(np.einsum("ij,ij->j", J, J))
    norms[norms == 0] = 1.0
    C = (J.T @ J) / np.outer(norms, norms)
    w, V = np.linalg.eigh(C)
    sv = np.sqrt(np.clip(w[::-1], 0, None))
    v = V[:, 0] * np.sign(V[np.argmax(np.abs(V[:, 0])), 0])
    return (sv / sv[0]).tolist(), dict(zip(names, map(float, v)))
