"""Forward sensitivities with a limited scheme (issue 25 leftovers): cost and accuracy.

Usage: python validation/benchmark/limited_sensitivities.py [OUT] [--rounds N]
       [--parts cost error profile] [--cases kappa vanleer rational3] [--hours H]
       [--before]

Parts (each writes OUT/<part>.csv and OUT/<part>.png and prints its table):

- ``cost``: per case, a plain solve and one solve with the 11 scene parameters of the
  recovery fit (D, A_k, B_k, thickness, D_r) as sensitivities, with the sensitivities in the
  error test (``sensitivity_error_control=True``, the default) and out of it (False), CPU
  time, interleaved in every round; medians over the rounds of the ratios to the plain solve
  of the same round, and CVODE's steps, rhs calls and preconditioner setups. The cases:
  ``kappa`` (fit grade, 172 x (6 + 4)), ``vanleer`` (1 mm, 345 x (16 + 12)), ``rational3``
  (the default grid 600 x (28 + 21) and scheme: the fit's polish). ``--before`` adds the
  former derivative of the limited flux (central differences of the correction along every
  sensitivity, ``directional_correction``). The polish's forward-difference Jacobian costs
  11 plain solves (``fd_solves``), so ``ratio / 11`` is the cost of a sensitivity Jacobian
  against it on one core.
- ``error``: per limited scheme on the fit-grade grid, the relative L2 error of
  d diagram / d p against central differences of two tight solves (rtol 1e-9), for the
  sensitivities with and without error control and for the forward differences the polish
  takes (the fit's step, ``ParamInfo.step``), all at the fit's tolerances (rtol 1e-3).

- ``profile``: per case, CVODE's counters of one run each: steps, rhs calls, Jacobian-vector
  products (GMRES iterations), preconditioner setups and retried steps (an rhs call at an
  earlier time than the one before it: an error-test or convergence failure), for the plain
  solve, the sensitivities in and out of the error test, and two diagnoses in the error
  test: the limiter frozen at the state (psi' = 0) and the state part dc/dphi s left out.

The scene is the recovery fit's truth (:data:`mol_drum.verification.inverse_recovery.TRUTH`,
B != 0: the whole drum), ``--hours`` long (default 5).
"""

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from mol_drum import Grid, solve  # noqa: E402
from mol_drum.model import paths  # noqa: E402
from mol_drum.model.meta import param_info  # noqa: E402
from mol_drum.numerics import blocks  # noqa: E402
from mol_drum.numerics.sensitivity import directional_correction  # noqa: E402
from mol_drum.verification.inverse_recovery import TRUTH  # noqa: E402

PARAMS = ("diffusion.surface_axial", "flow.A[0]", "flow.A[1]", "flow.A[2]", "flow.A[3]",
          "flow.B[0]", "flow.B[1]", "flow.B[2]", "flow.B[3]", "geometry.surface_thickness",
          "diffusion.surface_radial")
CASES = {"kappa": Grid(172, 6, 4), "vanleer": Grid(345, 16, 12), "rational3": Grid(600, 28, 21)}
FIT_GRID = Grid(172, 6, 4)
RTOL = 1e-3                         # the fit's and the polish's (inverse.settings.FIT_SOLVER)


class _Before:
    """The former limited part of a sensitivity system (commit 760f530): the correction's
    directional derivative by central differences along each sensitivity, dc/dp by its own
    increments per parameter."""

    def __init__(self, correction, scheme, derivatives):
        self.c = correction
        self.dflux = [(i + 1, d.dflux) for i, d in enumerate(derivatives) if d.dflux is not None]
        self.others = [(i + 1, d.dcorrection) for i, d in enumerate(derivatives)
                       if d.dcorrection is not None]

    def __call__(self, Y, out):
        c, y = self.c, Y[0]
        out[0] += c(y)
        for i in range(1, Y.shape[0]):
            out[i] += directional_correction(c, y, Y[i])
        for i, df in self.dflux:
            out[i] += c.scatter @ (df * c.increments(y))
        for i, dc in self.others:
            out[i] += dc(y)


class _Frozen(blocks.LimitedSensitivity):
    """Diagnosis: the limiter frozen at the state (psi' = 0 in dc/dphi s)."""

    def __init__(self, *args):
        super().__init__(*args)
        self.slope = np.zeros_like


