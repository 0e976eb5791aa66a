"""D from a record whose lamp flickers in the raw light: the row factors in the raw domain
(``Photometry(exposure="row", flicker="raw")``) against the signal-domain model of earlier
releases (``flicker="signal"``).

Usage: python validation/flicker.py [OUT] [--seeds N]

The truth is TRUTH (:mod:`mol_drum.verification.inverse_recovery`) for 1 h on a 230 x (8 + 6)
vanleer grid; each seed's record is :func:`mol_drum.inverse.synthetic.raw_camera_diagram`
(background 0.85, tracer 0.15 of full scale, lamp drifting 3 % over the hour and flickering
1 % per frame, noise 0.035 on the raw light, read with invert); the fit frees D (with D_r^s
tied) and A_1 from 30 and 20 without polish, on the truth's grid and scheme: the camera
model is under test here, not the grid (the default fit grid adds its own +0.44 mm^2/h on
this record). The same seed's record without the lamp (drift and flicker 0) fitted with one
exposure is the reference: its D carries the noise draw, so ``shift`` (D - D_reference) is
what the lamp and the camera model do. Prints one line per seed and model, and the mean shift and
bias (D - truth) in mm^2/h, in % and in units of the reported sd; writes OUT/flicker.csv
(default OUT: validation/).
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mol_drum import Grid, solve  # noqa: E402
from mol_drum.inverse import Photometry, fit  # noqa: E402
from mol_drum.inverse.synthetic import raw_camera_diagram  # noqa: E402
from mol_drum.numerics.method import Solver  # noqa: E402
from mol_drum.verification.inverse_recovery import TRUTH  # noqa: E402

D = "diffusion.surface_axial"
START = TRUTH.replace(**{D: 30.0, "diffusion.surface_radial": 30.0, "flow.A[0]": 20.0})
MODELS = {"reference": Photometry(blur_mm=1.5),
          "raw": Photometry(blur_mm=1.5, exposure="row", flicker="raw"),
          "signal": Photometry(blur_mm=1.5, exposure="row", flicker="signal"),
          "uniform": Photometry(blur_mm=1.5)}


GRID, SOLVER = Grid(230, 8, 6), Solver(scheme="vanleer")


def truth_run():
    return solve(TRUTH.replace(duration=1.0), GRID, solver=SOLVER)


def fit_d(data, photometry):
    """(D, its sd) of the two-parameter fit of ``data``."""
    res = fit(data, START, free=(D, "flow.A[0]"), start="scene", polish=None,
              photometry=photometry, grid=GRID, solver=SOLVER)
    return res.values[D], res.stderr[D]


def study(seeds, run=None):
    """Rows (seed, model, D, sd, shift, bias) for the seeds; model "reference" is the
    record without the lamp, "uniform" the flickering record with one exposure."""
    run = truth_run() if run is None else run
    rows = []
    for seed in seeds:
        ref = fit_d(raw_camera_diagram(run, seed=seed, drift=0.0, flicker=0.0),
                    MODELS["reference"])
        lit = raw_camera_diagram(run, seed=seed)
        for name, photometry in MODELS.items():
            d, sd = ref if name == "reference" else fit_d(lit, photometry)
            rows.append({"seed": seed, "model": name, "D": d, "sd": sd,
                         "shift": d - ref[0], "bias": d - TRUTH.diffusion.surface_axial})
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/flicker.py")
    p.add_argument("out", nargs="?", default=str(ROOT / "validation"))
    p.add_argument("--seeds", type=int, default=6)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = study(range(1, args.seeds + 1))
    for r in rows:
        print(f"seed {r['seed']}  {r['model']:9s}  D {r['D']:.3f} +- {r['sd']:.3f}  "
              f"shift {r['shift']:+.3f}  bias {r['bias']:+.3f}")
    truth = TRUTH.diffusion.surface_axial
    print(f"over {args.seeds} seeds (truth D = {truth} mm^2/h):")
    for name in MODELS:
        sel = [r for r in rows if r["model"] == name]
        sd = np.mean([r["sd"] for r in sel])
        shift = np.mean([r["shift"] for r in sel])
        bias = np.mean([r["bias"] for r in sel])
        print(f"  {name:9s}  mean shift {shift:+.3f} mm^2/h ({100 * shift / truth:+.2f} %, "
              f"{shift / sd:+.2f} sd)  mean bias {bias:+.3f} ({100 * bias / truth:+.2f} %, "
              f"{bias / sd:+.2f} sd)  sd {sd:.3f}")
    with open(out / "flicker.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out / 'flicker.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
