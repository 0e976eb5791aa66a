"""Predictions with a fit's uncertainty (issue 27 item 3): batched against one solve each.

Usage: python validation/benchmark/predict.py [OUT] [--rounds N] [--grid NX NI NS]
       [--batch 1 4 8 16] [--draws N]

The trial's question (usability-3 § 4): when is the wall uniform to 10 % (``uniform_time``)?
A fit-like object holds the trial's printed fit F2 (its 10 scene parameters and sds, the
covariance diagonal) and its fitted scene run for 70 h with a row every 0.02 h, as the
trial ran it. For each ``batch`` size, ``FitResult.predict``'s linear propagation (1 + 2p =
21 runs) and ``method="sample"`` (``--draws`` runs + 1), CPU and wall time, interleaved
round by round; ratios to batch = 1 in the same round, medians over the rounds. Also one
solve with the 10 forward sensitivities (what a sensitivity gradient would cost) and one
plain solve. Writes OUT/predict.csv and OUT/predict.png and prints the table.
"""

import argparse
import csv
import statistics
import sys
import time
import types
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from mol_drum import Grid, Scene, Solver, solve  # noqa: E402
from mol_drum.inverse.predict import predict  # noqa: E402
from mol_drum.model.params import Observe  # noqa: E402

#: The trial's printed fit F2 (usability-3 § 1): value, sd.
F2 = {"diffusion.surface_axial": (51.313, 0.125), "flow.A[0]": (23.995, 0.0145),
      "flow.A[1]": (3.976, 0.0214), "flow.A[2]": (3.0313, 0.0188),
      "flow.A[3]": (1.4955, 0.0194), "flow.B[0]": (-0.59702, 0.0109),
      "flow.B[1]": (0.39672, 0.0133), "flow.B[2]": (0.0033394, 0.0114),
      "flow.B[3]": (0.31231, 0.013), "geometry.surface_thickness": (3.8964, 0.0128)}
TIE = {"diffusion.surface_radial": "diffusion.surface_axial"}


def trial_fit(grid, solver):
    """A fit-like object (scene, values, covariance, settings) of the trial's F2."""
    values = {k: v for k, (v, _) in F2.items()}
    scene = Scene.paper().replace(**values, duration=70.0,
                                  observe=Observe(diagram_every=0.02, snapshots=()))
    scene = scene.replace(**{"diffusion.surface_radial": values["diffusion.surface_axial"]})
    cov = {a: {b: (F2[a][1] ** 2 if a == b else 0.0) for b in F2} for a in F2}
    settings = types.SimpleNamespace(tie=TIE, fitted_method=lambda: (grid, solver))
    return types.SimpleNamespace(scene=scene, values=values, covariance=cov,
                                 settings=settings)


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - wall, time.process_time() - cpu, out


def run(rounds, grid, solver, batches, draws):
    fake = trial_fit(grid, solver)
    rows = []
    for r in range(rounds):
        wall, cpu, _ = _timed(lambda: solve(fake.scene, grid, solver=solver))
        rows.append({"round": r, "what": "one solve", "batch": 1, "runs": 1, "wall_s": wall,
                     "cpu_s": cpu})
        wall, cpu, _ = _timed(lambda: solve(fake.scene, grid, solver=solver,
                                            sensitivities=list(F2)))
        rows.append({"round": r, "what": "solve with 10 sensitivities", "batch": 1, "runs": 1,
                     "wall_s": wall, "cpu_s": cpu})
        for method in ("linear", "sample"):
            for b in batches:
                wall, cpu, p = _timed(lambda: predict(fake, "uniform_time", method=method,
                                                      n=draws, seed=1, batch=b))
                rows.append({"round": r, "what": method, "batch": b, "runs": p.n_solves,
                             "wall_s": wall, "cpu_s": cpu, "value_h": p.value,
                             "stderr_h": p.stderr})
                print(f"round {r} {method:6s} batch {b:2d}: {p.n_solves} runs, wall "
                      f"{wall:6.1f} s, cpu {cpu:6.1f} s: {p.value:.3f} ± {p.stderr:.3f} h",
                      flush=True)
    return rows


def medians(rows):
    out = []
    keys = list(dict.fromkeys((r["what"], r["batch"]) for r in rows))
    for what, b in keys:
        mine = [r for r in rows if (r["what"], r["batch"]) == (what, b)]
        one = [r for r in rows if (r["what"], r["batch"]) == (what, 1)]
        ratio = [m["cpu_s"] / o["cpu_s"] for m, o in zip(mine, one)]
        row = {"what": what, "batch": b, "runs": mine[0]["runs"],
               "wall_s": statistics.median(r["wall_s"] for r in mine),
               "cpu_s": statistics.median(r["cpu_s"] for r in mine),
               "cpu_ratio_to_batch_1": statistics.median(ratio)}
        if "value_h" in mine[0]:
            row["value_h"], row["stderr_h"] = mine[0]["value_h"], mine[0]["stderr_h"]
        out.append(row)
        print(f"{what:28s} batch {b:2d}: {row['runs']:3d} runs, median cpu {row['cpu_s']:6.1f} "
              f"s, wall {row['wall_s']:6.1f} s, cpu / batch 1 {row['cpu_ratio_to_batch_1']:.2f}"
              + (f"; {row['value_h']:.3f} ± {row['stderr_h']:.3f} h" if "value_h" in row
                 else ""))
    return out


def figure(table):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for what in ("linear", "sample"):
        mine = [r for r in table if r["what"] == what]
        ax.plot([r["batch"] for r in mine], [r["cpu_ratio_to_batch_1"] for r in mine], "o-",
                label=f"{what} ({mine[0]['runs']} runs)")
    ax.set(xscale="log", xlabel="scenes per solve_many run", ylabel="CPU / one solve each",
           ylim=(0, None))
    ax.set_xticks(sorted({r["batch"] for r in table}), [str(b) for b in
                                                         sorted({r["batch"] for r in table})])
    ax.legend(fontsize=8)
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/benchmark/predict.py")
    p.add_argument("out", nargs="?", default=str(HERE / "2026-12-24_predict"))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--grid", nargs=3, type=int, default=[172, 6, 4])
    p.add_argument("--batch", nargs="+", type=int, default=[1, 4, 8, 16])
    p.add_argument("--draws", type=int, default=32)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    grid, solver = Grid(*args.grid), Solver(scheme="kappa")
    with open("/proc/loadavg") as f:
        print(f"load before: {f.read().split()[:3]}; grid {grid}, {solver}")
    rows = run(args.rounds, grid, solver, args.batch, args.draws)
    table = medians(rows)
    for name, data in (("predict_rounds", rows), ("predict", table)):
        keys = list(dict.fromkeys(k for r in data for k in r))
        with open(out / f"{name}.csv", "w", newline="") as f:
            w = csv.DictWriter(f, keys)
            w.writeheader()
            w.writerows(data)
    figure(table).savefig(out / "predict.png", dpi=120)
    with open("/proc/loadavg") as f:
        print(f"load after: {f.read().split()[:3]}")
    return 0 if np.isfinite(table[-1]["cpu_s"]) else 1


if __name__ == "__main__":
    sys.exit(main())
