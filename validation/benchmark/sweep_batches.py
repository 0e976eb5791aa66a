"""A sweep point by point against the same sweep in batches through solve_many (issue 25
item 3): ratios in the same round, medians over the rounds.

Usage: python validation/benchmark/sweep_batches.py [OUT] [--rounds N] [--points P]
       [--batches 4 8 16] [--grids fit 1mm] [--workers W]

For each grid (``fit``: 172 x (6 + 4), ``1mm``: 345 x (16 + 12), ``default``: 600 x
(28 + 21); the default scheme rational3, the paper scene at P values of D, 5 h, half
drum), the sweep serially point by point and with ``batch=k`` (CPU time of this process),
then on a process pool of W workers point by point and with the batch that spreads the
points evenly over the workers (wall time). Writes OUT/sweep_batches.csv and .png.
"""

import argparse
import concurrent.futures as cf
import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from mol_drum import Grid, Scene  # noqa: E402
from mol_drum.batch import sweep  # noqa: E402

GRIDS = {"fit": Grid(172, 6, 4), "1mm": Grid(345, 16, 12), "default": Grid(600, 28, 21)}


def _timed(fn, clock):
    start = clock()
    out = fn()
    return clock() - start, out


def run(rounds, points, batches, grids, workers):
    scene = Scene.paper()
    vary = {"diffusion.surface_axial": list(np.linspace(20.0, 40.0, points))}
    rows = []
    pool = cf.ProcessPoolExecutor(workers) if workers > 1 else None
    try:
        for name in grids:
            grid = GRIDS[name]
            sweep(scene.replace(duration=0.2), vary, grid)          # warm the imports
            spread = -(-points // workers)
            cases = [("serial", None, None, time.process_time),
                     *[("serial", k, None, time.process_time) for k in batches]]
            if pool is not None:
                cases += [(f"pool {workers}", None, pool, time.perf_counter),
                          (f"pool {workers}", spread, pool, time.perf_counter)]
            times = {c[:2]: [] for c in cases}
            diff = {}
            for _ in range(rounds):
                ref = None
                for engine, k, executor, clock in cases:
                    t, s = _timed(lambda: sweep(scene, vary, grid, batch=k, executor=executor),
                                  clock)
                    times[engine, k].append(t)
                    mix = s.observed["surface_mixing"]
                    if k is None and engine == "serial":
                        ref = mix
                    diff[engine, k] = float(np.max(np.abs(mix - ref) / np.abs(ref)))
            for engine, k, _, _ in cases:
                base = times[engine, None]
                row = {"grid": name, "cells": grid.nx * (grid.n_inner + grid.n_surface),
                       "engine": engine, "batch": k or 1, "points": points,
                       "time_s": statistics.median(times[engine, k]),
                       "ratio_to_point_by_point": statistics.median(
                           a / b for a, b in zip(times[engine, k], base)),
                       "largest_relative_difference": diff[engine, k]}
                rows.append(row)
                print(f"{name:8s} {engine:7s} batch {row['batch']:3d}: {row['time_s']:7.2f} s = "
                      f"{row['ratio_to_point_by_point']:.2f} x point by point; surface_mixing "
                      f"within {row['largest_relative_difference']:.1e}", flush=True)
    finally:
        if pool is not None:
            pool.shutdown()
    return rows


def _figure(rows):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for (grid, engine) in dict.fromkeys((r["grid"], r["engine"]) for r in rows):
        sel = [r for r in rows if r["grid"] == grid and r["engine"] == engine]
        ax.semilogx([r["batch"] for r in sel], [r["ratio_to_point_by_point"] for r in sel],
                    "o-", label=f"{grid}, {engine}")
    ax.axhline(1, color="grey", ls=":")
    ax.set(xlabel="points per batch", ylabel="time / point by point")
    ax.legend(fontsize=8)
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/benchmark/sweep_batches.py")
    p.add_argument("out", nargs="?", default=str(HERE / "2026-12-24_sweep_batches"))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--points", type=int, default=16)
    p.add_argument("--batches", nargs="+", type=int, default=[4, 8, 16])
    p.add_argument("--grids", nargs="+", default=["fit", "1mm"], choices=list(GRIDS))
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open("/proc/loadavg") as f:
        print(f"load before: {f.read().split()[:3]}")
    rows = run(args.rounds, args.points, args.batches, args.grids, args.workers)
    keys = list(rows[0])
    with open(out / "sweep_batches.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)
    _figure(rows).savefig(out / "sweep_batches.png", dpi=120)
    with open("/proc/loadavg") as f:
        print(f"load after: {f.read().split()[:3]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
