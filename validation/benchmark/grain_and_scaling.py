"""Issue 12, item 3: the grain-resolved 5 h run and the time exponent, with today's defaults.

``grain``: the paper scene, 5 h, on 1232 x (59 + 13) cells (0.28 mm, one bead) on the half
drum (``solve``'s default), for schemes x tolerances given as ``scheme@rtol`` (atol = 1e-3
rtol), each run in its own forked child (the bench's :func:`measure_isolated`), the cases
interleaved over ``--rounds``; wall s of the solve call (median over rounds), CPU s (the
child's user + system time, ``RUSAGE_CHILDREN``, over the bench's repeats of runs shorter
than 2 s), steps, errors against ``reference.npz``. ``--grids`` runs the same cases on
other grids (and prints the CPU s to ``--field-level`` field error between them).

``scaling``: the bench's scaling cases (0.25 h, a diagram row every 30 s, grids 345 f x
(16 f + 12 f), each in a freshly spawned interpreter) on the **half drum** with the default
scheme and integrator, for each ``--rtols``; the fitted exponent of wall time against N.

Run from the repository root with ``PYTHONPATH=.``::

    python validation/benchmark/grain_and_scaling.py grain \\
        --out validation/benchmark/2026-12-16_defaults
    python validation/benchmark/grain_and_scaling.py scaling \\
        --out validation/benchmark/2026-12-16_defaults
"""

from __future__ import annotations

import argparse
import datetime
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from mol_drum.io import tables
from mol_drum.model.scene import Scene
from mol_drum.numerics.grid import Grid
from mol_drum.verification.bench.candidates import SOLVE_DEFAULTS, Candidate
from mol_drum.verification.bench.measure import ROW_FIELDS, machine_info, measure_isolated, warm_up
from mol_drum.verification.bench.pareto import time_at_error
from mol_drum.verification.bench.reference import load_reference, score_rows
from mol_drum.verification.bench.report import plot_scaling
from mol_drum.verification.bench.scaling import (
    GRAIN_RESOLVED_GRID,
    ScalingCase,
    fit_exponent,
    run_fresh,
    scaling_grid,
)

GRAIN_FIELDS = ["round", *ROW_FIELDS, "cpu_s", "load1"]


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def grain(args) -> None:
    scene = Scene.paper()
    grids = ([Grid(*(int(v) for v in g.split(","))) for g in args.grids] if args.grids
             else [GRAIN_RESOLVED_GRID])
    cases = []
    for spec in args.cases:
        scheme, rtol = spec.split("@")
        rtol = float(rtol)
        cases += [Candidate("mol", scheme, args.integrator, g, rtol, rtol * 1e-3,
                            symmetry=None) for g in grids]
    warm_up(scene, sorted({c.scheme for c in cases}), [args.integrator], False)
    raw = args.out / "raw_grain"
    rows = []
    for k in range(args.rounds):
        for c in cases:
            before = _children_cpu()
            row = measure_isolated(c, scene, raw, timeout_s=args.timeout_s)
            reps = row.get("repeats") or 1     # short runs are repeated by the bench
            row.update({"round": k, "cpu_s": (_children_cpu() - before) / reps,
                        "load1": os.getloadavg()[0]})
            rows.append(row)
            print(f"round {k} {c.label}: wall {row.get('wall_s', float('nan')):.2f} s, cpu "
                  f"{row['cpu_s']:.2f} s, steps {row.get('steps')}, load {row['load1']:.2f}, "
                  f"{row.get('status')}", flush=True)
    ok = [r for r in rows if r.get("status") == "ok"]
    score_rows(ok, raw, load_reference(args.reference))
    tables.write_rows(args.out / f"{args.stem}.csv", rows, GRAIN_FIELDS)
    print(f"\n{'case':<46} {'wall s (med)':>12} {'cpu s (med)':>11} {'steps':>6} "
          f"{'diagram':>8} {'field':>7} {'phi_min':>9}")
    base = None
    for c in cases:
        rs = [r for r in ok if r["curve"] == c.curve and r["rtol"] == c.rtol
              and r["nx"] == c.grid.nx]
        if not rs:
            continue
        w = float(np.median([r["wall_s"] for r in rs]))
        cpu = float(np.median([r["cpu_s"] for r in rs]))
        base = base or cpu
        print(f"{c.label:<46} {w:12.2f} {cpu:11.2f} {rs[0]['steps']:>6} "
              f"{rs[0]['diagram_error']:8.4%} {rs[0]['field_error']:7.2%} "
              f"{rs[0]['phi_min']:9.2e}   cpu ratio {base / cpu:.2f}x")
    if len(grids) > 1:
        print(f"\nCPU s to {args.field_level:.0%} field error (median CPU per grid, "
              "log-log between grids):")
        for spec in args.cases:
            scheme, rtol = spec.split("@")
            rs = [r for r in ok if r["scheme"] == scheme and r["rtol"] == float(rtol)]
            by_grid = {}
            for r in rs:
                by_grid.setdefault(r["nx"], []).append(r)
            cpu = [float(np.median([r["cpu_s"] for r in v]))
                   for v in by_grid.values()]
            err = [v[0]["field_error"] for v in by_grid.values()]
            t, how = time_at_error(cpu, err, args.field_level)
            print(f"  {spec:<16} {t:.3f} s ({how}); per grid "
                  + ", ".join(f"{e:.2%} at {c:.3f} s" for e, c in zip(err, cpu)))


