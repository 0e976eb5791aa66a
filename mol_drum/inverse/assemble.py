"""From the optimum to the fields of a :class:`~mol_drum.inverse.result.FitResult`: values,
error bars (pixel correlation and grid term, :mod:`.uncertainty`), chi^2 per record, and
the model and residual of each record."""

from __future__ import annotations

import numpy as np

from ..analysis.cross_section import CrossSection
from .diagnose import conditioning
from .uncertainty import correlated_covariance, error_block, grid_systematic

__all__ = ["build_result", "record_blocks", "bound_flags", "grid_term", "CORRELATED_INFLATION",
           "GRID_WARN_SD"]

#: A variance inflation above this (sd x 1.1) is reported as correlated pixels.
CORRELATED_INFLATION = 1.2
#: The grid term or the polish's remaining step above this many sd is warned about.
GRID_WARN_SD = 0.5


def build_result(fwd, theta, r, coefs, J_full, check, diagnostics, warnings,
                 bounds=None, blocks_out=None) -> dict:
    """The fields of a :class:`~mol_drum.inverse.result.FitResult` at ``theta`` with the
    final residual ``r``, linear coefficients ``coefs`` and Jacobian ``J_full``
    (:meth:`Forward.full_jacobian`; all on the polish grid when polished): values, error
    bars, chi^2 per record, the model and residual of each record. Adds the error model to
    ``diagnostics`` (and the check's shifts in sd to ``check``) and what it finds to
    ``warnings``; with ``bounds`` = (low, high, finite-difference steps) of the physical
    parameters, the parameters at a bound (``diagnostics["at_bound"]``,
    :func:`bound_flags`). ``blocks_out``, a list, receives the records' blocks of
    :func:`record_blocks` (a study's covariance takes them)."""
    names = fwd.full_names()
    p = len(names)
    full = np.r_[theta[:fwd.n_phys], np.concatenate(
        [c for rec, c in zip(fwd.records, coefs) if rec.photometry.affine != "fixed"]
        or [np.empty(0)])]
    n = r.size
    p_rows = sum(rec.shape[0] - 1 for rec in fwd.records if rec.flicker)   # row factors
    chi2_dof = float(r @ r) / max(n - p - p_rows, 1)
    per_record, blocks, rhos = record_blocks(fwd, r, p)
    if blocks_out is not None:
        blocks_out.extend(blocks)
    cov_total, se, corr = _error_bars(fwd, names, J_full, blocks, rhos, check, diagnostics,
                                      warnings)
    if bounds is not None:
        stat = diagnostics["error_model"]["stderr_statistical"]
        diagnostics["at_bound"] = bound_flags(
            fwd.names[:fwd.n_phys], theta[:fwd.n_phys], *bounds,
            [stat[n] for n in fwd.names[:fwd.n_phys]], warnings)
    table = lambda M: {a: {b: float(M[i, j]) for j, b in enumerate(names)}  # noqa: E731
                       for i, a in enumerate(names)}
    model_d, resid_d = _record_images(fwd, 0, r)
    data = fwd.records[0].data
    fitted = fwd.spec.apply(fwd.scene, theta[:fwd.n_scene])
    fitted = fitted.replace(duration=_covering_duration(fitted, fwd.user_observe, data.t),
                            observe=fwd.user_observe)
    fields = dict(
        scene=fitted, values=dict(zip(names, map(float, full))),
        stderr=dict(zip(names, map(float, se))), covariance=table(cov_total),
        correlation=table(corr), chi2_dof=chi2_dof,
        noise_sigma=float(np.mean(fwd.records[0].sigma)), data=data,
        model=data.with_values(model_d), residuals=data.with_values(resid_d),
        chi2_dof_records=per_record)
    if len(fwd.records) > 1:
        cs = fwd.records[1].data
        m, e = _record_images(fwd, 1, r)
        mask = fwd.records[1].valid
        diagnostics["cross_section_sigma"] = float(np.mean(fwd.records[1].sigma))
        fields.update(section_data=cs, section_model=CrossSection(
            cs.x, cs.r, m, t_h=cs.t_h, kind="model", valid=mask),
            section_residuals=CrossSection(cs.x, cs.r, e, t_h=cs.t_h, kind="model",
                                           valid=mask))
    return fields


