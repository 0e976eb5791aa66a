"""Fixed costs of one fit-grade ``solve``: where a small 5 h paper solve spends its time.

    python validation/benchmark/fixed_costs.py [--grid 172,6,4] [--scheme kappa] [--repeats 10]
                                               [--integrator cvode] [--out DIR]

The paper scene, 5 h, 601 diagram rows, default integrator and tolerances, half drum (what
``solve`` does by default). In one process, after one warm-up solve, ``--repeats`` times
each (medians, wall and process CPU time):

- ``solve``: the whole call;
- ``mesh``, ``assemble``, ``initial``, ``observers``: the steps ``solve`` makes before
  integrating, timed one by one on the same inputs;
- ``integrator set-up``: from ``integrate()`` to its first ``record`` (options, CVODE object,
  ``init_step``), ``stepping``: the rest of ``integrate()`` without ``record``, ``record``:
  the observers' time in ``record`` (all 601 calls);
- ``rest of solve``: ``solve`` minus the parts above (argument checks, Result).

Separately, in ``--repeats`` fresh interpreters: ``import mol_drum`` (what a new worker
process pays once). Prints the table with the load average, writes ``fixed_costs.csv``
(every repeat) and ``fixed_costs.png`` into ``--out`` (default: this folder).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _clock():
    return time.perf_counter(), time.process_time()


def _since(start):
    w, c = _clock()
    return w - start[0], c - start[1]


def one_solve(md, grid, scheme, integrator="cvode"):
    """One solve with its parts timed: {part: (wall, cpu)}."""
    from mol_drum.numerics.initial import initial_field
    from mol_drum.numerics.integrators import cvode
    from mol_drum.numerics.operator import assemble
    from mol_drum.run.observers import Observers

    scene = md.Scene.paper()
    L = scene.geometry.length
    parts = {}
    start = _clock()
    mesh = grid.build(scene.geometry, x_range=(0.0, 0.5 * L))
    parts["mesh"] = _since(start)
    start = _clock()
    _ = assemble(mesh, scene, scheme)
    parts["assemble"] = _since(start)
    start = _clock()
    initial_field(mesh, scene.initial, L)
    parts["initial"] = _since(start)
    start = _clock()
    Observers(mesh, scene.observe, scene.duration, mirror=True)
    parts["observers"] = _since(start)

    # Inside solve: time integrate() and the observers' record calls.
    acc = {"record": [0.0, 0.0], "first": None, "integrate": None}
    original = cvode.CVODEIntegrator.integrate

    def timed_integrate(self, op, y0, times, record, progress, rtol, atol):
        def timed_record(t, y):
            t0 = _clock()
            if acc["first"] is None:
                acc["first"] = t0
            record(t, y)
            w, c = _since(t0)
            acc["record"][0] += w
            acc["record"][1] += c

        begin = _clock()
        out = original(self, op, y0, times, timed_record, progress, rtol, atol)
        acc["integrate"] = _since(begin)
        acc["begin"] = begin
        return out

    cvode.CVODEIntegrator.integrate = timed_integrate
    try:
        start = _clock()
        res = md.solve(scene, grid, scheme=scheme, integrator=integrator)
        parts["solve"] = _since(start)
    finally:
        cvode.CVODEIntegrator.integrate = original
    setup = (acc["first"][0] - acc["begin"][0], acc["first"][1] - acc["begin"][1])
    parts["integrator set-up"] = setup
    parts["record"] = tuple(acc["record"])
    parts["stepping"] = tuple(acc["integrate"][i] - setup[i] - acc["record"][i]
                              for i in range(2))
    before = sum(np.array(parts[k]) for k in ("mesh", "assemble", "initial", "observers"))
    inside = np.array(acc["integrate"])
    parts["rest of solve"] = tuple(np.array(parts["solve"]) - before - inside)
    return parts, res


def import_times(repeats):
    code = ("import time; w, c = time.perf_counter(), time.process_time(); import mol_drum; "
            "print(time.perf_counter() - w, time.process_time() - c)")
    out = []
    for _ in range(repeats):
        r = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                           text=True)
        out.append(tuple(float(v) for v in r.stdout.split()))
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grid", default="172,6,4", help="nx,n_inner,n_surface")
    p.add_argument("--scheme", default="kappa")
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--integrator", default="cvode", help="a CVODE integrator name")
    p.add_argument("--out", type=Path, default=Path(__file__).parent)
    a = p.parse_args(argv)
    import mol_drum as md

    grid = md.Grid(*(int(v) for v in a.grid.split(",")))
    load0 = os.getloadavg()
    res = one_solve(md, grid, a.scheme, a.integrator)[1]          # warm-up
    runs = [one_solve(md, grid, a.scheme, a.integrator)[0] for _ in range(a.repeats)]
    imports = import_times(a.repeats)
    load1 = os.getloadavg()
    order = ["solve", "mesh", "assemble", "initial", "observers", "integrator set-up",
             "stepping", "record", "rest of solve"]
    rows = [{"part": k, "repeat": i, "wall_s": r[k][0], "cpu_s": r[k][1]}
            for i, r in enumerate(runs) for k in order]
    rows += [{"part": "import mol_drum (fresh process)", "repeat": i, "wall_s": w, "cpu_s": c}
             for i, (w, c) in enumerate(imports)]
    print(f"{a.scheme} / {a.integrator} on {grid.nx} x ({grid.n_inner} + {grid.n_surface}), "
          "half drum, "
          f"n = {res.stats['n']}, {res.stats['steps']} steps, {res.stats['nfev']} rhs, "
          f"601 diagram rows; {a.repeats} repeats, medians")
    print(f"load average (1, 5, 15 min): start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    print(f"{'part':34s} {'wall ms':>9s} {'CPU ms':>9s}")
    med = {}
    for k in order + ["import mol_drum (fresh process)"]:
        w = float(np.median([r["wall_s"] for r in rows if r["part"] == k]))
        c = float(np.median([r["cpu_s"] for r in rows if r["part"] == k]))
        med[k] = (w, c)
        print(f"{k:34s} {1e3 * w:9.2f} {1e3 * c:9.2f}")
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "fixed_costs.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["part", "repeat", "wall_s", "cpu_s"])
        wr.writeheader()
        wr.writerows(rows)
    _plot(med, order[1:], a.out / "fixed_costs.png",
          f"{a.scheme}, {grid.nx} x ({grid.n_inner} + {grid.n_surface}), 5 h; load "
          f"{load0[0]:.1f}-{load1[0]:.1f}")
    print(f"wrote {a.out / 'fixed_costs.csv'} and {a.out / 'fixed_costs.png'}")


def _plot(med, parts, path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.2))
    for i, clock in enumerate(("wall", "CPU")):
        left = 0.0
        for j, k in enumerate(parts):
            v = 1e3 * med[k][i]
            ax.barh(i, v, left=left, color=f"C{j}", label=k if i == 0 else None)
            left += v
        ax.plot([1e3 * med["solve"][i]] * 2, [i - 0.4, i + 0.4], "k-")
    ax.axvline(50, color="k", ls=":", lw=1)
    ax.text(50, 1.45, " target 50 ms", fontsize=8)
    ax.set_yticks([0, 1], ["wall", "CPU"])
    ax.set_xlabel("ms per solve (median); black tick: whole solve")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