def scaling(args) -> None:
    rows = []
    d = SOLVE_DEFAULTS
    for rtol in args.rtols:
        for f in args.factors:
            case = ScalingCase(d["integrator"], scaling_grid(f), args.duration, rtol=rtol,
                               atol=rtol * 1e-3, extra={"case": "sweep"}, symmetry=None)
            t0 = time.perf_counter()
            r = run_fresh(case, timeout_s=args.timeout_s)
            r["integrator"] = f"{d['integrator']} rtol {rtol:g}"
            r["load1"] = os.getloadavg()[0]
            rows.append(r)
            print(f"rtol {rtol:g} N={case.grid.n:>8d} (half {case.grid.n // 2}): "
                  f"{r.get('status')} {r.get('wall_s', float('nan')):.2f} s, "
                  f"{r.get('peak_rss_mb', float('nan'))} MiB, steps {r.get('steps')}, "
                  f"load {r['load1']:.2f} (child {time.perf_counter() - t0:.1f} s)", flush=True)
    ok = [r for r in rows if r.get("status") == "ok"]
    fits = {}
    for integ in sorted({r["integrator"] for r in ok}):
        rs = [r for r in ok if r["integrator"] == integ]
        fits[integ] = fit_exponent([r["N"] for r in rs], [r["wall_s"] for r in rs])
        steps = fit_exponent([r["N"] for r in rs], [r["steps"] for r in rs])
        per_step = fit_exponent([r["N"] for r in rs], [r["wall_s"] / r["steps"] for r in rs])
        print(f"{integ}: wall ~ N^{fits[integ]:.3f}; steps ~ N^{steps:.3f}; "
              f"wall per step ~ N^{per_step:.3f}")
    fields = ["integrator", "scheme", "nx", "n_inner", "n_surface", "N", "duration_h", "rtol",
              "atol", "status", "wall_s", "integrate_s", "steps", "nfev", "njev",
              "peak_rss_mb", "phi_min", "phi_max", "mass_drift", "case", "load1"]
    tables.write_rows(args.out / "scaling_half.csv", rows, fields)
    m = machine_info()
    plot_scaling(rows, fits, args.out / "scaling_half.png",
                 f"mol_drum scaling, half drum (N = cells of the whole drum; half solved): paper "
                 f"scene, {args.duration:g} h, {d['scheme']} / {d['integrator']}; grids 345k x "
                 f"(16k + 12k); {m['nproc']} x {m['cpu']}, {datetime.date.today()}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("grain")
    g.add_argument("--cases", nargs="*", default=["vanleer@1e-3", "vanleer@1e-2",
                                                  "rational3@1e-3", "rational3@1e-2"])
    g.add_argument("--integrator", default=SOLVE_DEFAULTS["integrator"])
    g.add_argument("--grids", nargs="*", default=None,
                   help="grids nx,n_inner,n_surface (default the grain-resolved 1232,59,13)")
    g.add_argument("--stem", default="grain_resolved", help="name of the CSV written")
    g.add_argument("--field-level", type=float, default=0.20,
                   help="with several grids: print the CPU s to this field error")
    g.add_argument("--rounds", type=int, default=2)
    g.add_argument("--timeout-s", type=float, default=300.0)
    g.add_argument("--reference", type=Path,
                   default=Path("validation/benchmark/reference.npz"))
    s = sub.add_parser("scaling")
    s.add_argument("--factors", type=float, nargs="*", default=[1, 2, 4, 6, 8, 10])
    s.add_argument("--rtols", type=float, nargs="*", default=[1e-3, 1e-2])
    s.add_argument("--duration", type=float, default=0.25)
    s.add_argument("--timeout-s", type=float, default=600.0)
    for q in (g, s):
        q.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    (grain if args.command == "grain" else scaling)(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
