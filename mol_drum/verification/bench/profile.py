"""cProfile of one benchmark candidate, to see where a run spends its time."""

from __future__ import annotations

import cProfile
import io
import math
import pstats

from ..._checks import require_number
from ...model.scene import Scene
from .candidates import BASE_GRID, BASELINE, SOLVE_DEFAULTS, Candidate, ladder_grid
from .measure import run_candidate

__all__ = ["profile_candidate", "profiled_candidate"]


def profiled_candidate(nx: int, integrator: str = SOLVE_DEFAULTS["integrator"],
                       scheme: str | None = None, rtol: float | None = None) -> Candidate:
    """The candidate on the ladder grid nearest to ``nx`` axial cells (in powers of 2 from
    :data:`~.candidates.BASE_GRID`); the default scheme and rtol where not given, atol =
    1e-3 rtol; ``integrator="baseline"`` for the explicit baseline."""
    require_number("nx", nx, 1, integer=True)
    grid = ladder_grid(int(round(math.log2(nx / BASE_GRID.nx))))
    if integrator == BASELINE:
        return Candidate(BASELINE, "upwind", BASELINE, grid)
    rtol = rtol or SOLVE_DEFAULTS["rtol"]
    return Candidate("mol", scheme or SOLVE_DEFAULTS["scheme"], integrator, grid, rtol,
                     rtol * 1e-3)


def profile_candidate(cand: Candidate, scene: Scene | None = None, lines: int = 15) -> str:
    """Run ``cand`` under cProfile (default scene :meth:`Scene.paper`); returns a report:
    the wall time and the ``lines`` functions with the most time of their own."""
    prof = cProfile.Profile()
    prof.enable()
    _, wall, _, _ = run_candidate(cand, scene or Scene.paper())
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(lines)
    return f"profile of {cand.label}: {wall:.2f} s\n{s.getvalue()}"
