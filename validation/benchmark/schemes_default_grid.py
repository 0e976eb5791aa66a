"""Schemes x (cvode, cvode-band) around the default grid: CPU time at 2 % diagram / 20 % field
error.

    python validation/benchmark/schemes_default_grid.py [--factors 0.6 0.8 1.0] [--rounds 3]
        [--schemes vanleer mc koren weno3] [--integrators cvode cvode-band] [--out DIR]

The paper scene (5 h, 601 diagram rows), ``solve``'s defaults otherwise (half drum, rtol 1e-3,
atol 1e-6), on the default grid 600 x (28 + 21) scaled by each factor in all three counts
(nx even). Every (scheme, integrator, grid) runs once per round, rounds interleaved, all in
this process after one warm-up each; CPU is this process's time for the ``solve`` call
(single-threaded work), medians over the rounds. Errors against the committed reference
``validation/benchmark/reference.npz`` with the benchmark's own ``score`` (diagram rel. L2,
5 h field rel. L2 on the 1 mm observation grid). Time at an error is interpolated log-log
along each curve (``mol_drum.verification.bench.time_at_error``: "≤" when the coarsest run
is already below the target, "> (not reached)" when no run reaches it). Writes
``schemes_default_grid.csv`` (medians per run) and ``.png``.
"""

from __future__ import annotations

import argparse
import csv
import os
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def scaled(factor):
    import mol_drum as md

    nx = 2 * max(1, round(300 * factor))
    return md.Grid(nx, max(1, round(28 * factor)), max(1, round(21 * factor)))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--factors", type=float, nargs="+", default=[0.6, 0.8, 1.0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--schemes", nargs="+", default=["vanleer", "mc", "koren", "weno3"])
    p.add_argument("--integrators", nargs="+", default=["cvode", "cvode-band"])
    p.add_argument("--reference", type=Path, default=HERE / "reference.npz")
    p.add_argument("--out", type=Path, default=HERE)
    p.add_argument("--replot", action="store_true", help="redraw the PNG from the CSV in --out")
    a = p.parse_args(argv)
    if a.replot:
        with open(a.out / "schemes_default_grid.csv") as f:
            rows = [{k: (v if k in ("scheme", "integrator", "grid") else float(v))
                     for k, v in r.items()} for r in csv.DictReader(f)]
        curves = {}
        for r in rows:
            curves.setdefault((r["scheme"], r["integrator"]), []).append(r)
        _plot(curves, a.out / "schemes_default_grid.png", None, None)
        return
    import mol_drum as md
    from mol_drum.verification import bench

    ref = bench.load_reference(a.reference)
    scene = md.Scene.paper()
    grids = [scaled(f) for f in a.factors]
    configs = [(s, i, g) for s in a.schemes for i in a.integrators for g in grids]
    load0 = os.getloadavg()
    print(f"{len(configs)} runs x {a.rounds} rounds; load average at start "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")
    for s in a.schemes:
        for i in a.integrators:
            md.solve(scene, grids[0], scheme=s, integrator=i)      # warm-up
    times = {c: [] for c in configs}
    last = {}
    for k in range(a.rounds):
        for c in configs:
            s, i, g = c
            cpu, wall = time.process_time(), time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("error")              # no silent band fall-back
                res = md.solve(scene, g, scheme=s, integrator=i)
            times[c].append((time.process_time() - cpu, time.perf_counter() - wall))
            last[c] = res
        print(f"  round {k} done, load {os.getloadavg()[0]:.2f}")
    load1 = os.getloadavg()
    rows = []
    for c in configs:
        s, i, g = c
        res = last[c]
        mesh = g.build(scene.geometry)
        sc = bench.score(res, mesh.r_faces, mesh.x_faces, ref)
        rows.append({"scheme": s, "integrator": i, "grid": f"{g.nx}x({g.n_inner}+{g.n_surface})",
                     "n": res.stats["n"], "steps": res.stats["steps"],
                     "nfev": res.stats["nfev"],
                     "cpu_s": float(np.median([t[0] for t in times[c]])),
                     "wall_s": float(np.median([t[1] for t in times[c]])),
                     "diagram_error": sc["diagram_error"], "field_error": sc["field_error"],
                     "phi_min": sc["phi_min"], "mass_drift": sc["mass_drift"]})
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "schemes_default_grid.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"load average at end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}\n")
    print("| scheme / integrator | grid | n | steps | CPU s | wall s | diagram | field | phi min "
          "| drift |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scheme']} / {r['integrator']} | {r['grid']} | {r['n']} | {r['steps']} | "
              f"{r['cpu_s']:.2f} | {r['wall_s']:.2f} | {100 * r['diagram_error']:.3f} % | "
              f"{100 * r['field_error']:.2f} % | {r['phi_min']:.1e} | {r['mass_drift']:.1e} |")
    print("\n| scheme / integrator | CPU s at 2 % diagram | CPU s at 20 % field | "
          "CPU s at 15 % field |")
    print("|---|---|---|---|")
    curves = {}
    for r in rows:
        curves.setdefault((r["scheme"], r["integrator"]), []).append(r)
    for (s, i), rs in curves.items():
        cpu = np.array([r["cpu_s"] for r in rs])
        out = []
        for key, target in (("diagram_error", 0.02), ("field_error", 0.20),
                            ("field_error", 0.15)):
            t, how = bench.time_at_error(cpu, np.array([r[key] for r in rs]), target)
            out.append({"interpolated": f"{t:.2f}", "upper bound": f"≤ {t:.2f}",
                        "not reached": f"> {t:.2f} (not reached)"}.get(how, "–"))
        print(f"| {s} / {i} | " + " | ".join(out) + " |")
    _plot(curves, a.out / "schemes_default_grid.png", load0[0], load1[0])
    print(f"\nwrote {a.out / 'schemes_default_grid.csv'} and .png")


def _plot(curves, path, l0, l1):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for j, ((s, i), rs) in enumerate(curves.items()):
        style = "-" if i == "cvode" else "--"
        color = f"C{j // 2}"
        for ax, key in zip(axes, ("diagram_error", "field_error")):
            ax.loglog([r["cpu_s"] for r in rs], [r[key] for r in rs], style, marker="o",
                      color=color, label=f"{s} / {i}")
    for ax, key, target in zip(axes, ("diagram", "field (5 h cross-section)"), (0.02, 0.20)):
        ax.axhline(target, color="k", ls=":", lw=1)
        ax.set_xlabel("CPU s per 5 h solve (median)")
        ax.set_ylabel(f"{key} error (rel. L2)")
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_yticks([0.002, 0.005, 0.01, 0.02] if ax is axes[0] else [0.1, 0.15, 0.2, 0.3, 0.4],
                      ["0.2 %", "0.5 %", "1 %", "2 %"] if ax is axes[0]
                      else ["10 %", "15 %", "20 %", "30 %", "40 %"])
    load = "" if l0 is None else f"; load {l0:.1f}-{l1:.1f}"
    fig.suptitle(f"default grid 600 x (28 + 21) scaled by 0.6, 0.8, 1.0; half drum, rtol 1e-3"
                 f"{load}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
