"""Peak memory of whole `analyse` commands against mol_drum/analysis/memory.py's estimate.

The input is the paper scene's diagram (5 h, 115 cells, noise 0.02) stretched to each size
as a grey (or RGB) PNG (tracer dark, read with --invert), or cut into camera frames. Each case runs
``python -m mol_drum analyse`` in a fresh child; its peak RSS comes from
``resource.getrusage(RUSAGE_CHILDREN)`` of a wrapper that ran only that child. The estimate
is what ``analyse`` prints (``memory    estimated``). Prints a table and writes
validation/memory_analyse_peak.csv (a case not rerun keeps its row). Usage:
python validation/memory_analyse_peak.py [CASE ...]
"""

import csv
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from peak_memory import peak_and_estimate
from PIL import Image

#: name -> (kind, rows, columns, extra options)
CASES = {
    "image 601 x 690": ("image", 601, 690, []),
    "image 1500 x 2000": ("image", 1500, 2000, []),
    "image 3000 x 3000": ("image", 3000, 3000, []),
    "image 3000 x 3000, --rebin 600,690": ("image", 3000, 3000, ["--rebin", "600,690"]),
    "colour image 3000 x 3000, --rebin 600,690": ("colour", 3000, 3000,
                                                  ["--rebin", "600,690"]),
    "300 frames of 80 x 690": ("frames", 300, 690, []),
}


def _phi(root):
    """The paper scene's diagram phi (601, 115), cached beside the script's outputs."""
    cache = Path(tempfile.gettempdir()) / "mol_drum_memory_analyse_phi.npy"
    if not cache.exists():
        part = cache.with_name(f"{cache.stem}.{os.getpid()}.npy")   # then renamed: atomic
        code = ("import numpy as np, sys; from mol_drum import Scene, Grid, solve; "
                "r = solve(Scene.paper(), Grid(115, 6, 4)); np.save(sys.argv[1], r.diagram)")
        subprocess.run([sys.executable, "-c", code, str(part)], check=True, cwd=root,
                       env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})
        os.replace(part, cache)
    return np.load(cache)


def _stretched(phi, rows, cols, seed=0):
    """``phi`` on rows x cols pixels (linear interpolation), as dark-on-white grey levels."""
    t = np.linspace(0, phi.shape[0] - 1, rows)
    x = np.linspace(0, phi.shape[1] - 1, cols)
    along = np.array([np.interp(x, np.arange(phi.shape[1]), row) for row in phi])
    full = np.array([np.interp(t, np.arange(phi.shape[0]), col) for col in along.T]).T
    img = 0.9 - 0.7 * full + 0.02 * np.random.default_rng(seed).standard_normal(full.shape)
    return np.round(255 * np.clip(img, 0, 1)).astype(np.uint8)


def _input(kind, rows, cols, work, phi):
    grey = _stretched(phi, rows, cols)
    if kind in ("image", "colour"):
        path = work / f"{kind}_{rows}x{cols}.png"
        Image.fromarray(grey if kind == "image" else np.stack([grey] * 3, -1)).save(path)
        return [str(path), "--t-h", "0,5"]
    folder = work / f"frames_{rows}x{cols}"
    folder.mkdir()
    for i, row in enumerate(grey):
        Image.fromarray(np.tile(row, (80, 1))).save(folder / f"frame_{i:04d}.png")
    return [str(folder), "--cols", f"0,{cols}", "--rows", "20,60", "--every-h",
            repr(5.0 / (rows - 1))]


def measure(name, root, work, phi):
    kind, rows, cols, extra = CASES[name]
    out = work / re.sub(r"[^a-z0-9]+", "_", name)
    peak, estimate = peak_and_estimate(name, [
        "analyse", *_input(kind, rows, cols, work, phi), "--x-mm", "0,345", "--invert",
        "--quiet", "--out", str(out), *extra], root)
    return {"case": name, "values": rows * cols, "peak_MiB": round(peak / 2**20, 1),
            "estimate_MiB": round(estimate / 2**20, 1),
            "estimate_over_peak": round(estimate / peak, 3)}


def main(names=None):
    root = Path(__file__).resolve().parents[1]
    phi = _phi(root)
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for name in names or CASES:
            rows.append(measure(name, root, Path(work), phi))
            r = rows[-1]
            print(f"{r['case']:>36}  peak {r['peak_MiB']:8.1f} MiB  estimate "
                  f"{r['estimate_MiB']:8.1f} MiB  ratio {r['estimate_over_peak']:.2f}",
                  flush=True)
    path = root / "validation" / "memory_analyse_peak.csv"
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