class _NoStatePart(blocks.LimitedSensitivity):
    """Diagnosis: dc/dphi s left out (dc/dp and the state's correction kept)."""

    def __call__(self, Y, out):
        Z = np.zeros_like(Y)
        Z[0] = Y[0]
        super().__call__(Z, out)


def _cpu(fn):
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def _sens(scene, grid, scheme, control, before=False):
    real = blocks.LimitedSensitivity
    if before:
        blocks.LimitedSensitivity = _Before
    try:
        return solve(scene, grid, scheme=scheme, rtol=RTOL, sensitivities=PARAMS,
                     sensitivity_error_control=control)
    finally:
        blocks.LimitedSensitivity = real


def part_cost(rounds, cases, hours, before):
    scene = TRUTH.replace(duration=hours)
    modes = {"controlled": dict(control=True), "uncontrolled": dict(control=False)}
    if before:
        modes["before"] = dict(control=True, before=True)
    rows = []
    for scheme in cases:
        grid = CASES[scheme]
        times = {m: [] for m in ["plain", *modes]}
        stats = {}
        for _ in range(rounds):
            t, res = _cpu(lambda: solve(scene, grid, scheme=scheme, rtol=RTOL))
            times["plain"].append(t)
            stats["plain"] = res.stats
            for m, kw in modes.items():
                t, res = _cpu(lambda: _sens(scene, grid, scheme, **kw))
                times[m].append(t)
                stats[m] = res.stats
        for m in ["plain", *modes]:
            row = {"scheme": scheme, "grid": f"{grid.nx}x({grid.n_inner}+{grid.n_surface})",
                   "hours": hours, "mode": m, "cpu_s": statistics.median(times[m]),
                   "ratio": statistics.median(a / p for a, p in zip(times[m], times["plain"])),
                   "steps": stats[m]["steps"], "rhs_calls": stats[m]["rhs_calls"],
                   "npsetup": stats[m].get("npsetup"), "fd_solves": len(PARAMS)}
            rows.append(row)
            print(f"{scheme:9s} {row['grid']:14s} {m:12s} CPU {row['cpu_s']:8.2f} s = "
                  f"{row['ratio']:6.2f} plain solves ({row['ratio'] / len(PARAMS):.2f} of the "
                  f"polish's {len(PARAMS)} forward differences); {row['steps']} steps, "
                  f"{row['rhs_calls']} rhs, {row['npsetup']} setups", flush=True)
    return rows


def part_profile(cases, hours):
    import sksundae

    from mol_drum.numerics.integrators import cvode

    scene = TRUTH.replace(duration=hours)
    real_cvode, real_part = sksundae.cvode.CVODE, blocks.LimitedSensitivity
    calls = []

    def counted(rhsfn, **options):
        def rhs(t, y, yp):
            calls.append(t)
            rhsfn(t, y, yp)
        return real_cvode(rhs, **options)

    modes = {"plain": None, "controlled": (True, real_part), "uncontrolled": (False, real_part),
             "frozen limiter": (True, _Frozen), "no dc/dphi s": (True, _NoStatePart)}
    rows = []
    cvode.sksundae.cvode.CVODE = counted
    try:
        for scheme in [c for c in cases if c != "kappa"] or ["vanleer"]:
            grid = CASES[scheme]
            for mode, how in modes.items():
                calls.clear()
                if how is None:
                    t, res = _cpu(lambda: solve(scene, grid, scheme=scheme, rtol=RTOL))
                else:
                    blocks.LimitedSensitivity = how[1]
                    try:
                        t, res = _cpu(lambda: _sens(scene, grid, scheme, how[0]))
                    finally:
                        blocks.LimitedSensitivity = real_part
                st = res.stats
                row = {"scheme": scheme, "grid": f"{grid.nx}x({grid.n_inner}+{grid.n_surface})",
                       "hours": hours, "mode": mode, "cpu_s": t, "steps": st["steps"],
                       "rhs_calls": st["rhs_calls"], "jv": st.get("njtimes"),
                       "npsetup": st.get("npsetup"),
                       "retries": sum(b < a for a, b in zip(calls, calls[1:]))}
                rows.append(row)
                print(f"{scheme:9s} {mode:15s} CPU {t:7.2f} s, {row['steps']:5d} steps, "
                      f"{row['rhs_calls']:5d} rhs, {row['jv']:5d} J.v, {row['npsetup']:4d} "
                      f"setups, {row['retries']:4d} retried steps", flush=True)
    finally:
        cvode.sksundae.cvode.CVODE = real_cvode
    return rows


