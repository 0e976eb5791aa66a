"""dask at parity: a 16-point sweep on 2 dask workers against a process pool of 2.

    PYTHONPATH=. python validation/benchmark/dask_parity.py [--repeats 3] [--grid 345,16,12]
        [--engines pool dask-defaults dask-tuned dask-processes] [--out validation/benchmark]

Engines, all with 2 single-threaded workers and open at the same time, run the sweep in
turn (pool, dask-defaults, dask-tuned, dask-processes, pool, ...):

- ``pool``: ``ProcessPoolExecutor(2)``;
- ``dask-defaults``: a ``LocalCluster`` with dask's own configuration (what mol_drum started
  before ``mol_drum.batch.dask``);
- ``dask-tuned``: ``open_executor(dask="local", workers=2)``, i.e. ``local_cluster`` with
  ``WORKER_CONFIG`` plus the worker plugin;
- ``dask-processes``: a ``dask scheduler`` and a ``dask worker --nworkers 2 --nthreads 1``
  started as separate processes on 127.0.0.1, reached by ``open_executor(dask=ADDRESS)``.

Per sweep: its wall time, the summed CPU time of the solves as the workers measured it
(process time, so a worker's other threads count while a solve runs), and for the dask
engines the CPU time of each worker thread over the sweep (psutil); per engine the cost of
a trivial task (200 ``map_ordered`` round trips). Prints medians and the ratios to ``pool``,
and an estimate of points per hour on a 100-core cluster; writes ``dask_parity.csv`` and
``dask_parity.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import csv
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from mol_drum import Grid, Scene
from mol_drum.batch import map_ordered, open_executor, sweep

VARY = {"diffusion.surface_axial": [20.0, 30.0, 40.0, 50.0],
        "geometry.surface_thickness": [2.5, 3.6, 4.5, 5.5]}
WARM = {"diffusion.surface_axial": [20.0, 30.0]}
ENGINES = ("pool", "dask-defaults", "dask-tuned", "dask-processes")


def _nothing(x):
    return x


def _thread_cpu():
    """On a worker: CPU seconds per thread, the event loop's thread named 'loop'."""
    import psutil

    names = {t.native_id: t.name for t in threading.enumerate()}
    out = {}
    for t in psutil.Process().threads():
        name = names.get(t.id, "other")
        kind = "loop" if name == "MainThread" else "task" if "Dask-Default" in name else "other"
        out[kind] = out.get(kind, 0.0) + t.user_time + t.system_time
    return out


@contextlib.contextmanager
def _separate_processes():
    """A dask scheduler and a 2-process worker on loopback; yields the address."""
    import tempfile

    cli = [str(Path(sys.executable).with_name("dask"))]
    with tempfile.TemporaryDirectory() as tmp:
        info = Path(tmp) / "scheduler.json"
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
        quiet = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs = [subprocess.Popen(cli + ["scheduler", "--host", "127.0.0.1", "--port", "0",
                                         "--no-dashboard", "--scheduler-file", str(info)],
                                  **quiet)]
        try:
            while not info.exists() or not info.read_text().strip():
                time.sleep(0.2)
            address = json.loads(info.read_text())["address"]
            procs.append(subprocess.Popen(cli + ["worker", address, "--nworkers", "2",
                                                 "--nthreads", "1", "--host", "127.0.0.1",
                                                 "--no-dashboard"], **quiet))
            from distributed import Client
            with Client(address, timeout=60) as c:
                c.wait_for_workers(2, timeout=120)
            yield address
        finally:
            for p in reversed(procs):
                p.terminate()
                p.wait(timeout=30)


def _open(name, stack):
    """(executor, client or None) of an engine, closed with ``stack``."""
    if name == "pool":
        return stack.enter_context(cf.ProcessPoolExecutor(2)), None
    from distributed import Client, LocalCluster
    if name == "dask-defaults":
        cluster = stack.enter_context(LocalCluster(n_workers=2, threads_per_worker=1,
                                                   processes=True, dashboard_address=None))
        client = stack.enter_context(Client(cluster))
        return client.get_executor(pure=False), client
    address = "local" if name == "dask-tuned" else stack.enter_context(_separate_processes())
    executor = stack.enter_context(open_executor(workers=2, dask=address))
    return executor, executor._client


