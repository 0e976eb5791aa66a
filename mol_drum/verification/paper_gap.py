"""What would make the paper's naive variance-slope estimate read 82 mm^2/h when D is 30?

The paper measured D ~ 82 mm^2/h from the growth of the pulse variances and simulated with
D = 30 because that looked right. This script holds the model's surface D at 30 and changes
one other parameter at a time, solves, and applies the paper's analysis to the model's own
surface diagram (:func:`mol_drum.analysis.diffusivity.paper_estimates`, 3-30 min): the naive
estimate and the strain-corrected one. What reads 82 is what could have misled the paper.

    python -m mol_drum.verification.paper_gap [OUT.csv] [--grid NX,NI,NS]
"""

from __future__ import annotations

import argparse
import time

from ..analysis.diagram import Diagram
from ..analysis.diffusivity import paper_estimates
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..run.solve import solve

__all__ = ["VARIANTS", "gap_table", "main"]

#: (label, changes to Scene.paper(), analysis window in h or None for 3-30 min);
#: D_x^s = D_r^s = 30 unless a change says otherwise.
VARIANTS = (
    ("paper scene", {}, None),
    ("A x 0.5", {"flow.A": (10.0, 3.0, 1.5, 0.75)}, None),
    ("A x 2", {"flow.A": (40.0, 12.0, 6.0, 3.0)}, None),
    ("D_r^s = 3", {"diffusion.surface_radial": 3.0}, None),
    ("D_r^s = 300", {"diffusion.surface_radial": 300.0}, None),
    ("h = 1.5 mm", {"geometry.surface_thickness": 1.5}, None),
    ("h = 8 mm", {"geometry.surface_thickness": 8.0}, None),
    ("D^i = 2 (both directions)", {"diffusion.inner_axial": 2.0, "diffusion.inner_radial": 2.0},
     None),
    ("D^i = 30 (both directions)", {"diffusion.inner_axial": 30.0,
                                    "diffusion.inner_radial": 30.0}, None),
    ("D^i_r = 30 only", {"diffusion.inner_radial": 30.0}, None),
    ("pulse width 10 mm", {"initial.width": 10.0}, None),
    ("paper scene, 3 min-1.5 h", {}, (0.05, 1.5)),
    ("D^i = 30, 3 min-1.5 h", {"diffusion.inner_axial": 30.0,
                               "diffusion.inner_radial": 30.0}, (0.05, 1.5)),
    ("D^i = 100 (both directions)", {"diffusion.inner_axial": 100.0,
                                     "diffusion.inner_radial": 100.0}, None),
    ("D_x^s = D_r^s = 90", {"diffusion.surface_axial": 90.0,
                            "diffusion.surface_radial": 90.0}, None),
)


def gap_table(grid: Grid = Grid(345, 16, 12), variants=VARIANTS) -> list[dict]:
    """One row per variant: label, naive D and strain-corrected D (mm^2/h), A1 (mm/h)."""
    rows = []
    for label, changes, window in variants:
        scene = Scene.paper().replace(**changes)
        start = time.perf_counter()
        est = paper_estimates(Diagram.from_result(solve(scene, grid, scheme="vanleer")),
                              **({"window_h": window} if window else {}))
        rows.append({"variant": label, "D_naive": est.diffusivity.naive,
                     "D_corrected": est.diffusivity.corrected,
                     "A1_tracked": float(est.velocity.A[0]),
                     "seconds": time.perf_counter() - start})
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mol_drum.verification.paper_gap",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", nargs="?", help="also write the table to this CSV")
    parser.add_argument("--grid", default="345,16,12", metavar="NX,NI,NS")
    args = parser.parse_args(argv)
    grid = Grid(*(int(v) for v in args.grid.split(",")))
    rows = gap_table(grid)
    print(f"paper's analysis of the model's surface diagram, D_x^s = 30 mm^2/h, "
          f"{grid.nx}x({grid.n_inner}+{grid.n_surface}) vanleer")
    print(f"{'variant':30s} {'D naive':>8s} {'D corr.':>8s} {'A1':>7s}")
    for r in rows:
        print(f"{r['variant']:30s} {r['D_naive']:8.1f} {r['D_corrected']:8.1f} "
              f"{r['A1_tracked']:7.2f}")
    if args.out:
        lines = ["variant,D_naive_mm2_per_h,D_corrected_mm2_per_h,A1_tracked_mm_per_h"]
        lines += [f"{r['variant']},{r['D_naive']!r},{r['D_corrected']!r},{r['A1_tracked']!r}"
                  for r in rows]
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
