"""Peak resident memory and time of the banded path beside the default, one fresh process each.

    python validation/benchmark/band_memory.py [--rounds 3] [--grid 600,28,21] [--out DIR]

Cases, run interleaved (A B C A B C ...), each in its own child process so that VmHWM (peak
resident set, /proc/self/status) is the case's own:

- ``cvode``: the default (GMRES + radial preconditioner);
- ``cvode-band``: banded direct solver with the exact band Jacobian (numerics/integrators/band.py);
- ``cvode-band-dq``: the same with SUNDIALS' difference-quotient band Jacobian (the fall-back,
  forced here), which is what ``cvode-band`` was before;
- ``assemble-only``: import, mesh, operator, initial field, no integration (the floor of VmHWM).

Default scene, scheme and tolerances. Prints a table of medians over the rounds (CPU is the
child's process time, single-threaded), writes ``band_memory.csv`` (every run) and
``band_memory.png`` into ``--out`` (default: this folder). Linux only (VmHWM).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

CASES = ("cvode", "cvode-band", "cvode-band-dq", "assemble-only")


def child(case: str, grid: tuple[int, int, int]) -> dict:
    """Run one case in this process and return its figures (called in the child)."""
    import warnings

    import mol_drum as md
    from mol_drum.numerics.integrators import band
    from mol_drum.numerics.schemes import DEFAULT_SCHEME

    g = md.Grid(*grid)
    cpu, wall = time.process_time(), time.perf_counter()
    out = {"case": case}
    if case == "assemble-only":
        scene = md.Scene.paper()
        mesh = g.build(scene.geometry, x_range=(0, scene.geometry.length / 2))
        op = md.assemble(mesh, scene, DEFAULT_SCHEME)
        out.update(n=op.n, steps=0, drift=float("nan"), band_jacobian="")
    else:
        if case == "cvode-band-dq":
            band.PROBE_FREE_BYTES = 0
            band.dense_refusal = lambda nbytes: "forced by band_memory.py"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = md.solve(grid=g, integrator=case.removesuffix("-dq"))
        out.update(n=res.stats["n"], steps=res.stats["steps"], drift=res.mass_drift,
                   band_jacobian=res.stats.get("band_jacobian", ""))
    out["cpu_s"] = time.process_time() - cpu
    out["wall_s"] = time.perf_counter() - wall
    with open("/proc/self/status") as f:
        status = dict(line.split(":", 1) for line in f)
    out["vmhwm_mib"] = int(status["VmHWM"].split()[0]) / 1024
    out["vmpeak_mib"] = int(status["VmPeak"].split()[0]) / 1024
    return out


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--grid", default="600,28,21", help="nx,n_inner,n_surface")
    p.add_argument("--out", type=Path, default=Path(__file__).parent)
    p.add_argument("--child", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    grid = tuple(int(v) for v in a.grid.split(","))
    if a.child:
        print(json.dumps(child(a.child, grid)))
        return
    rows = []
    print(f"grid {grid}, {a.rounds} rounds; load average (1, 5, 15 min) at start: {load()}")
    for k in range(a.rounds):
        for case in CASES:
            cmd = [sys.executable, __file__, "--grid", a.grid, "--child", case]
            r = json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                          text=True).stdout.splitlines()[-1])
            r.update(round=k, load=load())
            rows.append(r)
            print(f"  round {k} {case:14s} cpu {r['cpu_s']:6.2f} s  wall {r['wall_s']:6.2f} s  "
                  f"VmHWM {r['vmhwm_mib']:7.1f} MiB  VmPeak {r['vmpeak_mib']:8.1f} MiB  "
                  f"steps {r['steps']}  drift {r['drift']:.1e}  load {r['load']}")
    print(f"load average at end: {load()}")
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "band_memory.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = _summary(rows)
    _plot(summary, a.out / "band_memory.png", grid)
    print(f"wrote {a.out / 'band_memory.csv'} and {a.out / 'band_memory.png'}")


def _median(values):
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def _summary(rows):
    ref = _median([r["cpu_s"] for r in rows if r["case"] == "cvode"])
    print("\nmedians | case | CPU s | CPU / cvode | wall s | VmHWM MiB | VmPeak MiB | steps "
          "| drift")
    out = {}
    for case in CASES:
        rs = [r for r in rows if r["case"] == case]
        m = {key: _median([r[key] for r in rs]) for key in ("cpu_s", "wall_s", "vmhwm_mib",
                                                            "vmpeak_mib")}
        out[case] = m
        print(f"| {case} | {m['cpu_s']:.2f} | {m['cpu_s'] / ref:.2f}x | {m['wall_s']:.2f} | "
              f"{m['vmhwm_mib']:.0f} | {m['vmpeak_mib']:.0f} | {rs[0]['steps']} | "
              f"{rs[0]['drift']:.1e} |")
    return out


def _plot(summary, path, grid):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, key, label in zip(axes, ("cpu_s", "vmhwm_mib"), ("CPU s (median)",
                                                              "peak resident MiB (median)")):
        ax.bar(names, [summary[n][key] for n in names], color=["C0", "C1", "C3", "C7"])
        ax.set_ylabel(label)
        ax.tick_params(axis="x", rotation=20)
    fig.suptitle(f"default 5 h run, {grid[0]} x ({grid[1]} + {grid[2]}), half drum")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
