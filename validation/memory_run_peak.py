"""Peak memory of whole `run` commands against mol_drum/run/budget.py's estimate.

Each case runs ``python -m mol_drum run`` in a fresh child; its peak RSS comes from
``resource.getrusage(RUSAGE_CHILDREN)`` of a small wrapper process that ran only that
child. The estimate is what ``run`` prints (``memory    estimated``). Prints a table and
writes validation/memory_run_peak.csv (a case not rerun keeps its row). Usage:
python validation/memory_run_peak.py [CASE ...]
"""

import csv
import re
import sys
import tempfile
from pathlib import Path

from peak_memory import peak_and_estimate

#: name -> (scene file text, grid, extra flags)
CASES = {
    "rows": ("duration = 1.0\n[observe]\ndiagram_every = 0.0001\n", "300,4,3", []),
    "rows, no figures": ("duration = 1.0\n[observe]\ndiagram_every = 0.0001\n", "300,4,3",
                         ["--no-figures"]),
    "snapshots": ("duration = 0.2\n[observe]\ndiagram_every = 0.01\nsnapshots = ["
                  + ", ".join(f"{0.004 * i:.3f}" for i in range(1, 41)) + "]\n",
                  "600,28,21", []),
    "unknowns": ("duration = 0.02\n[observe]\ndiagram_every = 0.01\n", "3000,40,30", []),
    # reliability-3 R3-15: 20,000 snapshot times on a small grid (estimate / peak was 0.76)
    "many snapshots, no figures": (
        "duration = 1.0\n[observe]\ndiagram_every = 0.01\nsnapshots = ["
        + ", ".join(repr(round(5e-5 * i, 6)) for i in range(1, 20001)) + "]\n",
        "60,4,3", ["--no-figures"]),
    "2,000 snapshots": (
        "duration = 1.0\n[observe]\ndiagram_every = 0.01\nsnapshots = ["
        + ", ".join(repr(round(5e-4 * i, 6)) for i in range(1, 2001)) + "]\n",
        "60,4,3", []),
}
# The pulse count and the flow's harmonics, on the same small run (issue 28: are they worth
# counting in the estimate?).
_SMALL = "duration = 0.1\n[observe]\ndiagram_every = 0.01\n"
for _n in (7, 10**4, 10**5, 10**6, 3 * 10**6):
    CASES[f"{_n:,} pulses"] = (_SMALL + f"[initial]\ncount = {_n}\n", "60,4,3",
                               ["--no-figures"])
for _k in (10**3, 10**4, 10**5, 3 * 10**5):
    CASES[f"{_k:,} harmonics"] = (
        _SMALL + "[flow]\nA = [20.0" + ", 0.0" * (_k - 1) + "]\nB = [0.0]\n", "60,4,3",
        ["--no-figures"])


def measure(name, root, work):
    text, grid, flags = CASES[name]
    scene = work / f"{re.sub(r'[^a-z0-9]+', '_', name)}.toml"
    scene.write_text(text, encoding="utf-8")
    out = work / scene.stem
    peak, estimate = peak_and_estimate(name, [
        "run", str(scene), "--grid", grid, "--quiet", "--memory-limit", "none", "--out",
        str(out), *flags], root)
    return {"case": name, "grid": grid, "peak_MiB": round(peak / 2**20, 1),
            "estimate_MiB": round(estimate / 2**20, 1),
            "estimate_over_peak": round(estimate / peak, 3)}


def main(names=None):
    root = Path(__file__).resolve().parents[1]
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for name in names or CASES:
            rows.append(measure(name, root, Path(work)))
            r = rows[-1]
            print(f"{r['case']:>18}  grid {r['grid']:>10}  peak {r['peak_MiB']:8.1f} MiB  "
                  f"estimate {r['estimate_MiB']:8.1f} MiB  ratio {r['estimate_over_peak']:.2f}")
    path = root / "validation" / "memory_run_peak.csv"
    kept = {}
    if path.exists():               # cases not rerun keep their last measurement
        with open(path, newline="") as f:
            kept = {r["case"]: r for r in csv.DictReader(f)}
    kept.update({r["case"]: r for r in rows})
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(kept[name] for name in CASES if name in kept)


if __name__ == "__main__":
    main(sys.argv[1:] or None)
