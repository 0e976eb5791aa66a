"""scipy.integrate's BDF with the constant sparse Jacobian: a second-opinion integrator."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from scipy.integrate import BDF

from ..._checks import require_number
from .base import IntegrationError, Integrator

__all__ = ["ScipyBDFIntegrator"]


class ScipyBDFIntegrator(Integrator):
    """``scipy.integrate.BDF`` stepped by hand, so only the sample states are handed out.

    Parameters
    ----------
    max_steps : int
        Budget of internal steps for the whole run (default 200000).
    """

    name = "scipy-bdf"

    def __init__(self, max_steps: int = 200_000):
        self.max_steps = require_number("max_steps", max_steps, 1, integer=True)

    def memory_bytes(self, n: int, bandwidth: int) -> dict:
        """scipy's BDF factorises I - c J with SuperLU: fill within the band, kept twice
        (see :meth:`Integrator.memory_bytes`)."""
        return {"sparse LU": (2 * 12 * bandwidth * n, f"integrator scipy-bdf's sparse LU (fill "
                                                      f"within the band {bandwidth} over "
                                                      f"{n:,} unknowns)")}

    def _start(self, op, times, y0, rtol, atol):
        s = SimpleNamespace(nfev=0, steps=0, dense=None)

        def fun(t, y):
            s.nfev += 1
            out = np.empty_like(y)
            op.rhs(y, out)
            return out

        s.solver = BDF(fun, float(times[0]), y0, float(times[-1]), jac=op.A.tocsc(),
                       rtol=rtol, atol=atol)
        return s

    def _advance(self, s, t):
        solver = s.solver
        while solver.t < t:
            if solver.status != "running":
                raise IntegrationError(f"scipy BDF stopped: {solver.status}", solver.t)
            msg = solver.step()
            s.steps += 1
            s.dense = None
            if solver.status == "failed":
                raise IntegrationError(f"scipy BDF failed: {msg}", solver.t)
            if s.steps >= self.max_steps:
                raise IntegrationError(f"scipy BDF used its budget of {self.max_steps} "
                                       "steps", solver.t)
        if s.dense is None:        # one interpolant per step, for every sample inside it
            s.dense = solver.dense_output()
        return s.dense(t)

    def _stats(self, s):
        return {"steps": s.steps, "nfev": s.nfev, "njev": int(s.solver.njev),
                "nlu": int(s.solver.nlu)}