def _step(name, v):
    return param_info(name).step(v)


def part_error(cases, hours):
    scene = TRUTH.replace(duration=hours)
    tight = dict(rtol=1e-9, atol=1e-12)
    rows = []
    for scheme in [c for c in cases if c != "kappa"] or ["vanleer"]:
        base = solve(scene, FIT_GRID, scheme=scheme, rtol=RTOL)
        res = {c: _sens(scene, FIT_GRID, scheme, c) for c in (True, False)}
        for name in PARAMS:
            v = float(paths.get(scene, name))
            h = 1e-3 * abs(v) if v else 0.02
            hi = solve(scene.replace(**{name: v + h}), FIT_GRID, scheme=scheme, **tight)
            lo = solve(scene.replace(**{name: v - h}), FIT_GRID, scheme=scheme, **tight)
            ref = (hi.diagram - lo.diagram) / (2 * h)
            step = _step(name, v)
            fd = (solve(scene.replace(**{name: v + step}), FIT_GRID, scheme=scheme,
                        rtol=RTOL).diagram - base.diagram) / step

            def err(d):
                return float(np.linalg.norm(d - ref) / np.linalg.norm(ref))
            row = {"scheme": scheme, "parameter": name,
                   "controlled": err(res[True].sensitivities[name]),
                   "uncontrolled": err(res[False].sensitivities[name]),
                   "forward_difference": err(fd), "fd_step": step}
            rows.append(row)
            print(f"{scheme:9s} {name:28s} controlled {row['controlled']:.1e}, uncontrolled "
                  f"{row['uncontrolled']:.1e}, forward difference {row['forward_difference']:.1e}"
                  f" (step {step:g})", flush=True)
    return rows


def _write(out, name, rows):
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)


def _figure(name, rows):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    if name == "cost":
        schemes = list(dict.fromkeys(r["scheme"] for r in rows))
        modes = [m for m in dict.fromkeys(r["mode"] for r in rows) if m != "plain"]
        for k, m in enumerate(modes):
            ratio = [next(r["ratio"] for r in rows if r["scheme"] == s and r["mode"] == m)
                     for s in schemes]
            ax.bar(np.arange(len(schemes)) + 0.25 * k, ratio, 0.25, label=m)
        ax.axhline(len(PARAMS), color="grey", ls=":", label="11 plain solves (forward differences)")
        ax.set_xticks(np.arange(len(schemes)) + 0.25, [f"{s}\n{CASES[s].nx}" for s in schemes])
        ax.set(yscale="log", ylabel="CPU / plain solve (11 sensitivities)")
    elif name == "profile":
        ax.bar(range(len(rows)), [r["steps"] for r in rows])
        ax.set_xticks(range(len(rows)), [f"{r['scheme']}\n{r['mode']}" for r in rows],
                      fontsize=6, rotation=30)
        ax.set(ylabel="CVODE steps", title=f"11 sensitivities, {rows[0]['hours']:g} h")
        ax.plot([], [], " ", label="plain: the solve alone")
    else:
        labels = [f"{r['scheme']} {r['parameter']}" for r in rows]
        for k, m in enumerate(("controlled", "uncontrolled", "forward_difference")):
            ax.semilogx([r[m] for r in rows], np.arange(len(rows)) + 0.2 * k, "o", label=m)
        ax.set_yticks(range(len(rows)), labels, fontsize=6)
        ax.axvline(2e-3, color="grey", ls=":", label="target 2e-3")
        ax.set(xlabel="relative L2 error against central differences of tight solves")
    ax.legend(fontsize=7)
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/benchmark/limited_sensitivities.py")
    p.add_argument("out", nargs="?", default=str(HERE / "2026-12-24_limited_sensitivities"))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--parts", nargs="+", default=["cost", "error"],
                   choices=["cost", "error", "profile"])
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--hours", type=float, default=5.0)
    p.add_argument("--before", action="store_true")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open("/proc/loadavg") as f:
        print(f"load before: {f.read().split()[:3]}")
    for part in args.parts:
        rows = {"cost": lambda: part_cost(args.rounds, args.cases, args.hours, args.before),
                "error": lambda: part_error(args.cases, args.hours),
                "profile": lambda: part_profile(args.cases, args.hours)}[part]()
        _write(out, part, rows)
        _figure(part, rows).savefig(out / f"{part}.png", dpi=120)
    with open("/proc/loadavg") as f:
        print(f"load after: {f.read().split()[:3]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
