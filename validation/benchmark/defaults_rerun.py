"""Issue 12, item 5: the work-precision benchmark with today's defaults, in one run.

Uses the benchmark's own machinery (``mol_drum.verification.bench``: candidates, one forked
child per run, medians of repeats, scoring against ``reference.npz``, Pareto fronts); only
the candidate list differs from ``python -m mol_drum.bench``:

- the implicit runs solve the **half drum** (``symmetry=None``, what ``mol_drum.solve``
  does by default) on mol_drum's default grid 600 x (28 + 21) scaled by ``--factors``
  (counts rounded), for every bounded scheme and kappa x (cvode, cvode-band) x ``--rtols``
  (atol = 1e-3 rtol: 1e-6 at the default rtol 1e-3, the tolerance study's 1e-5 at 1e-2);
  upwind also on finer grids (cvode-band only up to :data:`BAND_MAX_HALF_N` unknowns);
- vanleer / scipy-bdf on the coarser half of those grids and the default grid;
- the fit-grade grid 172 x (6 + 4) (kappa and vanleer);
- the explicit baseline (whole drum, its own code) on grids whose two layers have equal
  node spacing (``nx x (9m + 2m)``; see ``mol_drum/verification/baseline.py``).

Besides the bench's own outputs (``work_precision.csv``/``.png``, ``ratios.csv``,
``work_precision_time_at_target.csv``) it writes ``cpu.csv`` (CPU s per run: the forked
child's user + system time over its repeats, from ``RUSAGE_CHILDREN``; load average at the
end of each run), ``time_at_targets.csv`` (wall and CPU s at 2 % / 5 % diagram and 20 % /
40 % field error, per curve and tolerance), ``field_error_at_default_time.csv`` (the field
error each curve reaches in the CPU time of the default run on the default grid) and
``target_ratios.csv``.

Run from the repository root with ``PYTHONPATH=.``::

    python validation/benchmark/defaults_rerun.py --out validation/benchmark/2026-12-16_defaults
    python validation/benchmark/defaults_rerun.py --out ... --summary-only   # re-score
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from mol_drum.io import tables
from mol_drum.model.scene import Scene
from mol_drum.numerics.grid import DEFAULT_GRID, Grid
from mol_drum.verification.bench.candidates import BASELINE, SOLVE_DEFAULTS, Candidate, is_method
from mol_drum.verification.bench.measure import ROW_FIELDS, machine_info, run_all, warm_up
from mol_drum.verification.bench.pareto import (
    as_float,
    curve_times,
    mask_unresolved,
    pareto_front,
    ratios,
)
from mol_drum.verification.bench.reference import load_reference
from mol_drum.verification.bench.report import read_rows, report

STEM = "work_precision"
#: (metric, error level): the issue's four error levels.
LEVELS = (("diagram_error", 0.02), ("diagram_error", 0.05), ("field_error", 0.20),
          ("field_error", 0.40))
BOUNDED = ("upwind", "vanleer", "mc", "koren", "rational3")
FIT_GRID = Grid(172, 6, 4)
#: cvode-band runs above this many (half-drum) unknowns are left out: scikit-sundae's N x N
#: array would exceed the overcommit limit and the band path fall back to the slow,
#: non-conserving difference quotient (validation/benchmark/README.md, round two).
BAND_MAX_HALF_N = 50_000
#: The baseline's grids: equal node spacing in both layers to 1 % (9 : 2 inner : surface).
BASELINE_GRIDS = ["276,36,8", "552,36,8", "828,54,12", "1104,72,16", "1380,90,20",
                  "2208,54,12", "2208,72,16"]


def scaled(f: float, base: Grid = DEFAULT_GRID) -> Grid:
    """``base`` with every count times ``f``, rounded half up (at least 1)."""
    return Grid(*(max(1, int(n * f + 0.5)) for n in (base.nx, base.n_inner, base.n_surface)))


def build(args) -> list[Candidate]:
    """The candidate list, curve by curve, coarse to fine."""
    out = []

    def mol(scheme, integ, grids, rtol):
        grids = sorted(set(grids), key=lambda g: g.n)
        return [Candidate("mol", scheme, integ, g, rtol, rtol * 1e-3, symmetry=None)
                for g in grids]

    grids = [scaled(f) for f in args.factors]
    fine = [scaled(f) for f in args.fine_factors]
    for spec in args.baseline_grids:
        nx, ni, ns = (int(v) for v in spec.split(","))
        out.append(Candidate(BASELINE, "upwind", BASELINE, Grid(nx, ni, ns)))
    out.sort(key=lambda c: c.grid.n)
    for scheme in args.schemes:
        for integ in args.integrators:
            for rtol in args.rtols:
                g = list(grids)
                if scheme == "upwind":
                    g += [scaled(f) for f in args.upwind_factors]
                if scheme in ("kappa", "vanleer"):
                    g.append(FIT_GRID)
                if integ == "cvode" and rtol == SOLVE_DEFAULTS["rtol"] and scheme != "upwind":
                    g += fine
                if integ == "cvode-band":   # beyond it the N x N array is refused
                    g = [x for x in g if x.n // 2 <= BAND_MAX_HALF_N]
                out += mol(scheme, integ, g, rtol)
    for rtol in args.rtols:
        out += mol("vanleer", "scipy-bdf", [scaled(f) for f in args.scipy_factors], rtol)
    if args.only:
        out = [c for c in out if any(s in c.curve for s in args.only)]
    return out


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def run(args) -> None:
    scene = Scene.paper()
    cands = build(args)
    schemes = sorted({c.scheme for c in cands if c.family == "mol"})
    integs = sorted({c.integrator for c in cands if c.family == "mol"})
    print(f"{len(cands)} candidates; schemes {schemes}; integrators {integs}; "
          f"load {os.getloadavg()}", flush=True)
    warm = warm_up(scene, schemes, integs, any(c.family == BASELINE for c in cands))
    cpu_rows = []
    t_start = time.perf_counter()
    last = [_children_cpu()]

    def on_row(c, row):
        now = _children_cpu()
        reps = row.get("repeats") or 0
        cpu = (now - last[0]) / reps if reps and row.get("status") == "ok" else None
        last[0] = now
        load = os.getloadavg()[0]
        cpu_rows.append({"label": c.label, "cpu_s": cpu, "load1": load})
        print(f"[{time.perf_counter() - t_start:7.1f} s] {c.label}: wall "
              f"{as_float(row.get('wall_s')):.3f} s, cpu {as_float(cpu):.3f} s, steps "
              f"{row.get('steps')}, load {load:.2f}, {row.get('status')}", flush=True)

    rows = run_all(cands, scene, args.out / "raw", args.max_run_s, args.baseline_max_s,
                   on_row=on_row)
    total = time.perf_counter() - t_start
    meta = {"command": "python validation/benchmark/defaults_rerun.py " + " ".join(sys.argv[1:]),
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "machine": machine_info(), "total_s": total, "warm_up_s": warm,
            "git_head": os.popen("git rev-parse --short HEAD").read().strip()}
    (args.out / f"{STEM}_run.json").write_text(json.dumps(meta, indent=1))
    tables.write_rows(args.out / f"{STEM}.csv", rows, ROW_FIELDS)
    tables.write_rows(args.out / "cpu.csv", cpu_rows, ["label", "cpu_s", "load1"])
    print(f"\nruns took {total:.0f} s", flush=True)


def _with_cpu(rows, cpu_by_label) -> list[dict]:
    """Copies of ``rows`` with ``wall_s`` replaced by the run's CPU s."""
    out = []
    for r in rows:
        lab = _label(r)
        out.append({**r, "wall_s": as_float(cpu_by_label.get(lab))})
    return out


