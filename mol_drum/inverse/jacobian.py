"""A fit's Jacobian columns of the scene parameters from forward sensitivities.

One solve with ``sensitivities=`` (:mod:`mol_drum.run.blocks`) gives d diagram / d p and
d snapshot / d p for every free scene parameter (and every tied target, whose columns are
added to their source's: the fit moves a target with its source). The cameras are linear in
the solve's rows and snapshot (interpolation in t, x and r, then the blur: ``Camera``,
``SectionCamera``), so d phi_seen / d p is
the camera applied to the sensitivity, on the same model coordinates as the residual's.

This replaces the fit's n forward-difference solves by one solve with n sensitivities;
``fit(..., jacobian="fd")`` keeps the finite differences (the reference of the tests).
"""

from __future__ import annotations

import numpy as np

from ..batch.executor import map_values
from ..model import paths
from ..numerics.sensitivity import SENSITIVITY_PARTS
from ..run.solve import solve

__all__ = ["JACOBIANS", "sensitivity_task", "sensitivity_columns", "supports_sensitivities"]

#: How a fit computes the columns of its scene parameters.
JACOBIANS = ("sensitivities", "fd")


def sensitivity_task(task):
    """One solve with sensitivities: ``(scene, grid, Solver, symmetry, names)`` ->
    (x, r, {name: (d diagram / d p, d snapshot / d p or None)})."""
    scene, grid, solver, symmetry, names = task
    res = solve(scene, grid, solver=solver, symmetry=symmetry, sensitivities=list(names))
    key = None
    if scene.observe.snapshots:
        key = min(res.snapshots, key=lambda k: abs(k - scene.observe.snapshots[0]))
    return res.x, res.r, {n: (res.sensitivities[n], None if key is None else
                              res.sensitivity_snapshots[n][key]) for n in names}


def supports_sensitivities(integrator, names=()) -> bool:
    """Whether the fit's integrator (a name or an instance) can integrate sensitivities to
    the scene parameters ``names``: every integrator but the band solver (``cvode-band``),
    and parameters of :data:`~mol_drum.numerics.sensitivity.SENSITIVITY_PARTS` only."""
    name = integrator if isinstance(integrator, str) else ""
    if name == "cvode-band" or getattr(integrator, "linsolver", None) == "band":
        return False
    return all(paths.split(n)[0] in SENSITIVITY_PARTS for n in names)


def sensitivity_columns(fwd, phys, executor=None) -> np.ndarray:
    """d phi_seen / d theta of the scene parameters of the fit ``fwd``
    (:class:`~mol_drum.inverse.forward.Forward`) at the physical parameters ``phys``,
    shape (N, n_scene): one solve with sensitivities, through ``executor`` if given."""
    names = list(fwd.spec.names)
    tie = {t: s for t, s in fwd.spec.tie.items() if s in names}
    wanted = tuple(names + [t for t in tie if t not in names])
    task = fwd.task(phys) + (wanted,)
    if executor is None:
        x, r, sens = sensitivity_task(task)
    else:
        x, r, sens = map_values(sensitivity_task, [task], executor)[0]
    cols = []
    for name in names:
        parts = [sens[name]] + [sens[t] for t, s in tie.items() if s == name]
        rows = sum(p[0] for p in parts)
        snap = None if parts[0][1] is None else sum(p[1] for p in parts)
        cols.append(fwd.seen((x, rows, r, snap), phys))
    return np.column_stack(cols) if cols else np.zeros((fwd.d.size, 0))
