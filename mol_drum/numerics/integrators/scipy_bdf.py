"""scipy.integrate's BDF with the constant sparse Jacobian: a second-opinion integrator."""

from __future__ import annotations

import numpy as np
from scipy.integrate import BDF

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
        if not (isinstance(max_steps, (int, np.integer)) and max_steps >= 1):
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        self.max_steps = int(max_steps)

    def integrate(self, op, y0, times, record, progress, rtol, atol):
        nfev = [0]

        def fun(t, y):
            nfev[0] += 1
            out = np.empty_like(y)
            op.rhs(y, out)
            return out

        t_end = float(times[-1])
        solver = BDF(fun, float(times[0]), np.asarray(y0, float), t_end, jac=op.A.tocsc(),
                     rtol=rtol, atol=atol)
        record(float(times[0]), np.asarray(y0, float))
        progress.update(float(times[0]), t_end)
        k, steps = 1, 0
        while k < len(times):
            if solver.status != "running":
                raise IntegrationError(f"scipy BDF stopped: {solver.status}", solver.t)
            msg = solver.step()
            steps += 1
            if solver.status == "failed":
                raise IntegrationError(f"scipy BDF failed: {msg}", solver.t)
            if steps >= self.max_steps:
                raise IntegrationError(f"scipy BDF used its budget of {self.max_steps} "
                                       "steps", solver.t)
            if k < len(times) and times[k] <= solver.t:
                dense = solver.dense_output()
                while k < len(times) and times[k] <= solver.t:
                    record(float(times[k]), dense(float(times[k])))
                    progress.update(float(times[k]), t_end)
                    k += 1
        return {"steps": steps, "nfev": nfev[0], "njev": int(solver.njev),
                "nlu": int(solver.nlu)}