def _write(rows, path):
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def measure(grid, repeats, engines, csv_path):
    scene = Scene.paper()
    rows = []
    with contextlib.ExitStack() as stack:
        opened = {}
        for name in engines:
            executor, client = _open(name, stack)
            sweep(scene, WARM, grid, executor=executor)
            t0 = time.perf_counter()
            map_ordered(_nothing, range(200), executor)
            opened[name] = (executor, client, 1e3 * (time.perf_counter() - t0) / 200)
        for rep in range(repeats):
            for name, (executor, client, task_ms) in opened.items():
                before = client.run(_thread_cpu) if client else None
                load = os.getloadavg()[0]
                s = sweep(scene, VARY, grid, executor=executor)
                assert not s.errors, s.errors
                threads = {}
                if client:
                    for addr, after in client.run(_thread_cpu).items():
                        for k, v in after.items():
                            threads[k] = threads.get(k, 0.0) + v - before[addr].get(k, 0.0)
                cpu = float(np.sum(s.observed["cpu_s"]))
                rows.append({"engine": name, "repeat": rep, "points": len(s),
                             "wall_s": s.stats["wall_s"], "sum_cpu_s": cpu,
                             "loop_thread_cpu_s": threads.get("loop", float("nan")),
                             "task_thread_cpu_s": threads.get("task", float("nan")),
                             "trivial_task_ms": task_ms, "load1": load})
                print(f"{name:15s} rep {rep}: sweep {s.stats['wall_s']:6.2f} s, solves "
                      f"{cpu:6.2f} s CPU, loop thread {threads.get('loop', 0):5.2f} s, "
                      f"load {load:.1f}", flush=True)
                _write(rows, csv_path)                     # as it goes
    return rows


def summarise(rows):
    out = {}
    for name in dict.fromkeys(r["engine"] for r in rows):
        rs = [r for r in rows if r["engine"] == name]
        out[name] = {k: float(np.median([r[k] for r in rs]))
                     for k in ("wall_s", "sum_cpu_s", "loop_thread_cpu_s", "task_thread_cpu_s",
                               "trivial_task_ms", "load1")}
    if "pool" in out:
        # ratio to the pool in the same round, then the median over rounds
        for name in out:
            pairs = [(r["wall_s"], p["wall_s"], r["sum_cpu_s"], p["sum_cpu_s"])
                     for r in rows if r["engine"] == name
                     for p in rows if p["engine"] == "pool" and p["repeat"] == r["repeat"]]
            out[name]["wall_vs_pool"] = float(np.median([a / b for a, b, _, _ in pairs]))
            out[name]["cpu_vs_pool"] = float(np.median([c / d for _, _, c, d in pairs]))
    return out


def throughput(summary, cores=100):
    """Points per hour on ``cores`` single-threaded dask workers, from the measured medians."""
    n = len(VARY["diffusion.surface_axial"]) * len(VARY["geometry.surface_thickness"])
    best = next((k for k in ("dask-tuned", "dask-processes", "dask-defaults") if k in summary),
                next(iter(summary)))
    per_point = summary[best]["sum_cpu_s"] / n
    task_s = summary[best]["trivial_task_ms"] / 1e3
    # the scheduler hands out tasks one after another; the workers solve in parallel
    per_hour = 3600 / max(per_point / cores, task_s)
    return per_point, task_s, per_hour


def plot(summary, path, title):
    from matplotlib.figure import Figure
    names = list(summary)
    fig = Figure(figsize=(9, 3.4), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    for axis, key, label in ((ax, "wall_vs_pool", "sweep wall time / pool's (median)"),
                             (bx, "cpu_vs_pool", "CPU time of the solves / pool's")):
        vals = [summary[n].get(key, np.nan) for n in names]
        axis.bar(names, vals, color=["C0" if n == "pool" else "C1" for n in names])
        for k, v in enumerate(vals):
            axis.text(k, v, f"{v:.2f}", ha="center", va="bottom", fontsize=8)
        axis.axhline(1.15, color="k", ls=":", lw=1)
        axis.set_ylabel(label)
        axis.tick_params(axis="x", labelsize=7)
    ax.text(0, 1.16, "target 1.15", fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--grid", default="345,16,12")
    p.add_argument("--engines", nargs="+", default=list(ENGINES), choices=ENGINES)
    p.add_argument("--out", default=str(Path(__file__).resolve().parent))
    a = p.parse_args(argv)
    grid = Grid(*(int(v) for v in a.grid.split(",")))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"16-point sweep, paper scene 5 h, {grid}, 2 workers per engine; "
          f"load {os.getloadavg()}")
    rows = measure(grid, a.repeats, a.engines, out / "dask_parity.csv")
    summary = summarise(rows)
    print("\nmedians (ratios: to the pool in the same round, median over rounds):")
    for name, s in summary.items():
        print(f"  {name:15s} sweep {s['wall_s']:6.2f} s ({s.get('wall_vs_pool', 1):.2f}x pool), "
              f"solves {s['sum_cpu_s']:6.2f} s CPU ({s.get('cpu_vs_pool', 1):.2f}x), loop "
              f"thread {s['loop_thread_cpu_s']:.2f} s, trivial task "
              f"{s['trivial_task_ms']:.2f} ms, load {s['load1']:.1f}")
    per_point, task_s, per_hour = throughput(summary)
    print(f"100 cores: {per_point:.3f} CPU s per point, {1e3 * task_s:.1f} ms per dask task "
          f"-> about {per_hour:,.0f} points per hour "
          f"({'compute' if per_point / 100 > task_s else 'scheduler'}-bound)")
    plot(summary, out / "dask_parity.png",
         f"16 points, {grid.nx}x({grid.n_inner}+{grid.n_surface}), 5 h, 2 workers; median "
         f"load {np.median([r['load1'] for r in rows]):.1f}")
    print(f"wrote {out / 'dask_parity.csv'} and {out / 'dask_parity.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
