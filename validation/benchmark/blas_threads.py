"""The total-tracer observer with and without a threaded BLAS call, default 5 h solve.

    python validation/benchmark/blas_threads.py [--rounds 3] [--out DIR]

``mol_drum.run.observers.total_tracer`` is called at every one of the 601 samples. Cases,
each in a fresh process (OpenBLAS's default thread count, one per core), interleaved:

- ``einsum``: the tree's ``total_tracer`` (``np.einsum``, no BLAS);
- ``np.dot``: the previous one, ``float(np.dot(volumes, y))`` (OpenBLAS ddot, threaded for
  vectors this long);
- ``np.dot, 1 BLAS thread``: the same with ``OPENBLAS_NUM_THREADS=1``.

Prints process CPU and wall time of the ``solve`` call with the load average, writes
``blas_threads.csv`` and ``blas_threads.png`` into ``--out`` (default: this folder).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

CASES = {"einsum": ("einsum", {}), "np.dot": ("dot", {}),
         "np.dot, 1 BLAS thread": ("dot", {"OPENBLAS_NUM_THREADS": "1"})}

CHILD = """
import json, sys, time
import numpy as np
import mol_drum as md
from mol_drum.run import observers
if sys.argv[1] == "dot":
    observers.total_tracer = lambda v, y: float(np.dot(v, y))
c, w = time.process_time(), time.perf_counter()
r = md.solve()
print(json.dumps({"cpu_s": time.process_time() - c, "wall_s": time.perf_counter() - w,
                  "steps": r.stats["steps"], "drift": r.mass_drift}))
"""


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--out", type=Path, default=Path(__file__).parent)
    a = p.parse_args(argv)
    rows = []
    for k in range(a.rounds):
        for name, (how, env) in CASES.items():
            out = subprocess.run([sys.executable, "-c", CHILD, how], check=True,
                                 capture_output=True, text=True, env={**os.environ, **env})
            r = json.loads(out.stdout.splitlines()[-1])
            r.update(case=name, round=k, load=round(os.getloadavg()[0], 2))
            rows.append(r)
            print(f"  round {k} {name:22s} CPU {r['cpu_s']:6.2f} s  wall {r['wall_s']:6.2f} s"
                  f"  load {r['load']}")
    med = {}
    for name in CASES:
        rs = sorted(rows, key=lambda r: r["cpu_s"])
        cpu = sorted(r["cpu_s"] for r in rs if r["case"] == name)
        wall = sorted(r["wall_s"] for r in rs if r["case"] == name)
        med[name] = (cpu[len(cpu) // 2], wall[len(wall) // 2])
    base = med["einsum"][0]
    print("\n| total_tracer | CPU s | CPU / einsum | wall s |")
    print("|---|---|---|---|")
    for name, (c, w) in med.items():
        print(f"| {name} | {c:.2f} | {c / base:.2f}x | {w:.2f} |")
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "blas_threads.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3))
    names = list(med)
    ax.bar([n + "\nCPU" for n in names], [med[n][0] for n in names], color="C0")
    ax.bar([n + "\nwall" for n in names], [med[n][1] for n in names], color="C1")
    ax.set_ylabel("s per default 5 h solve (median)")
    ax.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    fig.savefig(a.out / "blas_threads.png", dpi=110)
    print(f"wrote {a.out / 'blas_threads.csv'} and .png")


if __name__ == "__main__":
    main()
