"""The finer-grid check and polish of a fit: Gauss-Newton steps on the polish grid with that
grid's own Jacobian, projected on the bounds (:func:`polish_fit`, called by
:func:`mol_drum.inverse.fitting.fit` after the coarse optimum)."""

from __future__ import annotations

import time

import numpy as np

__all__ = ["polish_fit", "bounded_step", "MIN_POLISH_GAIN", "POLISH_JACOBIAN"]

#: A polish step is taken only when Gauss-Newton predicts a cost drop above this.
MIN_POLISH_GAIN = 0.25

#: The polish grid's Jacobian by forward differences (one plain solve per scene parameter,
#: over the executor): measured on the recovery scene (5 h, 11 scene parameters with the
#: tie) one solve with 11 sensitivities on 345 x (16 + 12) vanleer took 198 s against
#: 1.4 s for a plain solve (600 x (28 + 21) rational3: 1.8 s), load average 4-6.
POLISH_JACOBIAN = "fd"


def polish_fit(fwd, theta, r, coefs, polish, lo, hi):
    """Finer-grid check and Gauss-Newton polish on ``polish`` (a
    :class:`~mol_drum.inverse.settings.Polish`) with the fine grid's own Jacobian at the
    coarse optimum (:data:`POLISH_JACOBIAN`; one Jacobian, reused by every step): (check,
    theta, residual, coefficients, full Jacobian).

    Every step is projected on the bounds (:func:`bounded_step`). The check records why it
    stopped (``status``): ``"converged"`` (the next step predicts a cost drop below
    :data:`MIN_POLISH_GAIN`), ``"steps"`` (``Polish.steps`` taken, the cost still dropping),
    ``"stalled"`` (a step did not lower the cost: more steps change nothing), and the
    next step (``remaining``) that was not taken."""
    if polish is None:
        return None, theta, r, coefs, None
    t0 = time.perf_counter()
    grid = polish.grid
    fine = fwd.on(grid, polish.solver, POLISH_JACOBIAN)
    try:
        x = np.asarray(theta, float)
        r_x = fine.residual(x)
        cost = 0.5 * float(r_x @ r_x)
        check = {"grid": f"{grid.nx}x({grid.n_inner}+{grid.n_surface})",
                 "scheme": polish.solver.scheme, "solver": polish.solver.to_dict(),
                 "cost_coarse": 0.5 * float(r @ r), "cost_at_fit": cost,
                 "steps_accepted": 0, "jacobian": fine.jacobian_method}
        J = fine.jacobian(x)
        J_full = fine.full_jacobian(x)
        status = "converged"
        for k in range(polish.steps + 1):
            delta, gain = bounded_step(J, r_x, x, lo, hi)
            remaining = delta
            if gain < MIN_POLISH_GAIN:
                status = "converged"
                break
            if k == polish.steps:
                status = "steps"
                break
            trial = x + delta
            r_t = fine.residual(trial)
            if not 0.5 * float(r_t @ r_t) < cost:
                status = "stalled"
                break
            x, r_x, cost = trial, r_t, 0.5 * float(r_t @ r_t)
            check["steps_accepted"] += 1
        c_x = fine.at(x)[3]
    finally:                            # the solves count even when the budget runs out
        fwd.n_solves = fine.n_solves
        for key, v in fine.timings.items():
            fwd.timings[key] += v
    check.update(cost_final=cost, polish_s=time.perf_counter() - t0, status=status,
                 shift=(x - theta).tolist(), remaining=remaining.tolist())
    return check, x, r_x, c_x, J_full


def bounded_step(J, r, x, lo, hi):
    """The Gauss-Newton step from ``x`` (residual ``r``, Jacobian ``J``) that stays within
    [lo, hi]: a parameter the step would carry past a bound is put on it and the others
    solved again (an active set); and its predicted cost drop."""
    delta = np.zeros_like(x)
    on = np.zeros(x.size, bool)
    for _ in range(x.size + 1):
        rhs = -r - J[:, on] @ delta[on]
        delta[~on] = np.linalg.lstsq(J[:, ~on], rhs, rcond=None)[0]
        out = ~on & ((x + delta < lo) | (x + delta > hi))
        if not out.any():
            break
        on |= out
        delta[out] = np.clip(x + delta, lo, hi)[out] - x[out]
    after = r + J @ delta
    return delta, 0.5 * float(r @ r - after @ after)
