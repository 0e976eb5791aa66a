"""SUNDIALS CVODE (BDF) through scikit-sundae, with four linear-solver configurations.

Each Newton iteration of BDF solves (I - gamma J) delta = r with J = A constant.

- ``"band"``: SUNDIALS' banded direct solver with the exact band Jacobian A
  (:mod:`.band`: written into scikit-sundae's N x N array, which stays O(N * bandwidth)
  resident; exactly conservative). Where that cannot be guaranteed it falls back, with a
  warning stating the drift, to SUNDIALS' difference-quotient band Jacobian, which is not
  conservative (the tracer drifts at the Newton tolerance).
- ``"sparse"``: SuperLU_MT with the exact Jacobian A (int32 CSC): exactly conservative.
- ``"gmres"``: matrix-free Krylov with the exact product J v = A v; every Krylov vector is a
  combination of r and A^k r, whose volume-weighted sums are those of r, so the update
  conserves the tracer to round-off.
- ``"gmres"`` with ``preconditioner="radial"``: left-preconditioned by P = I - gamma A_r,
  the radial-face part of A (tridiagonal in the r-fastest order: one block per radial line,
  which is where the stiffness of the thin surface layer lives), factorised exactly with
  LAPACK gttrf when gamma changes. P conserves (volumes @ A_r = 0), so the preconditioned
  update does too; an inexact preconditioner would leak tracer.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg.lapack as lapack
import sksundae

from .band import BandJacobian
from .base import IntegrationError, Integrator

__all__ = ["CVODEIntegrator", "LINEAR_SOLVERS", "superlu_available"]

LINEAR_SOLVERS = ("band", "sparse", "gmres")
PRECONDITIONERS = (None, "radial")


def superlu_available() -> bool:
    """Whether this scikit-sundae build has SuperLU_MT (needed by ``linsolver="sparse"``)."""
    cfg = getattr(sksundae, "_cy_common", None)
    cfg = getattr(cfg, "config", {}) if cfg is not None else {}
    return str(cfg.get("SUNDIALS_SUPERLUMT_ENABLED", "False")) == "True"


class CVODEIntegrator(Integrator):
    """CVODE BDF, variable order 1-5, variable step.

    Parameters
    ----------
    linsolver : {"gmres", "band", "sparse"}
        Newton linear solver (see the module docstring). Default "gmres".
    preconditioner : {None, "radial"}
        Only with "gmres". Default "radial"; not used for an operator without diffusion.
    krylov_dim : int
        Maximum Krylov dimension of GMRES, default 5 (SUNDIALS' default).
    max_steps : int
        Budget of internal steps for the whole run, default 200000; exceeding it raises
        :class:`IntegrationError` saying so.
    max_step : float
        Largest step (h); 0 (default) means unbounded.
    jtimes : {"operator", "dq"}
        Jacobian-vector product of GMRES: ``"operator"`` (default) multiplies by the
        assembled A, exact for linear schemes and the upwind part for a flux-limited one;
        ``"dq"`` lets SUNDIALS difference the right-hand side (one extra rhs call per
        product). Both are conservative.
    """

    name = "cvode"
    description = "SUNDIALS CVODE BDF via scikit-sundae"

    def __init__(self, linsolver: str = "gmres", preconditioner: str | None = "radial",
                 krylov_dim: int = 5, max_steps: int = 200_000, max_step: float = 0.0,
                 jtimes: str = "operator"):
        if linsolver not in LINEAR_SOLVERS:
            raise ValueError(f"linsolver must be one of {LINEAR_SOLVERS}, got {linsolver!r}")
        if preconditioner not in PRECONDITIONERS:
            raise ValueError(f"preconditioner must be one of {PRECONDITIONERS}, "
                             f"got {preconditioner!r}")
        if linsolver != "gmres":
            preconditioner = None
        if linsolver == "sparse" and not superlu_available():
            raise ValueError("linsolver='sparse' needs scikit-sundae built with SuperLU_MT, "
                             "which this build lacks; use 'gmres' or 'band'")
        if not (isinstance(krylov_dim, (int, np.integer)) and 1 <= krylov_dim <= 500):
            raise ValueError(f"krylov_dim must be an integer in [1, 500], got {krylov_dim!r}")
        if not (isinstance(max_steps, (int, np.integer)) and max_steps >= 1):
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        if not (np.isfinite(max_step) and max_step >= 0):
            raise ValueError(f"max_step must be >= 0 h (0: unbounded), got {max_step!r}")
        if jtimes not in ("operator", "dq"):
            raise ValueError(f"jtimes must be 'operator' or 'dq', got {jtimes!r}")
        self.jtimes = jtimes
        self.linsolver = linsolver
        self.preconditioner = preconditioner
        self.krylov_dim = int(krylov_dim)
        self.max_steps = int(max_steps)
        self.max_step = float(max_step)

    def __repr__(self):
        pc = f", preconditioner={self.preconditioner!r}" if self.linsolver == "gmres" else ""
        return f"CVODEIntegrator(linsolver={self.linsolver!r}{pc})"

    def integrate(self, op, y0, times, record, progress, rtol, atol):
        counts = {"nfev": 0, "njev_user": 0, "njtimes": 0, "npsetup": 0, "npsolve": 0}

        def rhsfn(t, y, yp):
            counts["nfev"] += 1
            op.rhs(y, yp)

        options = dict(method="BDF", rtol=rtol, atol=atol, linsolver=self.linsolver,
                       max_num_steps=self.max_steps, max_step=self.max_step)
        band = BandJacobian(op, counts) if self.linsolver == "band" else None
        if band is not None:
            options.update(band.options())
            record = band.watch(record)
        elif self.linsolver == "sparse":
            Acsc = op.A.tocsc()
            Acsc.sort_indices()
            Acsc.indices = Acsc.indices.astype(np.int32)
            Acsc.indptr = Acsc.indptr.astype(np.int32)

            def jacfn(t, y, yp, JJ):
                counts["njev_user"] += 1
                JJ[:] = Acsc.data

            options.update(sparsity=Acsc, jacfn=jacfn)
        else:
            A = op.A

            def jvfn(t, y, yp, v, Jv):
                counts["njtimes"] += 1
                Jv[:] = A @ v

            options.update(krylov_dim=self.krylov_dim)
            if self.jtimes == "operator":
                options["jactimes"] = sksundae.cvode.CVODEJacTimes(None, jvfn)
            # Without diffusion nothing is stiff: the radial blocks would cost more than
            # they save (measured: 0.26 s against 0.15 s, paper scene with D = 0, upwind).
            if self.preconditioner == "radial" and op.has_diffusion:
                options["precond"] = _radial_preconditioner(op, counts)

        with warnings.catch_warnings():
            # sksundae warns that its own sparse difference quotients give way to jacfn.
            warnings.filterwarnings("ignore", "Custom sparse Jacobian", UserWarning)
            solver = sksundae.cvode.CVODE(rhsfn, **options)
        t0 = float(times[0])
        res = solver.init_step(t0, np.asarray(y0, dtype=float))
        if not res.success:
            raise IntegrationError(f"CVODE could not start: {res.message}", t0)
        record(t0, res.y)
        t_end = float(times[-1])
        progress.update(t0, t_end)
        steps, t_now = 0, t0
        for t_k in times[1:]:
            t_k = float(t_k)
            # One internal step at a time, so steps are counted (sksundae does not report
            # them); then CVODE interpolates back to t_k inside the last step. After such an
            # interpolated return, CVODE's next one-step call hands back the current t_n
            # without stepping, so only calls that advance t count as steps.
            while t_now < t_k:
                res = solver.step(t_k, method="onestep")
                if not res.success:
                    raise IntegrationError(self._failure(res), float(res.t))
                steps += float(res.t) > t_now
                if steps >= self.max_steps:
                    raise IntegrationError(
                        f"CVODE used its whole budget of max_steps = {self.max_steps} steps; "
                        "raise max_steps, loosen rtol/atol or use a coarser grid", float(res.t))
                t_now = float(res.t)
            res = solver.step(t_k)
            if not res.success:
                raise IntegrationError(self._failure(res), float(res.t))
            y = res.y
            if not np.all(np.isfinite(y)):
                raise IntegrationError("CVODE returned non-finite values", t_k)
            record(t_k, y)
            progress.update(t_k, t_end)
        stats = {"steps": steps, "nfev": int(res.nfev), "njev": int(res.njev),
                 "rhs_calls": counts["nfev"]}
        if self.linsolver == "gmres":
            stats.update(njtimes=counts["njtimes"], npsetup=counts["npsetup"],
                         npsolve=counts["npsolve"],
                         preconditioned="precond" in options)
        if band is not None:
            stats.update(band.finish())
        return stats

    @staticmethod
    def _failure(res) -> str:
        return f"CVODE failed with status {res.status}: {res.message}"


def _radial_preconditioner(op, counts):
    """P = I - gamma A_r, tridiagonal, factorised exactly (LAPACK gttrf) per new gamma."""
    R = op.radial
    diag = R.diagonal()
    lower = R.diagonal(-1)
    upper = R.diagonal(1)
    state = {"gamma": None, "lu": None}

    def setupfn(t, y, yp, jok, jnew, gamma):
        jnew[0] = 1
        if gamma != state["gamma"]:
            counts["npsetup"] += 1
            dl, d, du, du2, ipiv, info = lapack.dgttrf(-gamma * lower, 1.0 - gamma * diag,
                                                       -gamma * upper)
            if info != 0:
                raise np.linalg.LinAlgError(f"radial preconditioner singular (info={info})")
            state["gamma"], state["lu"] = gamma, (dl, d, du, du2, ipiv)

    def solvefn(t, y, yp, rvec, zvec, gamma, delta, lr):
        counts["npsolve"] += 1
        if gamma != state["gamma"]:
            setupfn(t, y, yp, 0, [0], gamma)
        z, info = lapack.dgttrs(*state["lu"], rvec)
        zvec[:] = z

    return sksundae.cvode.CVODEPrecond(setupfn, solvefn, side="left")
