"""Coverage of the fit's error bars over replicate camera-file experiments.

Usage: python validation/coverage.py [OUT] [--replicates N] [--workers W]

Prints the share of fitted parameters within 1 and 2 reported sd of the truth, per
parameter and over all, with the corrected error bars and with the independent-pixel ones;
writes OUT/coverage.csv (every replicate and parameter), OUT/coverage_summary.csv and
OUT/coverage.png (default OUT: validation/). The experiments are
:mod:`mol_drum.verification.coverage` (truth on the default grid, own camera, noise
up-sampled with Pillow's bicubic filter, 8-bit JPEG).
"""

import argparse
import csv
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mol_drum.verification.coverage import coverage_study  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/coverage.py")
    p.add_argument("out", nargs="?", default=str(ROOT / "validation"))
    p.add_argument("--replicates", type=int, default=8)
    p.add_argument("--workers", type=int, default=0, help="processes for the Jacobians")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.workers > 0:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.workers) as pool:
            table, cov = coverage_study(args.replicates, executor=pool)
    else:
        table, cov = coverage_study(args.replicates)
    fields = ["seed", "parameter", "true", "fitted", "stderr", "stderr_independent", "z",
              "z_independent"]
    with open(out / "coverage.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fields)
        w.writeheader()
        w.writerows({k: r[k] for k in fields} for r in table)
    keys = ["n", "within1", "within2", "within1_independent", "within2_independent"]
    with open(out / "coverage_summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["parameter"] + keys)
        for name, row in cov.items():
            w.writerow([name] + [row[k] for k in keys])
    print(f"{'parameter':28s} {'n':>3s}  within 1 sd  within 2 sd   (independent pixels)")
    for name, row in cov.items():
        print(f"{name:28s} {row['n']:3d}  {100 * row['within1']:9.0f} %  "
              f"{100 * row['within2']:9.0f} %   ({100 * row['within1_independent']:.0f} %, "
              f"{100 * row['within2_independent']:.0f} %)")
    _figure(cov).savefig(out / "coverage.png", dpi=120)
    a = cov["all"]
    ok = 0.60 <= a["within1"] <= 0.76 and a["within2"] >= 0.90
    print(f"acceptance (60-76 % within 1 sd, >= 90 % within 2 sd): {'PASS' if ok else 'FAIL'}")
    return 0


def _figure(cov):
    import numpy as np
    from matplotlib.figure import Figure

    names = list(cov)
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax = fig.subplots()
    k = np.arange(len(names))
    for off, key, label in ((-0.3, "within1_independent", "1 sd, independent pixels"),
                            (-0.1, "within1", "1 sd, corrected"),
                            (0.1, "within2_independent", "2 sd, independent pixels"),
                            (0.3, "within2", "2 sd, corrected")):
        ax.bar(k + off, [100 * cov[n][key] for n in names], 0.2, label=label)
    ax.axhline(68.3, color="k", lw=0.8, ls="--")
    ax.axhline(95.4, color="k", lw=0.8, ls=":")
    ax.set_xticks(k, [n.split(".")[-1] for n in names], rotation=45, ha="right")
    ax.set_ylabel("share within (%)")
    ax.set_title(f"coverage over {cov['all']['n']} fitted values (dashed 68 %, dotted 95 %)",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    return fig


if __name__ == "__main__":
    raise SystemExit(main())
