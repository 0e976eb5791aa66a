"""The figures behind mol_drum's defaults and the README's scheme and integrator tables.

Run from the repository root (needs the committed benchmark reference)::

    python validation/defaults.py

Prints, for each scheme, the diagram and 5 h field errors of the paper scene against
``validation/benchmark/reference.npz`` on 345 x (16 + 12) and on candidate default grids,
the phi range for top-hat pulses on the default grid, and the tracer drift of every CVODE
configuration. Timings are medians of three runs; compare them only within one run.
"""

import numpy as np

import mol_drum as md
from mol_drum import Pulses, Scene
from mol_drum.verification import bench

REFERENCE = "validation/benchmark/reference.npz"


def errors(scene, grid, scheme, ref):
    times = []
    for _ in range(3):
        res = md.solve(scene, grid, scheme=scheme)
        times.append(res.stats["wall_s"])
    s = bench.score(res, res.r_faces, res.x_faces, ref)
    return s["diagram_error"], s["field_error"], float(np.median(times))


def main():
    ref = bench.load_reference(REFERENCE)
    paper = Scene.paper()
    md.solve(Scene(duration=0.1), md.Grid(10, 2, 2))            # warm-up
    print("scheme   grid             diagram  field    median wall (s)")
    for grid in (md.Grid(345, 16, 12), md.Grid(552, 26, 20), md.Grid(600, 28, 21),
                 md.Grid(690, 32, 24)):
        for scheme in sorted(md.SCHEMES):
            if grid.nx != 345 and scheme not in ("vanleer", "kappa"):
                continue
            d, f, t = errors(paper, grid, scheme, ref)
            print(f"{scheme:8s} {grid.nx}x({grid.n_inner}+{grid.n_surface})  "
                  f"{100 * d:6.2f} % {100 * f:6.1f} %  {t:6.2f}")
    print("\ntop-hat pulses (edge 0), default grid: phi range")
    for scheme in sorted(md.SCHEMES):
        lo, hi = md.solve(Scene(initial=Pulses(edge=0.0)), scheme=scheme).phi_range
        print(f"  {scheme:8s} [{lo:.3g}, {hi:.4g}]")
    print("\nintegrators, defaults otherwise: median wall (s), steps, tracer drift")
    for name in ("cvode", "cvode-gmres", "cvode-band", "cvode-sparse", "scipy-bdf"):
        times = [md.solve(integrator=name).stats["wall_s"] for _ in range(2)]
        res = md.solve(integrator=name)
        times.append(res.stats["wall_s"])
        print(f"  {name:13s} {np.median(times):6.2f}  {res.stats['steps']:5d}  "
              f"{res.mass_drift:.1e}")


if __name__ == "__main__":
    main()
