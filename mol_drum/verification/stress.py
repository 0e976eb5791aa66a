"""Numerical stability stress cases: extreme scenes, every scheme, honest figures.

Each case is a scene and a grid that push one thing to its limit. For every advection
scheme the method-of-lines solve must stay finite, conserve the tracer to
:data:`DRIFT_BOUND`, and, for a bounded scheme, keep phi in [0, 1] to
:data:`BOUND_SLACK` times the integrator's atol; the over/undershoot of the unbounded
schemes is reported, never hidden. The explicit baseline runs the same cases and either
finishes or refuses at once with its step count and what to change. A case that cannot run
must fail with a clear error (``IntegrationError`` or ``ValueError``), never a hang or NaNs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..model.params import Diffusion, Observe, Pulses, SurfaceFlow
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..numerics.integrators import IntegrationError
from ..numerics.schemes import SCHEMES
from ..run.solve import solve
from . import baseline

__all__ = ["StressCase", "stress_cases", "run_case", "DRIFT_BOUND", "BOUND_SLACK", "TIGHTEN",
           "TIGHTEN_GAIN", "excursion", "integration_error_check"]

#: Relative tracer drift allowed in every stress run.
DRIFT_BOUND = 1e-10
#: phi may leave [0, 1] by this many times the run's atol for a bounded scheme. The
#: semi-discrete scheme is bounded but BDF is not positivity-preserving: the undershoot is
#: an integration error that falls with the tolerance (measured: the stress row of
#: validation/README.md).
BOUND_SLACK = 10.0
#: Beyond that slack a bounded scheme's excursion must still be integration error: rerun
#: with rtol and atol divided by TIGHTEN, it must fall by at least TIGHTEN_GAIN. An excursion
#: of the scheme itself (kappa's -0.09 on top-hats) does not move with the tolerance.
TIGHTEN = 100.0
TIGHTEN_GAIN = 10.0


def excursion(lo: float, hi: float) -> float:
    """How far phi leaves [0, 1]: max(0, -min, max - 1)."""
    return max(0.0, -lo, hi - 1.0)


def integration_error_check(first: float, rerun) -> tuple[bool, float]:
    """Whether an excursion ``first`` is integration error: ``rerun(factor)`` solves again
    with the tolerances divided by ``factor`` and returns (min, max) of phi; True when the
    excursion falls at least :data:`TIGHTEN_GAIN`-fold under :data:`TIGHTEN`. Returns
    (verdict, the excursion of the rerun)."""
    tight = excursion(*rerun(TIGHTEN))
    return tight <= first / TIGHTEN_GAIN, tight
#: Baseline runs that would need more forward-Euler steps than this are refused up front.
BASELINE_MAX_STEPS = 2_000_000


@dataclass(frozen=True)
class StressCase:
    """A stress scene, its grid and what it tests."""

    name: str
    scene: Scene
    grid: Grid
    what: str
    run_baseline: bool = True
    whole_drum: bool = False        # solve all N unknowns even for a symmetric scene


def stress_cases(quick: bool = True) -> list[StressCase]:
    """The stress cases on coarse grids (``quick``) or the paper-like 1 mm grid
    345 x (16 + 12) (full mode).

    The same names in both modes; the largest grid has 10^6 unknowns in full mode and
    5 * 10^4 in quick mode.
    """
    g = Grid(69, 6, 4) if quick else Grid(345, 16, 12)
    paper = Scene.paper()
    flow = paper.flow
    cases = [
        StressCase("top-hats", Scene(initial=Pulses(edge=0.0)), g, "sharp pulses, delta = 0"),
        StressCase("no-diffusion", Scene(diffusion=Diffusion(0, 0, 0, 0)), g,
                   "pure advection (no stiffness)"),
        StressCase("diffusivity-1000", Scene(diffusion=Diffusion(1000, 1000, 0, 0)), g,
                   "D = 1000 mm^2/h in the surface layer"),
        StressCase("fast-flow", Scene(flow=SurfaceFlow(A=tuple(10 * a for a in flow.A),
                                                       B=flow.B)), g,
                   "velocities ten times the paper's"),
        StressCase("50-hours", Scene(duration=50.0, observe=Observe(diagram_every=0.1)), g,
                   "a 50 h run"),
        StressCase("asymmetric", Scene(flow=SurfaceFlow(A=flow.A, B=(6.0, -3.0, 2.0, 1.0))),
                   g, "B != 0, no mirror symmetry"),
        StressCase("one-cell-per-layer", paper, Grid(g.nx, 1, 1), "n_inner = n_surface = 1"),
    ]
    big = Grid(4000, 150, 100) if not quick else Grid(1000, 30, 20)
    cases.append(StressCase(
        "largest-grid", Scene(duration=0.02, observe=Observe(diagram_every=0.01, snapshots=())),
        big, f"{big.n:,} unknowns (10^6 in full mode), 0.02 h (72 s) simulated",
        run_baseline=False, whole_drum=True))
    return cases


def run_case(case: StressCase, scheme: str) -> dict:
    """One method-of-lines stress run; a dict of figures and the verdict ``passed``."""
    start = time.perf_counter()
    try:
        res = solve(case.scene, case.grid, scheme=scheme,
                    symmetry=False if case.whole_drum else None)
    except (IntegrationError, ValueError) as exc:
        return {"case": case.name, "method": scheme, "passed": False, "error": str(exc),
                "wall_s": time.perf_counter() - start}
    lo, hi = res.phi_range
    finite = bool(np.isfinite(lo) and np.isfinite(hi))
    drift = res.mass_drift if res.mass.size else 0.0
    bounded = SCHEMES[scheme].bounded
    slack = BOUND_SLACK * res.atol
    within = lo >= -slack and hi <= 1 + slack
    tight = None
    if bounded and finite and not within:
        def rerun(factor):
            return solve(case.scene, case.grid, scheme=scheme, rtol=res.rtol / factor,
                         atol=res.atol / factor,
                         symmetry=False if case.whole_drum else None).phi_range
        within, tight = integration_error_check(excursion(lo, hi), rerun)
    return {"case": case.name, "method": scheme, "n": res.stats["n"],
            "steps": res.stats["steps"], "wall_s": res.stats["wall_s"], "drift": drift,
            "phi_min": lo, "phi_max": hi, "bounded_scheme": bounded,
            "excursion_tight": tight,
            "passed": finite and drift <= DRIFT_BOUND and (within or not bounded),
            "error": ""}


def run_baseline_case(case: StressCase) -> dict:
    """The explicit baseline on a stress case: it finishes, or refuses at once saying why."""
    start = time.perf_counter()
    try:
        res = baseline.solve(case.scene, case.grid, max_steps=BASELINE_MAX_STEPS)
    except ValueError as exc:
        # A refusal is the right outcome when the step count is out of reach; it must say
        # how many steps and be immediate.
        refused = time.perf_counter() - start
        return {"case": case.name, "method": "baseline", "passed": refused < 5.0
                and "steps" in str(exc), "error": str(exc), "wall_s": refused}
    lo, hi = res.phi_range
    return {"case": case.name, "method": "baseline", "n": res.stats["n"],
            "steps": res.stats["steps"], "wall_s": res.stats["wall_s"],
            "drift": res.mass_drift, "phi_min": lo, "phi_max": hi, "bounded_scheme": True,
            "passed": bool(np.isfinite(lo) and np.isfinite(hi)), "error": ""}