def error_at_time(wall, err, t: float) -> float:
    """The error reached in time ``t`` (s): log-log along the Pareto front (NaN outside it)."""
    f = pareto_front(wall, err)
    w = np.asarray(wall, float)[f]
    e = np.asarray(err, float)[f]
    if f.size == 0 or t < w[0]:
        return float("nan")
    if t >= w[-1]:
        return float(e[-1])
    return float(np.exp(np.interp(np.log(t), np.log(w), np.log(e))))


def _error_at_default_time(rows, out: Path) -> None:
    """Per curve (and rtol): the field error reached in the CPU time the default needs on
    its default grid (the issue's next target: 10 % in that time)."""
    d = SOLVE_DEFAULTS
    ok = [r for r in rows if r.get("status") == "ok" and r["family"] == "mol"]
    ref = [r for r in ok if is_method(r, d) and (r["nx"], r["n_inner"], r["n_surface"])
           == (DEFAULT_GRID.nx, DEFAULT_GRID.n_inner, DEFAULT_GRID.n_surface)]
    if not ref:
        return
    t = as_float(ref[0]["wall_s"])
    per = _per_rtol(ok)
    res = []
    for c in sorted({r["curve"] for r in per}):
        rs = [r for r in per if r["curve"] == c]
        res.append({"curve": c, "cpu_s": t,
                    "field_error": error_at_time([r["wall_s"] for r in rs],
                                                 [as_float(r["field_error"]) for r in rs], t)})
    res.sort(key=lambda r: (not np.isfinite(r["field_error"]), r["field_error"]))
    tables.write_rows(out / "field_error_at_default_time.csv", res,
                      ["curve", "cpu_s", "field_error"])
    print(f"\nfield error reached in the default's CPU time on its grid ({t:.3g} s), per curve:")
    for r in res:
        print(f"  {r['curve']:<44} {r['field_error']:.2%}")


