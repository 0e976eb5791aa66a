"""The finer-grid check and polish of a fit or a study: Gauss-Newton steps on the polish
grid with that grid's own Jacobian, projected on the bounds.

One routine (:func:`polish_steps`) serves both: it is given a residual function and a
Jacobian function of one parameter vector (a fit's theta, :func:`polish_fit`, called by
:func:`mol_drum.inverse.fitting.fit`; or a study's z through its parameter map,
:meth:`mol_drum.inverse.study.StudyForward.polish`), and reports the same check: the costs,
the steps taken, why it stopped (``status``), the shift and the step it did not take
(``remaining``, which :mod:`.assemble` adds to the error bars when the polish did not
converge)."""

from __future__ import annotations

import time

import numpy as np

__all__ = ["polish_fit", "polish_steps", "bounded_step", "grid_label", "MIN_POLISH_GAIN",
           "POLISH_JACOBIAN", "POLISH_STATUS"]

#: A polish step is taken only when Gauss-Newton predicts a cost drop above this.
MIN_POLISH_GAIN = 0.25

#: The polish grid's Jacobian by forward differences (one plain solve per scene parameter,
#: over the executor). With a limited scheme the sensitivities cost more than the
#: differences (recovery scene, 5 h, 11 scene parameters, 600 x (28 + 21) rational3, in
#: plain-solve units: 134 inside CVODE's error test, 13.7 outside it, against 11 for the
#: differences, which also spread over workers; docs/performance.md, "Sensitivities with a
#: limited scheme").
POLISH_JACOBIAN = "fd"

#: Why a polish stopped (the check's ``status``).
POLISH_STATUS = {
    "converged": "the next step predicts a cost drop below MIN_POLISH_GAIN",
    "steps": "Polish.steps taken, the cost still dropping",
    "stalled": "a step did not lower the cost: more steps change nothing",
}


def grid_label(grid) -> str:
    """``"600x(28+21)"``: a grid's cells as the check names them."""
    return f"{grid.nx}x({grid.n_inner}+{grid.n_surface})"


def polish_steps(residual, jacobian, x0, lo, hi, polish, cost_coarse, method):
    """Gauss-Newton polish from ``x0`` with one Jacobian (the polish grid's, at ``x0``):
    (check, x, residual at x, Jacobian at x0).

    Parameters
    ----------
    residual, jacobian : callable
        ``residual(x)`` -> r (the weighted residual vector on the polish grid) and
        ``jacobian(x)`` -> dr/dx there (called once, at ``x0``).
    x0, lo, hi : ndarray
        The coarse optimum and the bounds; every step is projected on them
        (:func:`bounded_step`).
    polish : Polish
        Its grid, Solver and ``steps``.
    cost_coarse : float
        The coarse grid's cost at ``x0``, for the check.
    method : str
        The polish Jacobian's method, for the check.

    Returns
    -------
    check : dict
        grid, scheme, solver, cost_coarse, cost_at_fit, cost_final, steps_accepted,
        jacobian, status (:data:`POLISH_STATUS`), shift (x - x0), remaining (the next step,
        not taken), polish_s.
    """
    t0 = time.perf_counter()
    x = np.asarray(x0, float)
    r_x = residual(x)
    cost = 0.5 * float(r_x @ r_x)
    check = {"grid": grid_label(polish.grid), "scheme": polish.solver.scheme,
             "solver": polish.solver.to_dict(), "cost_coarse": float(cost_coarse),
             "cost_at_fit": cost, "steps_accepted": 0, "jacobian": method}
    J = jacobian(x)
    status, remaining = "converged", np.zeros_like(x)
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
        r_t = residual(trial)
        if not 0.5 * float(r_t @ r_t) < cost:
            status = "stalled"
            break
        x, r_x, cost = trial, r_t, 0.5 * float(r_t @ r_t)
        check["steps_accepted"] += 1
    check.update(cost_final=cost, polish_s=time.perf_counter() - t0, status=status,
                 shift=(x - np.asarray(x0, float)).tolist(), remaining=remaining.tolist())
    return check, x, r_x, J


def polish_fit(fwd, theta, r, coefs, polish, lo, hi):
    """A fit's finer-grid check and polish on ``polish`` (a
    :class:`~mol_drum.inverse.settings.Polish`; None skips it): :func:`polish_steps` with
    the fine grid's own Jacobian at the coarse optimum (:data:`POLISH_JACOBIAN`) ->
    (check, theta, residual, coefficients, full Jacobian at the coarse optimum)."""
    if polish is None:
        return None, theta, r, coefs, None
    fine = fwd.on(polish.grid, polish.solver, POLISH_JACOBIAN)
    full = {}

    def jacobian(x):
        J = fine.jacobian(x)
        full["J"] = fine.full_jacobian(x)
        return J

    try:
        check, x, r_x, _ = polish_steps(fine.residual, jacobian, theta, lo, hi, polish,
                                        0.5 * float(r @ r), fine.jacobian_method)
        c_x = fine.at(x)[3]
    finally:                            # the solves count even when the budget runs out
        fwd.n_solves = fine.n_solves
        for key, v in fine.timings.items():
            fwd.timings[key] += v
    return check, x, r_x, c_x, full["J"]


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
