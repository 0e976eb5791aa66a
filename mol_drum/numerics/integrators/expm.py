"""The exact solution of the linear system, phi(t) = exp(A t) phi_0 (a reference, no tolerances)."""

from __future__ import annotations

from types import SimpleNamespace

from scipy.sparse.linalg import expm_multiply

from .base import Integrator

__all__ = ["ExpmIntegrator"]


class ExpmIntegrator(Integrator):
    """``scipy.sparse.linalg.expm_multiply`` from sample to sample (linear schemes only).

    Exact to about machine precision times the norm growth; ``rtol``/``atol`` are unused.
    Costs O(||A|| dt) mat-vecs per interval, so it is a reference, not a production path.
    """

    name = "expm"

    def memory_bytes(self, n: int, bandwidth: int) -> dict:
        """``expm_multiply`` keeps a handful of vectors and A's norm estimates, within the
        per-unknown work (see :meth:`Integrator.memory_bytes`): nothing more."""
        return {}

    def _start(self, op, times, y0, rtol, atol):
        if not op.is_linear:
            raise ValueError("the expm integrator needs a linear scheme (dphi/dt = A phi)")
        return SimpleNamespace(A=op.A, t=float(times[0]), y=y0.copy(), steps=0)

    def _advance(self, s, t):
        s.y = expm_multiply(s.A * (t - s.t), s.y)
        s.t = t
        s.steps += 1
        return s.y

    def _stats(self, s):
        return {"steps": s.steps, "nfev": 0, "njev": 0}