def _per_rtol(rows) -> list[dict]:
    """Copies of ``rows`` whose curve names the tolerance (one front per scheme, integrator
    and rtol; the bench's own table takes every tolerance of a curve together)."""
    return [{**r, "curve": r["curve"] + ("" if r.get("rtol") in (None, "")
                                         else f" rtol {as_float(r['rtol']):g}")}
            for r in rows]


def _label(r) -> str:
    tol = "" if r.get("rtol") in (None, "") else f" rtol={as_float(r['rtol']):g}"
    return f"{r['curve']} {r['nx']}x({r['n_inner']}+{r['n_surface']}){tol}"


def summary(args) -> None:
    """Score (the bench's report), then times at the four error levels and target ratios,
    in wall and CPU seconds."""
    ref_path = args.reference
    report(args.out, STEM, ref_path, args.out / "raw", quick=False)
    rows = read_rows(args.out / f"{STEM}.csv")
    masked = mask_unresolved(rows, load_reference(ref_path)["meta"])
    cpu = {r["label"]: r["cpu_s"] for r in read_rows(args.out / "cpu.csv")}
    by_clock = {"wall": masked, "cpu": _with_cpu(masked, cpu)}
    times = {}
    for clock, rs in by_clock.items():
        for t in curve_times(_per_rtol(rs), targets=LEVELS):
            times.setdefault(t["curve"], {"curve": t["curve"]})
            for k, v in t.items():
                if k != "curve" and not k.startswith("fastest"):
                    times[t["curve"]][f"{clock}_{k}"] = v
    trows = sorted(times.values(), key=lambda t: as_float(t.get("cpu_t_diagram_error_0.02_s")))
    fields = ["curve"] + [f"{c}_{p}_{m}_{lv:g}{s}" for c in by_clock for m, lv in LEVELS
                          for p, s in (("t", "_s"), ("how", ""))]
    tables.write_rows(args.out / "time_at_targets.csv", trows, fields)
    targets = ([(m, lv, BASELINE, 1000.0 if lv == 0.02 and m == "diagram_error" else 10.0)
                for m, lv in LEVELS]
               + [(m, lv, "scipy-bdf", 5.0) for m, lv in LEVELS])
    rat = []
    for clock, rs in by_clock.items():
        rat += [{"clock": clock, **r} for r in ratios(rs, SOLVE_DEFAULTS, targets)]
    tables.write_rows(args.out / "target_ratios.csv", rat,
                      ["clock", "metric", "error_level", "candidate", "versus", "t_candidate_s",
                       "t_candidate_how", "t_versus_s", "t_versus_how", "ratio",
                       "target_ratio", "met", "note", "fastest_single_run"])
    _error_at_default_time(by_clock["cpu"], args.out)
    print("\ntime (s) at the error levels, per curve: wall / CPU (how)")
    for t in trows:
        cells = []
        for m, lv in LEVELS:
            k = f"{m}_{lv:g}"
            cells.append(f"{m[:4]} {lv:.0%}: {as_float(t.get(f'wall_t_{k}_s')):.3g}/"
                         f"{as_float(t.get(f'cpu_t_{k}_s')):.3g} ({t.get(f'cpu_how_{k}')})")
        print(f"  {t['curve']:<44} " + "; ".join(cells))
    print("\ntarget ratios:")
    for r in rat:
        print(f"  [{r['clock']}] {r['metric']} {r['error_level']:.0%} {r['candidate']} vs "
              f"{r['versus']}: {as_float(r['t_candidate_s']):.3g} vs "
              f"{as_float(r['t_versus_s']):.3g} -> {as_float(r['ratio']):.3g}x "
              f"(target {r['target_ratio']:g}; {r['note']})")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--reference", type=Path, default=Path("validation/benchmark/reference.npz"))
    p.add_argument("--schemes", nargs="*", default=[*BOUNDED, "kappa"])
    p.add_argument("--integrators", nargs="*", default=["cvode", "cvode-band"])
    p.add_argument("--rtols", type=float, nargs="*", default=[1e-3, 1e-2])
    p.add_argument("--factors", type=float, nargs="*", default=[0.125, 0.25, 0.5, 0.75, 1.0],
                   help="default-grid factors of every implicit curve")
    p.add_argument("--fine-factors", type=float, nargs="*", default=[1.5],
                   help="further factors for cvode at the default rtol (not upwind)")
    p.add_argument("--upwind-factors", type=float, nargs="*", default=[1.5, 1.75, 2.0, 2.5])
    p.add_argument("--scipy-factors", type=float, nargs="*", default=[0.25, 0.5, 1.0])
    p.add_argument("--baseline-grids", nargs="*", default=BASELINE_GRIDS,
                   help="baseline grids nx,n_inner,n_surface (whole drum)")
    p.add_argument("--only", nargs="*", default=None)
    p.add_argument("--max-run-s", type=float, default=20.0)
    p.add_argument("--baseline-max-s", type=float, default=300.0)
    p.add_argument("--summary-only", action="store_true")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.summary_only:
        run(args)
    summary(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
