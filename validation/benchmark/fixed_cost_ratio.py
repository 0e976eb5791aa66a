"""Fixed cost of a solve: the fit-grade solve against the default solve, in the same process.

    PYTHONPATH=. python validation/benchmark/fixed_cost_ratio.py [--rounds 5] [--fit 7]
        [--before /path/to/an/older/checkout | --trees now=. before=/path/...] [--out DIR]

fit-grade: the paper scene, 5 h, 601 diagram rows, kappa on 172 x (6 + 4) (half drum, 860
unknowns), the default integrator and tolerances (what ``mol_drum.inverse.fit`` solves);
default: ``solve()`` with every default (rational3, 600 x (28 + 21), 14,700 unknowns).
Each round solves the fit-grade case ``--fit`` times (median) and the default once, in one
process after a warm-up of both; the ratio is fit / default CPU time (process time) per
round, and the median over rounds is quoted. With ``--trees`` every round runs each tree in
turn, in a fresh interpreter with that tree first on ``sys.path`` (so an older checkout can
be measured against this one, interleaved). ``--before PATH`` instead imports the older
tree's package in this process beside this one and alternates them solve by solve (the
comparison that holds on a loaded machine). Writes ``fixed_cost_ratio.csv`` and
``fixed_cost_ratio.png`` into ``--out``.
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

import numpy as np

TARGET = 0.012


def child(n_fit: int) -> dict:
    import mol_drum as md

    scene = md.Scene.paper()
    fit_grid = md.Grid(172, 6, 4)

    def cpu(**kw):
        c, w = time.process_time(), time.perf_counter()
        res = md.solve(scene, **kw)
        return time.process_time() - c, time.perf_counter() - w, res

    cpu(grid=fit_grid, scheme="kappa")        # warm-up: lazy imports, first allocations
    fits = [cpu(grid=fit_grid, scheme="kappa") for _ in range(n_fit)]
    default = cpu()
    f_cpu = float(np.median([f[0] for f in fits]))
    f_wall = float(np.median([f[1] for f in fits]))
    return {"fit_cpu_s": f_cpu, "fit_wall_s": f_wall, "default_cpu_s": default[0],
            "default_wall_s": default[1], "ratio_cpu": f_cpu / default[0],
            "ratio_wall": f_wall / default[1], "fit_steps": fits[0][2].stats["steps"],
            "default_steps": default[2].stats["steps"], "load1": os.getloadavg()[0]}


def in_process(before: str, rounds: int, n_fit: int) -> list[dict]:
    """Both trees in this process, interleaved solve by solve: the package of ``before`` is
    copied to a temporary folder as ``mol_drum_before`` (mol_drum imports itself only
    relatively) and imported beside this tree's ``mol_drum``."""
    import importlib
    import shutil
    import tempfile

    tmp = tempfile.mkdtemp()
    shutil.copytree(Path(before) / "mol_drum", Path(tmp) / "mol_drum_before")
    sys.path.insert(0, tmp)
    trees = {"now": importlib.import_module("mol_drum"),
             "before": importlib.import_module("mol_drum_before")}
    cases = {"fit": dict(grid=(172, 6, 4), scheme="kappa"), "default": {}}

    def cpu(md, case):
        kw = dict(cases[case])
        if "grid" in kw:
            kw["grid"] = md.Grid(*kw["grid"])
        c = time.process_time()
        md.solve(md.Scene.paper(), **kw)
        return time.process_time() - c

    for md in trees.values():
        cpu(md, "fit")
    rows = []
    for rnd in range(rounds):
        order = list(trees.items()) if rnd % 2 == 0 else list(trees.items())[::-1]
        got = {label: {"fit": [], "default": None} for label in trees}
        for _ in range(n_fit):                       # fit-grade solves alternate one by one
            for label, md in order:
                got[label]["fit"].append(cpu(md, "fit"))
        for label, md in order:
            got[label]["default"] = cpu(md, "default")
        for label in trees:
            f = float(np.median(got[label]["fit"]))
            d = got[label]["default"]
            rows.append({"tree": label, "round": rnd, "fit_cpu_s": f, "default_cpu_s": d,
                         "ratio_cpu": f / d, "load1": os.getloadavg()[0]})
            print(f"round {rnd} {label:8s}: fit-grade {1e3 * f:6.1f} ms CPU, default "
                  f"{d:5.2f} s CPU, ratio {f / d:.4f}, load {rows[-1]['load1']:.1f}", flush=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--fit", type=int, default=7, help="fit-grade solves per round")
    p.add_argument("--trees", nargs="+", default=["now=."], help="LABEL=PATH ...")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent))
    p.add_argument("--before", help="an older checkout, measured in this process, "
                   "interleaved with this tree (instead of --trees)")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.fit)))
        return 0
    trees = [t.split("=", 1) for t in a.trees]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    if a.before:
        trees = [("now", "."), ("before", a.before)]
        rows = in_process(a.before, a.rounds, a.fit)
        with (out / "fixed_cost_ratio.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    for rnd in range(0 if a.before else a.rounds):
        for label, path in trees:
            env = {**os.environ, "PYTHONPATH": str(Path(path).resolve())}
            r = subprocess.run([sys.executable, __file__, "--child", "--fit", str(a.fit)],
                               env=env, capture_output=True, text=True, check=True)
            row = {"tree": label, "round": rnd, **json.loads(r.stdout.strip().splitlines()[-1])}
            rows.append(row)
            print(f"round {rnd} {label:8s}: fit-grade {1e3 * row['fit_cpu_s']:6.1f} ms CPU, "
                  f"default {row['default_cpu_s']:5.2f} s CPU, ratio {row['ratio_cpu']:.4f} "
                  f"(wall {row['ratio_wall']:.4f}), load {row['load1']:.1f}", flush=True)
            with (out / "fixed_cost_ratio.csv").open("w", newline="") as f:   # as it goes
                w = csv.DictWriter(f, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
    print(f"\nmedians over {a.rounds} rounds (target fit / default <= {TARGET}):")
    med = {}
    for label, _ in trees:
        rs = [r for r in rows if r["tree"] == label]
        med[label] = {k: float(np.median([r.get(k, np.nan) for r in rs]))
                      for k in ("fit_cpu_s", "default_cpu_s", "ratio_cpu", "ratio_wall")}
        m = med[label]
        print(f"  {label:8s} fit-grade {1e3 * m['fit_cpu_s']:6.1f} ms, default "
              f"{m['default_cpu_s']:5.2f} s, ratio CPU {m['ratio_cpu']:.4f}, wall "
              f"{m['ratio_wall']:.4f}")
    if len(trees) > 1:
        a0, b0 = trees[0][0], trees[1][0]
        pair = [r0["fit_cpu_s"] / r1["fit_cpu_s"] for r0 in rows for r1 in rows
                if r0["tree"] == a0 and r1["tree"] == b0 and r0["round"] == r1["round"]]
        print(f"  fit-grade CPU {a0} / {b0}: {np.median(pair):.3f} (median of rounds)")
        pair = [r0["default_cpu_s"] / r1["default_cpu_s"] for r0 in rows for r1 in rows
                if r0["tree"] == a0 and r1["tree"] == b0 and r0["round"] == r1["round"]]
        print(f"  default CPU {a0} / {b0}: {np.median(pair):.3f} (median of rounds)")
    _plot(rows, [t[0] for t in trees], out / "fixed_cost_ratio.png")
    print(f"wrote {out / 'fixed_cost_ratio.csv'} and {out / 'fixed_cost_ratio.png'}")
    return 0


def _plot(rows, labels, path):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    for k, label in enumerate(labels):
        rs = [r for r in rows if r["tree"] == label]
        ax.plot([r["round"] for r in rs], [r["ratio_cpu"] for r in rs], "o-", label=label)
        bx.bar(k, 1e3 * np.median([r["fit_cpu_s"] for r in rs]), color=f"C{k}")
    ax.axhline(TARGET, color="k", ls=":", lw=1, label=f"target {TARGET}")
    ax.set_xlabel("round")
    ax.set_ylabel("fit-grade / default, CPU")
    ax.legend(fontsize=8)
    bx.set_xticks(range(len(labels)), labels)
    bx.set_ylabel("fit-grade solve, ms CPU (median)")
    fig.suptitle("kappa 172 x (6+4) 5 h vs the default solve; load "
                 f"{np.median([r['load1'] for r in rows]):.1f}", fontsize=9)
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    raise SystemExit(main())
