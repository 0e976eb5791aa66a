"""The posterior by importance sampling on the 12-parameter recovery fit: wall time, effective
draws and the time 4,000 effective draws take, against the 5 min target.

Usage: PYTHONPATH=. python validation/benchmark/posterior_importance.py [OUT] [--draws N]
       [--workers K] [--seed S]

The fit is validation/benchmark/posterior_cost.py's (D, A_1..4, B_1..4, the thickness, offset
and gain; the posterior on the fit grade, 172 x (6 + 4) kappa). ``FitResult.sample(
method="importance", n_draws=N)`` on a process pool of K workers (default 2). Writes
``OUT/posterior_importance.csv`` (one row: wall time, solves, s per solve, effective draws,
their share, the largest weight, the time to 4,000 effective draws, the load) and
``OUT/posterior_importance_sd.csv`` (per parameter: the posterior sd over the fit's
statistical sd, the median's offset in fit sd), and ``OUT/posterior_importance.png``.
"""

import argparse
import csv
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

from posterior_cost import TARGET_DRAWS, recovery_fit  # noqa: E402

TARGET_S = 300.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=str(HERE / "posterior"))
    ap.add_argument("--draws", type=int, default=4000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = recovery_fit()
    print(f"recovery fit: {len(res.values)} parameters, {time.perf_counter() - t0:.1f} s "
          f"(load {load0:.1f})", flush=True)
    with ProcessPoolExecutor(args.workers) as pool, warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always", RuntimeWarning)
        post = res.sample(method="importance", n_draws=args.draws, executor=pool,
                          seed=args.seed)
    print(post.summary())
    per_effective = post.wall_s / post.n_effective
    row = {"draws": args.draws, "workers": args.workers, "wall_s": round(post.wall_s, 1),
           "solves": post.n_evaluations,
           "s_per_solve": round(post.seconds_per_evaluation, 4),
           "n_effective": round(post.n_effective, 1),
           "efficiency": round(post.n_effective / args.draws, 3),
           "largest_weight": round(float(post.weights.max()), 5),
           "s_for_4000_effective": round(TARGET_DRAWS * per_effective, 1),
           "target_s": TARGET_S, "warnings": len(w), "load_before": round(load0, 2),
           "load_after": round(os.getloadavg()[0], 2)}
    sd_rows = [{"parameter": n, "sd_over_fit_sd": round(post.sd[n] / post.fit_stderr[n], 4),
                "median_offset_in_fit_sd": round((post.intervals[n][50.0]
                                                  - post.fit_values[n]) / post.fit_stderr[n],
                                                 4)} for n in post.names]
    for path, rows in ((out / "posterior_importance.csv", [row]),
                       (out / "posterior_importance_sd.csv", sd_rows)):
        with open(path, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
    print(row)
    _figure(out, row, sd_rows)
    return 0


def _figure(out, row, sd_rows):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    a, b = fig.subplots(1, 2)
    a.bar(["measured", f"{TARGET_DRAWS} effective\n(scaled)", "target"],
          [row["wall_s"] / 60, row["s_for_4000_effective"] / 60, TARGET_S / 60],
          color=["0.5", "C0", "C2"])
    a.set_ylabel("wall time (min)")
    a.set_title(f"{row['draws']} draws, {row['n_effective']:.0f} effective, "
                f"{row['workers']} workers, load {row['load_before']:.1f}", fontsize=9)
    b.barh([r["parameter"].split(".")[-1] for r in sd_rows],
           [r["sd_over_fit_sd"] for r in sd_rows], color="0.5")
    b.axvline(1.0, color="k", lw=0.8)
    b.set_xlabel("posterior sd / fit's statistical sd")
    fig.savefig(out / "posterior_importance.png", dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
