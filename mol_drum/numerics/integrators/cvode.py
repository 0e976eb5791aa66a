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
- ``"gmres"`` with ``preconditioner="radial"`` (the default): left-preconditioned by
  P = I - gamma A_r, the radial-face part of A (:mod:`.preconditioners`), factorised
  exactly when gamma changes. P conserves (volumes @ A_r = 0), so the preconditioned update
  does too; an inexact preconditioner would leak tracer.
"""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import sksundae

from ..._checks import require_choice, require_number
from .band import BandJacobian
from .base import IntegrationError, Integrator
from .preconditioners import radial_preconditioner, worth_preconditioning

__all__ = ["CVODEIntegrator", "LINEAR_SOLVERS", "superlu_available"]

LINEAR_SOLVERS = ("band", "sparse", "gmres")

#: A run whose samples (len(times) x n x 8 bytes) fit in this block is integrated in one
#: CVODE call that returns them all (:class:`_StepClock`); larger runs go sample by sample.
#: 16 MiB: the 601 rows of a 5 h run up to about 3,500 unknowns (fit-grade solves, coarse
#: sweeps), where the Python calls per sample were most of the cost of a solve.
BLOCK_BYTES = 16 * 2**20
PRECONDITIONERS = (None, "radial")


def superlu_available() -> bool:
    """Whether this scikit-sundae build has SuperLU_MT (needed by ``linsolver="sparse"``)."""
    cfg = getattr(sksundae, "_cy_common", None)
    cfg = getattr(cfg, "config", {}) if cfg is not None else {}
    return str(cfg.get("SUNDIALS_SUPERLUMT_ENABLED", "False")) == "True"


#: Steps per cell-crossing time of the Krylov path, a lower bound: the fewest measured (see
#: :meth:`CVODEIntegrator.min_steps`).
KRYLOV_STEPS_PER_CROSSING = 0.069
#: The most measured: a run whose crossings times this exceed max_steps is warned about.
KRYLOV_STEPS_PER_CROSSING_MAX = 0.25
#: The largest Krylov dimension for which that bound was measured to hold (the default).
KRYLOV_BOUND_MAX_DIM = 5


class CVODEIntegrator(Integrator):
    """CVODE BDF, variable order 1-5, variable step.

    Parameters
    ----------
    linsolver : {"gmres", "band", "sparse"}
        Newton linear solver (see the module docstring). Default "gmres".
    preconditioner : {None, "radial"}
        Only with "gmres". Default "radial"; not used for an operator without radial
        diffusion (:func:`.preconditioners.worth_preconditioning`).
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

    def __init__(self, linsolver: str = "gmres", preconditioner: str | None = "radial",
                 krylov_dim: int = 5, max_steps: int = 200_000, max_step: float = 0.0,
                 jtimes: str = "operator"):
        require_choice("linsolver", linsolver, LINEAR_SOLVERS)
        require_choice("preconditioner", preconditioner, PRECONDITIONERS)
        if linsolver != "gmres":
            preconditioner = None
        if linsolver == "sparse" and not superlu_available():
            raise ValueError("linsolver='sparse' needs scikit-sundae built with SuperLU_MT, "
                             "which this build lacks; use 'gmres' or 'band'")
        krylov_dim = require_number("krylov_dim", krylov_dim, 1, 500, integer=True)
        max_steps = require_number("max_steps", max_steps, 1, integer=True)
        max_step = require_number("max_step", max_step, 0, unit="h")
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

    def _options(self, op, counts: dict, rtol: float, atol: float):
        """The keyword arguments of ``sksundae.cvode.CVODE`` for this configuration, and the
        :class:`~.band.BandJacobian` of the band path (None otherwise)."""
        options = dict(method="BDF", rtol=rtol, atol=atol, linsolver=self.linsolver,
                       max_num_steps=self.max_steps, max_step=self.max_step)
        band = BandJacobian(op, counts) if self.linsolver == "band" else None
        if band is not None:
            options.update(band.options())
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
            matvec = op.matvec

            def jvfn(t, y, yp, v, Jv):
                counts["njtimes"] += 1
                matvec(v, Jv)

            options.update(krylov_dim=self.krylov_dim)
            if self.jtimes == "operator":
                options["jactimes"] = sksundae.cvode.CVODEJacTimes(None, jvfn)
            if self.preconditioner == "radial" and worth_preconditioning(op):
                options["precond"] = radial_preconditioner(op, counts)
        return options, band

    def _start(self, op, times, y0, rtol, atol):
        counts = {"nfev": 0, "njev_user": 0, "njtimes": 0, "npsetup": 0, "npsolve": 0}

        rhs = op.rhs

        def rhsfn(t, y, yp):
            counts["nfev"] += 1
            rhs(y, yp)

        options, band = self._options(op, counts, rtol, atol)
        clock = None
        # a block system (numerics.blocks) allows one solve's block per block
        if len(times) >= 2 and len(times) * op.n * 8 <= getattr(op, "block_bytes", BLOCK_BYTES):
            clock = _StepClock(times, self.max_steps)
            options.update(eventsfn=clock, num_events=1)
        with warnings.catch_warnings():
            # sksundae warns that its own sparse difference quotients give way to jacfn.
            warnings.filterwarnings("ignore", "Custom sparse Jacobian", UserWarning)
            solver = sksundae.cvode.CVODE(rhsfn, **options)
        t0 = float(times[0])
        res = None
        if clock is None:          # a one-call run starts inside CVODE.solve
            res = solver.init_step(t0, y0)
            if not res.success:
                raise IntegrationError(f"CVODE could not start: {res.message}", t0)
        # the band path follows the tracer when it had to fall back to difference quotients
        watch = None if band is None else band.watch(lambda t, y: None)
        if watch is not None:
            watch(t0, y0)
        return SimpleNamespace(solver=solver, res=res, counts=counts, steps=0, t_now=t0,
                               preconditioned="precond" in options, band=band, watch=watch,
                               clock=clock)

    def _advance_all(self, s, times, y0):
        if s.clock is None:
            return None
        # One more output time far beyond the end: sksundae's solve() sets its last entry
        # as CVODE's stop time, which would shorten the last step; the root of the clock
        # ends the run at times[-1] instead, with the state interpolated there exactly as
        # a sample-by-sample run interpolates it (bit for bit, tests/numerics).
        tspan = np.append(np.asarray(times, dtype=float), float(times[-1]) + 1e30)
        s.res = res = s.solver.solve(tspan, y0)
        reached = len(res.t) == len(times) and res.t[-1] == times[-1]
        if not res.success or not reached:
            raise IntegrationError(self._failure(res), float(res.t[-1]) if len(res.t) else
                                   float(times[0]))
        s.steps = s.clock.steps + 1            # the step past the end never shows as t_n
        if s.steps >= self.max_steps:
            raise IntegrationError(_budget_message(self.max_steps), float(times[-1]))
        if s.watch is not None:
            for t, y in zip(times[1:].tolist(), res.y[1:]):
                s.watch(t, y)
        return res.y

    def _advance(self, s, t):
        # One internal step at a time, so steps are counted (sksundae does not report
        # them); then CVODE interpolates back to t inside the last step. After such an
        # interpolated return, CVODE's next one-step call hands back the current t_n
        # without stepping, so only calls that advance t count as steps.
        while s.t_now < t:
            res = s.solver.step(t, method="onestep")
            if not res.success:
                raise IntegrationError(self._failure(res), float(res.t))
            s.steps += float(res.t) > s.t_now
            if s.steps >= self.max_steps:
                raise IntegrationError(_budget_message(self.max_steps), float(res.t))
            s.t_now = float(res.t)
        s.res = s.solver.step(t)
        if not s.res.success:
            raise IntegrationError(self._failure(s.res), float(s.res.t))
        if s.watch is not None:
            s.watch(t, s.res.y)
        return s.res.y

    def _stats(self, s):
        stats = {"steps": s.steps, "nfev": int(s.res.nfev), "njev": int(s.res.njev),
                 "rhs_calls": s.counts["nfev"]}
        if self.linsolver == "gmres":
            stats.update(njtimes=s.counts["njtimes"], npsetup=s.counts["npsetup"],
                         npsolve=s.counts["npsolve"], preconditioned=s.preconditioned)
        if s.band is not None:
            stats.update(s.band.finish())
        return stats

    def min_steps(self, speed: float, duration: float, dx: float) -> float:
        """GMRES with the radial-line preconditioner (or none) steps about once per
        cell-crossing time when the flow is fast: its Newton iterations fail for larger
        steps, because the preconditioner leaves the axial coupling out. Measured on the
        paper scene with A_1 = 1e3-1e6 mm/h, 40-160 cells along x, rtol 1e-4-1e-1, every
        scheme: steps = 0.069-0.25 x speed x duration / dx above 1e4 mm/h; the bound uses
        the fewest, 0.069 (``KRYLOV_STEPS_PER_CROSSING``; 0.05 let
        A_1 = 1e8 over 0.2 h grind 73 s through 200,000 steps, 0.13 a crossing). That
        holds for the default Krylov dimension 5 (measured 1-10: 38,055 steps at 1,
        7,803 at 5, 3,064 at 10, for a bound of 4,000 at 0.069); a larger one spans the
        axial coupling (446 steps at 50), so no bound is claimed above
        :data:`KRYLOV_BOUND_MAX_DIM`. The band and sparse solvers (exact Jacobian) are not
        limited either: A_1 = 1e8 mm/h took 591 steps with ``cvode-band``."""
        if self.linsolver != "gmres" or self.krylov_dim > KRYLOV_BOUND_MAX_DIM:
            return 0.0
        return KRYLOV_STEPS_PER_CROSSING * speed * duration / dx

    def memory_bytes(self, n: int, bandwidth: int) -> dict:
        """The linear solver's memory (see :meth:`Integrator.memory_bytes`): the band
        (2 ml + mu + 1 diagonals, kept twice), the sparse LU (fill within the band) or the
        radial preconditioner's factors; GMRES' Krylov vectors are in the per-unknown work."""
        if self.linsolver == "band":
            return {"band Jacobian": (2 * 8 * (3 * bandwidth + 1) * n,
                                      f"integrator cvode-band (bandwidth {bandwidth} over "
                                      f"{n:,} unknowns)")}
        if self.linsolver == "sparse":
            return {"sparse LU": (2 * 12 * bandwidth * n, f"a sparse direct solver (fill "
                                                          f"within the band {bandwidth} "
                                                          f"over {n:,} unknowns)")}
        if self.preconditioner:
            return {"preconditioner": (5 * 8 * n, f"the radial preconditioner ({n:,} "
                                                  "unknowns)")}
        return {}

    @staticmethod
    def _failure(res) -> str:
        return f"CVODE failed with status {res.status}: {res.message}"