def record_blocks(fwd, r, p):
    """Per record of ``fwd``: chi^2/dof at the residual ``r`` (``p`` parameters shared by
    the records in proportion to their pixels), the block of
    :func:`~.uncertainty.correlated_covariance` (:func:`~.uncertainty.error_block`; a
    diagram's fixed pattern multiplies the light, c - I on an inverted record, I on one read
    as is) and what the error model reports of it. -> (chi2_dof, blocks, info) by prefix."""
    per_record, blocks, rhos, n = {}, [], {}, r.size
    for rec, sl in zip(fwd.records, fwd.slices):
        rk = r[sl]
        dof = max(rk.size - p * rk.size / n - (rec.shape[0] - 1 if rec.flicker else 0), 1)
        per_record[rec.prefix] = float(rk @ rk) / dof
        img = np.zeros(rec.shape)
        img.ravel()[rec.valid.ravel()] = rk
        shape = None
        if rec.kind == "diagram":
            model = rec.d + rk / rec.w
            level = getattr(rec.data, "inverted", None)
            shape = np.zeros(rec.shape)
            shape.ravel()[rec.valid.ravel()] = rec.w * (model if level is None
                                                        else level - model)
        block, info = error_block(sl, rec.valid, img, dof, shape)
        blocks.append(block)
        prof_t, prof_x = info["profile_t"], info["profile_x"]
        rhos[rec.prefix] = {"lags": list(info["rho"].shape),
                            "rho_first": float(prof_t[1]) if prof_t.size > 1 else 0.0,
                            "rho_second": float(prof_x[1]) if prof_x.size > 1 else 0.0,
                            "column_pattern_sd": info["pattern_sd"]}
    return per_record, blocks, rhos


