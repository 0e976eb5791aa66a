"""The allocator's share of a solve: glibc's thresholds as Python leaves them, as dask's
nanny sets them, and as mol_drum tunes them (``mol_drum.batch.tune_malloc``).

    PYTHONPATH=. python validation/benchmark/malloc.py [--rounds 3] [--repeats 7] [--out DIR]

Cases, each solved in a fresh interpreter (``python -c``) so that no allocator state is
shared, the cases interleaved round by round:

- ``python``: nothing set (what a library call in your own process gets);
- ``tuned``: ``tune_malloc()`` first (the command line, pool and dask workers of mol_drum);
- ``dask-env``: ``MALLOC_TRIM_THRESHOLD_=65536`` in the environment, as dask's nanny starts
  a worker;
- ``dask-env+tuned``: the same, then ``tune_malloc()`` (a tuned dask worker).

Grids: the fit-grade solve (kappa, 172 x (6 + 4)), the 1 mm grid 345 x (16 + 12) and the
default 600 x (28 + 21), all the paper scene, 5 h, half drum. Per case and grid: the median
CPU time (process time) of ``--repeats`` solves after one warm-up, and the median over
rounds. Prints the ratios to ``python`` and writes ``malloc.csv`` and ``malloc.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

GRIDS = {"fit-grade": ((172, 6, 4), "kappa"), "1 mm": ((345, 16, 12), None),
         "default": (None, None)}
CASES = {"python": ({}, False), "tuned": ({}, True),
         "dask-env": ({"MALLOC_TRIM_THRESHOLD_": "65536"}, False),
         "dask-env+tuned": ({"MALLOC_TRIM_THRESHOLD_": "65536"}, True)}

CHILD = """
import json, statistics, sys, time
if {tuned}:
    from mol_drum.batch.malloc import tune_malloc
    assert tune_malloc()
import mol_drum as md
scene = md.Scene.paper()
out = {{}}
for name, (grid, scheme) in {grids}.items():
    args = (scene,) if grid is None else (scene, md.Grid(*grid))
    kw = {{}} if scheme is None else {{"scheme": scheme}}
    md.solve(*args, **kw)
    ts = []
    for _ in range({repeats} if grid is not None else max(3, {repeats} // 2)):
        c0 = time.process_time()
        md.solve(*args, **kw)
        ts.append(time.process_time() - c0)
    out[name] = statistics.median(ts)
print(json.dumps(out))
"""


def child(case: str, repeats: int) -> dict:
    env_extra, tuned = CASES[case]
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    env.update(env_extra, PYTHONPATH=str(ROOT))
    code = CHILD.format(tuned=tuned, grids=GRIDS, repeats=repeats)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def plot(summary: dict, path: Path, title: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.4), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / len(CASES)
    for k, case in enumerate(CASES):
        vals = [summary[case][g] / summary["python"][g] for g in GRIDS]
        xs = [i + k * width for i in range(len(GRIDS))]
        ax.bar(xs, vals, width, label=case)
        for x, v in zip(xs, vals):
            ax.text(x, v, f"{v:.2f}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(GRIDS))], list(GRIDS))
    ax.set_ylabel("CPU of a solve / python's (median)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/benchmark/malloc.py")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--out", type=Path, default=HERE)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for r in range(args.rounds):
        for case in CASES:
            load = os.getloadavg()[0]
            times = child(case, args.repeats)
            rows.append({"round": r, "case": case, "load1": load,
                         **{f"{g}_cpu_s": times[g] for g in GRIDS}})
            print(f"round {r} {case:15s} " + ", ".join(
                f"{g} {times[g] * 1e3:8.2f} ms" for g in GRIDS) + f"  load {load:.1f}",
                flush=True)
    with (args.out / "malloc.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = {c: {g: statistics.median(r[f"{g}_cpu_s"] for r in rows if r["case"] == c)
                   for g in GRIDS} for c in CASES}
    print(f"\nmedians over {args.rounds} rounds (CPU per solve; ratio to python):")
    for case in CASES:
        print(f"  {case:15s} " + ", ".join(
            f"{g} {summary[case][g] * 1e3:.2f} ms ({summary[case][g] / summary['python'][g]:.2f}x)"
            for g in GRIDS))
    plot(summary, args.out / "malloc.png",
         f"allocator cases, {args.rounds} rounds x {args.repeats} solves, one interpreter each")
    print(f"wrote {args.out / 'malloc.csv'} and {args.out / 'malloc.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
