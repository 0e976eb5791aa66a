"""The figures behind mol_drum's defaults and the README's scheme and integrator tables.

``python -m mol_drum.bench defaults`` (or ``python validation/defaults.py``) prints, for each
scheme, the diagram and 5 h field errors of the paper scene against the benchmark reference
on the ladder base 345 x (16 + 12) and on candidate default grids (among them mol_drum's
default, :data:`~mol_drum.numerics.grid.DEFAULT_GRID`), the phi range for top-hat pulses on
the default grid, and the tracer drift of every CVODE configuration and scipy BDF. Timings
are medians of three runs; compare them only within one run.
"""

from __future__ import annotations

import numpy as np

from ...model.params import Pulses
from ...model.scene import Scene
from ...numerics.grid import DEFAULT_GRID, Grid
from ...numerics.schemes import SCHEMES
from ...run.solve import solve
from .candidates import BASE_GRID, CVODE_SOLVERS
from .reference import load_reference, score

__all__ = ["defaults", "GRIDS", "HIGH_RESOLUTION"]

#: The grids compared: the ladder base, then candidate default grids.
GRIDS = (BASE_GRID, Grid(552, 26, 20), DEFAULT_GRID, Grid(690, 32, 24))
#: The schemes also run on the finer grids.
HIGH_RESOLUTION = ("vanleer", "kappa")


def _errors(scene, grid, scheme, ref):
    """Diagram and field errors against ``ref`` and the median wall time (s) of 3 solves."""
    times = []
    for _ in range(3):
        res = solve(scene, grid, scheme=scheme)
        times.append(res.stats["wall_s"])
    s = score(res, res.r_faces, res.x_faces, ref)
    return s["diagram_error"], s["field_error"], float(np.median(times))


def defaults(reference_path) -> int:
    """Print the three tables (see the module docstring); returns 0."""
    ref = load_reference(reference_path)
    paper = Scene.paper()
    solve(Scene(duration=0.1), Grid(10, 2, 2))            # warm-up
    print("scheme   grid             diagram  field    median wall (s)")
    for grid in GRIDS:
        for scheme in sorted(SCHEMES):
            if grid != BASE_GRID and scheme not in HIGH_RESOLUTION:
                continue
            d, f, t = _errors(paper, grid, scheme, ref)
            print(f"{scheme:8s} {grid.nx}x({grid.n_inner}+{grid.n_surface})  "
                  f"{100 * d:6.2f} % {100 * f:6.1f} %  {t:6.2f}")
    print("\ntop-hat pulses (edge 0), default grid: phi range")
    for scheme in sorted(SCHEMES):
        lo, hi = solve(Scene(initial=Pulses(edge=0.0)), scheme=scheme).phi_range
        print(f"  {scheme:8s} [{lo:.3g}, {hi:.4g}]")
    print("\nintegrators, defaults otherwise: median wall (s), steps, tracer drift")
    for name in (*CVODE_SOLVERS, "scipy-bdf"):
        runs = [solve(integrator=name) for _ in range(3)]
        res = runs[-1]
        print(f"  {name:13s} {np.median([r.stats['wall_s'] for r in runs]):6.2f}  "
              f"{res.stats['steps']:5d}  {res.mass_drift:.1e}")
    return 0
