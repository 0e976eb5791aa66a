"""Mirror symmetry (no left/right bias) and boundedness (0 <= phi <= 1) of every method."""

from __future__ import annotations

import numpy as np

from ....model.params import Pulses, SurfaceFlow
from ....model.scene import Scene
from ....numerics.schemes import SCHEMES
from ...stress import TIGHTEN, TIGHTEN_GAIN, excursion, integration_error_check
from .context import Context, Row

__all__ = ["symmetry", "boundedness", "SYMMETRY_BOUND", "BOUND_TOL"]

#: Bound on max |phi(x) - phi(L - x)| of a mirror-symmetric scene.
SYMMETRY_BOUND = 1e-8
#: Overshoot allowed for a bounded scheme (the integrator's error; the baseline: 1e-12).
BOUND_TOL = 1e-6


def _symmetric_scene():
    return Scene(flow=SurfaceFlow(A=(20.0, 6.0, 3.0, 1.5), B=(0.0,)), duration=2.0)


def symmetry(ctx: Context, method: str) -> Row:
    """B = 0 and symmetric pulses: the solution is its own mirror image about L/2."""
    scene = _symmetric_scene()
    grid = ctx.settings.symmetry_grid
    if method == "baseline":
        res = ctx.fd(scene, grid)
    else:
        # symmetry=False: the whole drum, not the half-domain solve mirrored (which would
        # make this check vacuous).
        res = ctx.mol(scene, grid, method, rtol=1e-8, atol=1e-11, symmetry=False)
    err = max(float(np.max(np.abs(res.diagram - res.diagram[:, ::-1]))),
              float(np.max(np.abs(res.final - res.final[:, ::-1]))))
    return Row(f"symmetry[{method}]", err, f"<= {SYMMETRY_BOUND:g}", err <= SYMMETRY_BOUND,
               f"max |phi(x) - phi(L - x)| over the 2 h diagram and section, {grid}"
               + ("" if method == "baseline" else ", whole drum, rtol 1e-8"))


def boundedness(ctx: Context, method: str) -> Row:
    """Sharp top-hat pulses over 5 h: a bounded scheme stays in [0, 1] (to the integrator's
    tolerance); an unbounded one's overshoot is reported (an informational row)."""
    grid = ctx.settings.bounded_grid
    scene = Scene(initial=Pulses(edge=0.0))
    if method == "baseline":
        res, bounded, tol = ctx.fd(scene, grid), True, 1e-12
    else:
        res, bounded, tol = ctx.mol(scene, grid, method), SCHEMES[method].bounded, BOUND_TOL
    lo, hi = res.phi_range
    over = excursion(lo, hi)
    detail = f"phi in [{lo:.3g}, {hi:.4g}] for top-hat pulses over 5 h, {grid}"
    if bounded:
        ok = over <= tol
        if not ok and method != "baseline":
            # beyond the tolerance: integration error (falls with the tolerances) or not
            ok, tight = integration_error_check(over, lambda f: ctx.mol(
                scene, grid, method, rtol=res.rtol / f, atol=res.atol / f).phi_range)
            detail += f"; {tight:.2g} with tolerances / {TIGHTEN:g}"
        return Row(f"boundedness[{method}]", over,
                   f"<= {tol:g}, or falls {TIGHTEN_GAIN:g}x with the tolerances", ok, detail)
    return Row(f"boundedness[{method}]", over, "info: the overshoot (unbounded scheme)", True,
               detail, info=True)
