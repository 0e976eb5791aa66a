"""Wall time of a 16-point sweep with 1 and 2 workers (process pool, dask LocalCluster),
the per-task overhead of each engine, and a paper estimate for 1000 points on 100 cores.

    PYTHONPATH=. nice python validation/benchmark/sweep_scaling.py [--repeats 3]
        [--grid 345,16,12] [--out validation/benchmark]

Writes sweep_scaling.csv (one row per engine and repeat) and sweep_scaling.png into --out,
prints the medians and the machine load (``os.getloadavg``): the figures of a shared machine
are only meaningful with it.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import os
import platform
import time
from pathlib import Path

import numpy as np

from mol_drum import Grid, Scene
from mol_drum.batch import map_ordered, sweep

VARY = {"diffusion.surface_axial": [20.0, 30.0, 40.0, 50.0],
        "geometry.surface_thickness": [2.5, 3.6, 4.5, 5.5]}
WARM = {"diffusion.surface_axial": [20.0, 30.0]}


def _nothing(x):
    return x


def _engines(workers):
    """name -> (factory returning (executor, closer))."""
    def pool(n):
        def make():
            ex = cf.ProcessPoolExecutor(n)
            return ex, ex.shutdown
        return make

    def dask(n):
        def make():
            from distributed import Client, LocalCluster
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)

            def close():
                client.close()
                cluster.close()
            return client.get_executor(pure=False), close
        return make

    out = {"serial": lambda: (None, lambda: None)}
    for n in workers:
        out[f"pool-{n}"] = pool(n)
    for n in workers:
        out[f"dask-{n}"] = dask(n)
    return out


def measure(grid: Grid, repeats: int, workers=(1, 2), n_trivial: int = 200) -> list[dict]:
    scene = Scene.paper()
    rows = []
    for name, make in _engines(workers).items():
        t0 = time.perf_counter()
        executor, close = make()
        start_s = time.perf_counter() - t0
        try:
            sweep(scene, WARM, grid, executor=executor)          # workers import and warm up
            t0 = time.perf_counter()
            map_ordered(_nothing, range(n_trivial), executor)
            per_task_ms = 1e3 * (time.perf_counter() - t0) / n_trivial
            for rep in range(repeats):
                load = os.getloadavg()[0]
                s = sweep(scene, VARY, grid, executor=executor)
                assert not s.errors, s.errors
                solve_s = float(np.sum(s.observed["wall_s"]))
                cpu_s = float(np.sum(s.observed["cpu_s"]))
                rows.append({"engine": name, "repeat": rep, "points": len(s),
                             "wall_s": s.stats["wall_s"], "sum_solve_s": solve_s,
                             "sum_cpu_s": cpu_s, "cores_used": cpu_s / s.stats["wall_s"],
                             "engine_start_s": start_s, "trivial_task_ms": per_task_ms,
                             "load1": load})
                print(f"{name:8s} rep {rep}: sweep {s.stats['wall_s']:6.2f} s, sum of "
                      f"solves {solve_s:6.2f} s wall, {cpu_s:6.2f} s CPU, start "
                      f"{start_s:5.2f} s, trivial task {per_task_ms:6.2f} ms, load {load:.2f}",
                      flush=True)
        finally:
            close()
    return rows


def summarise(rows: list[dict]) -> dict:
    out = {}
    for name in dict.fromkeys(r["engine"] for r in rows):
        rs = [r for r in rows if r["engine"] == name]
        out[name] = {k: float(np.median([r[k] for r in rs]))
                     for k in ("wall_s", "sum_solve_s", "sum_cpu_s", "cores_used",
                               "engine_start_s", "trivial_task_ms", "load1")}
    return out


def estimate(summary: dict, n_points: int = 1000, cores: int = 100) -> str:
    """On paper: rounds of solves plus the per-task cost, from the measured medians.

    A solve costs its CPU time on an unloaded core (the median over engines of the sum of
    CPU times, per point); the per-task cost is dask's, measured on trivial tasks.
    """
    n = len(VARY["diffusion.surface_axial"]) * len(VARY["geometry.surface_thickness"])
    t_solve = float(np.median([s["sum_cpu_s"] for s in summary.values()])) / n
    c_task = summary["dask-1"]["trivial_task_ms"] / 1e3 if "dask-1" in summary else 0.007
    rounds = -(-n_points // cores)
    ideal = rounds * t_solve
    pessimistic = ideal + n_points * c_task      # if the scheduler's cost did not overlap
    return (f"{n_points} points on {cores} cores: {rounds} rounds x {t_solve:.2f} s per solve "
            f"= {ideal:.1f} s, + {n_points} tasks x {1e3 * c_task:.1f} ms per task if not "
            f"overlapped = {pessimistic:.1f} s, plus the cluster's start; serial it would be "
            f"{n_points * t_solve:.0f} s")


def plot(summary: dict, path: Path, title: str) -> None:
    from matplotlib.figure import Figure
    names = list(summary)
    colours = ["0.5" if n == "serial" else "C0" if n.startswith("pool") else "C1"
               for n in names]
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    walls = [summary[n]["wall_s"] for n in names]
    ax.bar(names, walls, color=colours)
    ax.axhline(summary["serial"]["sum_cpu_s"], color="k", ls="--", lw=1,
               label="CPU time of the 16 solves (serial)")
    for k, w in enumerate(walls):
        ax.text(k, w, f"{w:.1f} s", ha="center", va="bottom", fontsize=8)
    ax.set_ylabel("wall time of the 16-point sweep (s, median)")
    ax.legend(fontsize=8)
    cores = [summary[n]["cores_used"] for n in names]
    bx.bar(names, cores, color=colours)
    for k, c in enumerate(cores):
        bx.text(k, c, f"{c:.2f}", ha="center", va="bottom", fontsize=8)
    bx.set_ylabel("cores used = CPU time of the solves / wall")
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--grid", default="345,16,12", help="NX,NI,NS (default the 1 mm grid)")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent))
    args = p.parse_args(argv)
    grid = Grid(*(int(v) for v in args.grid.split(",")))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"16-point sweep of the paper scene (5 h) on {grid}; {os.cpu_count()} cores, "
          f"{platform.platform()}; load {os.getloadavg()}")
    rows = measure(grid, args.repeats)
    with (out / "sweep_scaling.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = summarise(rows)
    print("\nmedians:")
    for name, s in summary.items():
        speedup = summary["serial"]["wall_s"] / s["wall_s"]
        print(f"  {name:8s} sweep {s['wall_s']:6.2f} s (x{speedup:4.2f} of serial), sum of "
              f"solves {s['sum_solve_s']:6.2f} s wall, {s['sum_cpu_s']:6.2f} s CPU, cores used "
              f"{s['cores_used']:4.2f}, engine start {s['engine_start_s']:5.2f} s, "
              f"trivial task {s['trivial_task_ms']:6.2f} ms, load {s['load1']:.2f}")
    print(estimate(summary))
    plot(summary, out / "sweep_scaling.png",
         f"{grid.nx}x({grid.n_inner}+{grid.n_surface}), 5 h, {os.cpu_count()} cores, "
         f"median load {np.median([r['load1'] for r in rows]):.1f}")
    print(f"wrote {out / 'sweep_scaling.csv'} and {out / 'sweep_scaling.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
