"""The exact solution of the linear system, phi(t) = exp(A t) phi_0 (a reference, no tolerances)."""

from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import expm_multiply

from .base import Integrator

__all__ = ["ExpmIntegrator"]


class ExpmIntegrator(Integrator):
    """``scipy.sparse.linalg.expm_multiply`` from sample to sample (linear schemes only).

    Exact to about machine precision times the norm growth; ``rtol``/``atol`` are unused.
    Costs O(||A|| dt) mat-vecs per interval, so it is a reference, not a production path.
    """

    name = "expm"

    def integrate(self, op, y0, times, record, progress, rtol, atol):
        if not getattr(op, "is_linear", True):
            raise ValueError("the expm integrator needs a linear scheme (dphi/dt = A phi)")
        y = np.asarray(y0, float).copy()
        record(float(times[0]), y)
        t_end = float(times[-1])
        for t_prev, t_k in zip(times[:-1], times[1:]):
            y = expm_multiply(op.A * (float(t_k) - float(t_prev)), y)
            record(float(t_k), y)
            progress.update(float(t_k), t_end)
        return {"steps": len(times) - 1, "nfev": 0, "njev": 0}
