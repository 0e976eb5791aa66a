"""Forward sensitivities and batched solves (issue 25): costs as ratios in one run, errors.

Usage: python validation/benchmark/sensitivities.py [OUT] [--rounds N] [--parts ...]
       [--batch 1 2 4 ...]

Parts (each writes OUT/<part>.csv and OUT/<part>.png and prints its table):

- ``cost``: a fit-grade solve (kappa, 172 x (6 + 4), the paper scene with B_0 = 0.5 mm/h so
  the whole drum is solved as in a fit, 5 h, 601 rows) with n = 1..13 sensitivities against
  the plain solve, CPU time, interleaved solve by solve; medians over the rounds.
- ``batch``: ``solve_many`` of k scenes (D = 20 + 0.5 j) against k single solves of the
  same scenes on the fit-grade grid, CPU; the largest diagram difference to the own solve.
- ``error``: per parameter, the relative L2 error of d diagram / d p (rtol 1e-6) against a
  central difference of two tight solves (rtol 1e-9), on the fit-grade grid.
- ``fit``: the 12-parameter recovery fit (:mod:`mol_drum.verification.inverse_recovery`)
  with ``jacobian="fd"`` and with sensitivities, against the default 5 h solve, wall time,
  in turn in every round.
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

from mol_drum import Grid, Scene, solve, solve_many  # noqa: E402
from mol_drum.model import paths  # noqa: E402

FIT_GRID = Grid(172, 6, 4)
PARAMS = ("diffusion.surface_axial", "flow.A[0]", "flow.A[1]", "flow.A[2]", "flow.A[3]",
          "flow.B[0]", "flow.B[1]", "flow.B[2]", "flow.B[3]", "geometry.surface_thickness",
          "diffusion.surface_radial", "initial.width", "initial.centres[3]")


def _scene():
    base = Scene.paper()
    centres = tuple(float(c) for c in base.initial.centres_mm(base.geometry.length))
    return base.replace(**{"flow.B[0]": 0.5, "initial.centres": centres})


def _cpu(fn):
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def part_cost(rounds):
    scene = _scene()
    solve(scene, FIT_GRID, scheme="kappa")
    rows = []
    for n in range(1, len(PARAMS) + 1):
        plain, sens = [], []
        for _ in range(rounds):
            plain.append(_cpu(lambda: solve(scene, FIT_GRID, scheme="kappa"))[0])
            t, res = _cpu(lambda: solve(scene, FIT_GRID, scheme="kappa",
                                        sensitivities=PARAMS[:n]))
            sens.append(t)
        row = {"n": n, "plain_cpu_s": statistics.median(plain),
               "sens_cpu_s": statistics.median(sens),
               "ratio": statistics.median(s / p for s, p in zip(sens, plain)),
               "steps": res.stats["steps"]}
        rows.append(row)
        print(f"n = {n:2d}: plain {row['plain_cpu_s'] * 1e3:6.1f} ms, with sensitivities "
              f"{row['sens_cpu_s'] * 1e3:7.1f} ms, ratio {row['ratio']:.2f} "
              f"({row['steps']} steps)", flush=True)
    return rows


def part_batch(rounds, ks):
    base = Scene.paper()
    scenes = [base.replace(**{"diffusion.surface_axial": 20 + 0.5 * j}) for j in range(max(ks))]
    solve(scenes[0], FIT_GRID, scheme="kappa")
    rows = []
    for k in ks:
        many, single = [], []
        for _ in range(rounds):
            t, res = _cpu(lambda: solve_many(scenes[:k], FIT_GRID, scheme="kappa"))
            many.append(t)
            t, own = _cpu(lambda: [solve(s, FIT_GRID, scheme="kappa") for s in scenes[:k]])
            single.append(t / k)
        diff = max(float(np.abs(a.diagram - b.diagram).max()) for a, b in zip(res, own))
        row = {"k": k, "batch_cpu_s": statistics.median(many),
               "single_cpu_s": statistics.median(single),
               "ratio_to_single": statistics.median(m / s for m, s in zip(many, single)),
               "max_diagram_diff": diff}
        rows.append(row)
        print(f"k = {k:2d}: batch {row['batch_cpu_s'] * 1e3:7.1f} ms = "
              f"{row['ratio_to_single']:.2f} single solves of {row['single_cpu_s'] * 1e3:.1f} "
              f"ms; largest difference {diff:.1e}", flush=True)
    return rows


def part_error():
    scene = _scene()
    res = solve(scene, FIT_GRID, scheme="kappa", rtol=1e-6, atol=1e-9, sensitivities=PARAMS)
    rows = []
    for name in PARAMS:
        v = float(paths.get(scene, name))
        h = 1e-3 if name.startswith("initial") else (1e-3 * abs(v) if v else 0.02)
        tight = dict(scheme="kappa", rtol=1e-9, atol=1e-12)
        hi = solve(scene.replace(**{name: v + h}), FIT_GRID, **tight)
        lo = solve(scene.replace(**{name: v - h}), FIT_GRID, **tight)
        ref = (hi.diagram - lo.diagram) / (2 * h)
        err = float(np.linalg.norm(res.sensitivities[name] - ref) / np.linalg.norm(ref))
        rows.append({"parameter": name, "step": h, "relative_l2_error": err})
        print(f"{name:28s} relative L2 error {err:.2e} (central step {h:g})", flush=True)
    return rows


def part_fit(rounds):
    from mol_drum.inverse import Photometry, camera_diagram, fit
    from mol_drum.verification.inverse_recovery import CAMERA, TRUTH

    data = camera_diagram(solve(TRUTH, Grid(345, 16, 12), scheme="vanleer"), **CAMERA)
    rows = []
    for i in range(rounds):
        start = time.perf_counter()
        solve(Scene.paper())
        row = {"round": i, "default_solve_s": time.perf_counter() - start}
        for jac in ("fd", "sensitivities"):
            res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=CAMERA["blur_mm"]),
                      jacobian=jac)
            row[f"{jac}_fit_s"] = res.wall_s
            row[f"{jac}_solves"] = res.n_solves
            row[f"{jac}_jacobian_s"] = res.timings["jacobian_s"]
            row[f"{jac}_ratio"] = res.wall_s / row["default_solve_s"]
            row[f"{jac}_D"] = res.values["diffusion.surface_axial"]
        rows.append(row)
        print(f"round {i}: default solve {row['default_solve_s']:.2f} s; fit fd "
              f"{row['fd_fit_s']:.2f} s ({row['fd_solves']} solves) = {row['fd_ratio']:.2f}, "
              f"sensitivities {row['sensitivities_fit_s']:.2f} s "
              f"({row['sensitivities_solves']} solves) = {row['sensitivities_ratio']:.2f} "
              "default solves", flush=True)
    return rows


def _write(out, name, rows):
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)


def _figure(name, rows):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    if name == "cost":
        ax.plot([r["n"] for r in rows], [r["ratio"] for r in rows], "o-")
        ax.axhline(4, color="grey", ls=":", label="target: 11 sensitivities <= 4 solves")
        ax.set(xlabel="sensitivities n", ylabel="CPU / plain fit-grade solve")
    elif name == "batch":
        ax.loglog([r["k"] for r in rows], [r["ratio_to_single"] for r in rows], "o-",
                  label="solve_many")
        ax.loglog([r["k"] for r in rows], [r["k"] for r in rows], ":", label="k single solves")
        ax.set(xlabel="scenes k", ylabel="CPU / one fit-grade solve")
    elif name == "error":
        ax.semilogx([r["relative_l2_error"] for r in rows], range(len(rows)), "o")
        ax.set_yticks(range(len(rows)), [r["parameter"] for r in rows])
        ax.axvline(2e-3, color="grey", ls=":", label="target 2e-3")
        ax.set(xlabel="relative L2 error against central differences")
    else:
        for jac in ("fd", "sensitivities"):
            ax.plot([r["round"] for r in rows], [r[f"{jac}_ratio"] for r in rows], "o-",
                    label=f"jacobian={jac!r}")
        ax.axhline(1.5, color="grey", ls=":", label="target 1.5")
        ax.set(xlabel="round", ylabel="fit wall / default solve")
    ax.legend(fontsize=8)
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/benchmark/sensitivities.py")
    p.add_argument("out", nargs="?", default=str(HERE / "2026-12-24_sensitivities"))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--parts", nargs="+", default=["cost", "batch", "error", "fit"],
                   choices=["cost", "batch", "error", "fit"])
    p.add_argument("--batch", nargs="+", type=int, default=[1, 2, 4, 8, 16, 32, 64])
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open("/proc/loadavg") as f:
        print(f"load before: {f.read().split()[:3]}")
    for part in args.parts:
        rows = {"cost": lambda: part_cost(args.rounds),
                "batch": lambda: part_batch(args.rounds, args.batch),
                "error": part_error, "fit": lambda: part_fit(args.rounds)}[part]()
        _write(out, part, rows)
        _figure(part, rows).savefig(out / f"{part}.png", dpi=120)
    with open("/proc/loadavg") as f:
        print(f"load after: {f.read().split()[:3]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