def _budget_message(max_steps: int) -> str:
    return (f"CVODE used its whole budget of max_steps = {max_steps} steps; "
            "raise max_steps, loosen rtol/atol or use a coarser grid")


class _StepClock:
    """CVODE's root function g(t) = t - t_end for a run in one call; it counts the steps.

    The only zero of g is the last sample time, where CVODE evaluates it exactly (g = 0 at
    the requested output time), so the run stops there with the state interpolated inside
    the last step, as a sample-by-sample run does. CVODE evaluates g after every internal
    step at min(t_n, next output time), and at the start of each output call at min(t_n,
    that output time); so every step time t_n except that of the last step (which passes
    the end) turns up among the arguments that are not sample times, in increasing order.
    A step ending exactly on a sample time would go uncounted; the counts agree with the
    one-step-at-a-time loop of :meth:`CVODEIntegrator._advance` in tests/numerics.
    Raises :class:`IntegrationError` when the steps reach ``max_steps``.
    """

    terminal = (True,)
    direction = (0,)

    def __init__(self, times, max_steps: int):
        times = np.asarray(times, dtype=float)
        self.t_end = float(times[-1])
        self.samples = frozenset(times.tolist())
        self.max_steps = max_steps
        self.steps = 0
        self.last = float(times[0])

    def __call__(self, t, y, g):
        g[0] = t - self.t_end
        if t > self.last and t not in self.samples:
            self.last = t
            self.steps += 1
            if self.steps >= self.max_steps:
                raise IntegrationError(_budget_message(self.max_steps), t)
