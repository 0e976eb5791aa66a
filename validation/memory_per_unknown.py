"""Peak memory per unknown of the default path, the figure behind mol_drum/run/budget.py.

Each size runs in its own process (0.02 h, no diagram, no snapshot, whole drum); the peak RSS
(ru_maxrss) is printed and written to validation/memory_per_unknown.csv with the slope
between the two largest sizes. Usage: python validation/memory_per_unknown.py
"""

import csv
import subprocess
import sys
from pathlib import Path

CHILD = """
import resource, sys
import mol_drum as m
nx, ni, ns = map(int, sys.argv[1:4])
r = m.solve(m.Scene(duration=0.02, observe=m.Observe(diagram_every=None, snapshots=())),
            m.Grid(nx, ni, ns), symmetry=False)
print(r.stats["n"], resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""
SIZES = [(2000, 20, 10), (4000, 30, 20)]


def main():
    root = Path(__file__).resolve().parents[1]
    rows = []
    for size in SIZES:
        out = subprocess.run([sys.executable, "-c", CHILD, *map(str, size)], check=True,
                             capture_output=True, text=True, cwd=root,
                             env={"PYTHONPATH": str(root)}).stdout.split()
        n, peak = int(out[0]), int(out[1])
        rows.append({"grid": "x".join(map(str, size)), "unknowns": n, "peak_bytes": peak})
        print(f"{rows[-1]['grid']:>12}  {n:>9,} unknowns  peak {peak / 2**20:8.1f} MiB")
    slope = (rows[-1]["peak_bytes"] - rows[-2]["peak_bytes"]) / (
        rows[-1]["unknowns"] - rows[-2]["unknowns"])
    print(f"slope {slope:.0f} bytes per unknown")
    with open(root / "validation" / "memory_per_unknown.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ["grid", "unknowns", "peak_bytes"])
        w.writeheader()
        w.writerows(rows)
        f.write(f"# slope bytes per unknown,{slope:.0f}\n")


if __name__ == "__main__":
    main()