def _error_bars(fwd, names, J_full, blocks, rhos, check, diagnostics, warnings):
    """(covariance, sd, correlation): the correlated-pixel covariance plus the polish
    grid's systematic term (:mod:`.uncertainty`), with their warnings."""
    p = len(names)
    cov, inflation = correlated_covariance(J_full, blocks)
    se_stat = np.sqrt(np.clip(np.diag(cov), 0, None))
    sys = np.zeros(p)
    if check:
        sys = grid_term(names, fwd.names, np.arange(p) < fwd.n_phys, se_stat, check,
                        warnings)
    cov_total = cov + np.diag(sys ** 2)
    se = np.sqrt(np.clip(np.diag(cov_total), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_total / np.outer(se, se)
    worst_inf = float(np.max(inflation)) if inflation.size else 1.0
    if worst_inf > CORRELATED_INFLATION:
        parts = [f"{'diagram' if k == 'photometry' else 'cross-section'} "
                 f"{v['rho_first']:.2f} along {'t' if k == 'photometry' else 'r'} and "
                 f"{v['rho_second']:.2f} along x" for k, v in rhos.items() if v["lags"] != [1, 1]]
        warnings.append(f"the pixels are correlated (residual lag-1 autocorrelation: "
                        f"{'; '.join(parts)}): the standard errors are widened by up to "
                        f"{np.sqrt(worst_inf):.2g}x from the residuals' measured "
                        "autocorrelation (a structured misfit counts as correlation too)")
    sv, weakest = conditioning(J_full, names)
    diagnostics.update(singular_values=sv, weakest_direction=weakest,
                       error_model={"pixel_correlation": rhos,
                                    "variance_inflation": dict(zip(names, inflation.tolist())),
                                    "stderr_statistical": dict(zip(names, se_stat.tolist())),
                                    "stderr_grid": dict(zip(names, sys.tolist())),
                                    "grid_term": "|finer-grid shift| / 3" if check else None})
    return cov_total, se, corr


def grid_term(names, order, physical, se_stat, check, warnings) -> np.ndarray:
    """The polish grid's systematic sd per parameter of ``names``: |shift| / 3, and in
    quadrature the step the polish did not take when it did not converge; the shifts and
    the remaining step in sd go into ``check``. ``order``: the names of the check's
    ``shift`` and ``remaining`` (a fit's theta, a study's z); ``physical``: a mask of
    ``names`` (not the linear photometric coefficients), the parameters warned about."""
    shift = dict(zip(order, check["shift"]))
    remain = dict(zip(order, check["remaining"]))
    delta = np.array([shift.get(nm, 0.0) for nm in names])
    sys = grid_systematic(delta)
    with np.errstate(invalid="ignore", divide="ignore"):
        check["shift_sd"] = dict(zip(names, (delta / se_stat).tolist()))
        left = {nm: remain.get(nm, 0.0) / se for nm, se in zip(names, se_stat)}
    check["remaining_sd"] = left
    physical = np.asarray(physical, bool)
    moved = np.where(physical & (se_stat > 0), np.abs(delta) / np.where(se_stat > 0,
                                                                      se_stat, 1), 0.0)
    if moved.max() > GRID_WARN_SD:
        order = np.argsort(-moved)
        top = ", ".join(f"{names[i]} {delta[i] / se_stat[i]:+.2f} sd" for i in order[:3]
                        if moved[i] > GRID_WARN_SD)
        warnings.append(
            f"the finer-grid check moved the parameters by more than {GRID_WARN_SD} sd "
            f"({top}): the polish corrects the fit grid's bias, and the error bars "
            f"include |shift| / 3 for the polish grid's own (up to "
            f"{moved.max() / 3:.2g} sd)")
    big = [nm for nm, ph in zip(names, physical) if ph and abs(left[nm]) > GRID_WARN_SD]
    if check.get("status", "steps") == "converged":     # its next step gains < 0.5 chi^2
        big = []
    check["converged"] = not big
    if big:
        step = np.array([remain.get(nm, 0.0) for nm in names])
        sys = np.hypot(sys, step)
        why = {"steps": f"it took its {check['steps_accepted']} step(s) with the cost still "
                        "dropping (Polish.steps allows more)",
               "stalled": "its next step did not lower the cost (more steps change "
                          "nothing)"}.get(check.get("status"), "its next step is large")
        warnings.append(f"the polish did not converge: {why}; a further step would move "
                        f"{', '.join(big)} by more than {GRID_WARN_SD} sd, and the error "
                        "bars include that step in quadrature")
    return sys


def bound_flags(names, theta, lo, hi, steps, se, warnings) -> dict:
    """The parameters at a bound: within the larger of their statistical sd and their
    finite-difference step of a finite bound. -> {name: {"side": "lower"|"upper",
    "bound": value}}; one warning names them (their ± is one-sided: the bound is a
    constraint, not a measurement)."""
    out = {}
    for nm, v, a, b, h, s in zip(names, theta, lo, hi, steps, se):
        reach = max(abs(h), s if np.isfinite(s) else 0.0)
        for side, bound in (("lower", a), ("upper", b)):
            if np.isfinite(bound) and abs(v - bound) <= reach:
                out[nm] = {"side": side, "bound": float(bound)}
    if out:
        warnings.append("at a bound (their ± is one-sided; the value is a limit, not a "
                        "measurement): " + ", ".join(
                            f"{nm} = {theta[list(names).index(nm)]:.3g} at its {f['side']} "
                            f"bound {f['bound']:g}" for nm, f in out.items())
                        + "; widen the bound, or fix the parameter")
    return out


def _record_images(fwd, k, r):
    """(model, residual) images of record k, nan at invalid pixels."""
    rec, sl = fwd.records[k], fwd.slices[k]
    model = np.full(rec.shape, np.nan)
    resid = np.full(rec.shape, np.nan)
    flat = rec.valid.ravel()
    model.ravel()[flat] = rec.d + r[sl] / rec.w
    resid.ravel()[flat] = -r[sl] / rec.w
    if k == 0:
        model = np.where(rec.valid, model, 0.0)
    return model, resid


def _covering_duration(scene, observe, t) -> float:
    """A duration whose diagram rows (``observe.diagram_every``) reach the data's last row
    (a fitted scene must cover what it was fitted to)."""
    every = observe.diagram_every
    last = float(np.max(t))
    if every is None:
        return max(scene.duration, last)
    n = int(np.ceil(last / every - 1e-9))
    return max(n * every, last)
