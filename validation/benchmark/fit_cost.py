"""The 12-parameter recovery fit's cost against one default 5 h solve, in the same run.

Usage: python validation/benchmark/fit_cost.py [OUT] [--rounds N]

Each round times, one after the other so both see the same load, the default solve of the
paper scene (``solve(Scene.paper())``: 600 x (28 + 21), rational3, half drum) and the
recovery fit of :mod:`mol_drum.verification.inverse_recovery` (defaults, serial). Prints the
median wall times, their ratio (the target of issue 20 item 3: <= 2) and the fit's solves by
stage; writes OUT/fit_cost.csv and OUT/fit_cost.png (default OUT: this folder).
"""

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from mol_drum import Grid, Scene, solve  # noqa: E402
from mol_drum.inverse import Photometry, camera_diagram, fit  # noqa: E402
from mol_drum.verification.inverse_recovery import CAMERA, TRUTH  # noqa: E402


class _Stages:
    """Counts the fit's solves by stage (the Progress protocol)."""

    def __init__(self):
        self.last, self.stages = 0, {}

    def update(self, done, total, **info):
        stage = info.get("stage", "?")
        self.stages[stage] = self.stages.get(stage, 0) + done - self.last
        self.last = done

    def close(self):
        pass


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/benchmark/fit_cost.py")
    p.add_argument("out", nargs="?", default=str(HERE))
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    data = camera_diagram(solve(TRUTH, Grid(345, 16, 12), scheme="vanleer"), **CAMERA)
    rows = []
    for i in range(args.rounds):
        start = time.perf_counter()
        solve(Scene.paper())
        solve_s = time.perf_counter() - start
        stages = _Stages()
        res = fit(data, Scene.paper(), photometry=Photometry(blur_mm=CAMERA["blur_mm"]),
                  progress=stages)
        rows.append({"round": i, "default_solve_s": solve_s, "fit_s": res.wall_s,
                     "ratio": res.wall_s / solve_s, "n_solves": res.n_solves,
                     **{f"solves_{k}": v for k, v in sorted(stages.stages.items())},
                     **{k: v for k, v in res.timings.items()}})
        print(f"round {i}: default solve {solve_s:.2f} s, fit {res.wall_s:.2f} s "
              f"({res.n_solves} solves: {stages.stages}), ratio {rows[-1]['ratio']:.2f}",
              flush=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "fit_cost.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)
    med = {k: statistics.median(r[k] for r in rows) for k in ("default_solve_s", "fit_s",
                                                              "ratio")}
    print(f"median: default solve {med['default_solve_s']:.2f} s, fit {med['fit_s']:.2f} s, "
          f"ratio {med['ratio']:.2f} (target <= 2)")
    _figure(rows).savefig(out / "fit_cost.png", dpi=120)
    return 0


def _figure(rows):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 3.6), layout="constrained")
    ax = fig.subplots()
    parts = ("residual_s", "jacobian_s", "other_s")     # residual_s holds the polish
    bottom = [0.0] * len(rows)
    for part in parts:
        v = [r.get(part, 0.0) for r in rows]
        ax.bar([f"fit {r['round']}" for r in rows], v, bottom=bottom, label=part)
        bottom = [a + b for a, b in zip(bottom, v)]
    ax.bar([f"solve {r['round']}" for r in rows], [r["default_solve_s"] for r in rows],
           color="k", label="default 5 h solve")
    ax.set_ylabel("wall time (s)")
    ax.set_title("recovery fit vs one default solve (same run)", fontsize=9)
    ax.legend(fontsize=7)
    return fig


if __name__ == "__main__":
    raise SystemExit(main())
