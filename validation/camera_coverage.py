"""Coverage of the fit's total error bars over replicate camera-frame records.

Usage: python validation/camera_coverage.py [OUT] [--seeds 1,2,3,4] [--no-dark] [--workers W]
                                            [--tag TAG] [--rig FIELD=VALUE,...]

Each replicate (:mod:`mol_drum.verification.camera_coverage`) is the recovery truth as 600
JPEG frames (4:2:0, EXIF clock, one frame dropped) of blue beads on cream under a lamp
brighter on one side that drifts and flickers in the raw light, on a black level, with a
noisy flat field and a lens-cap dark frame, 450 pixel columns on 345 mm; read by
``Diagram.from_frames`` (luma, invert, flat, the dark frame unless ``--no-dark``); fitted
with ``Photometry.camera()`` and the blur free; ``FitResult.systematics()`` gives
``total_stderr``. Prints per parameter the shares within 1 and 2 sd (the fit's and the
total), D's mean z and error, the thickness's error, and the acceptance; writes
OUT/camera_coverage[_TAG].csv (every replicate and parameter), ..._summary.csv and .png
(default OUT: validation/). Each replicate appends its rows as it finishes, so a run cut
short keeps what it did.
"""

import argparse
import csv
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mol_drum.verification import camera_coverage as cc  # noqa: E402

FIELDS = ["seed", "dark", "photometry", "parameter", "true", "fitted", "stderr",
          "total_stderr", "z", "z_total", "largest"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python validation/camera_coverage.py")
    p.add_argument("out", nargs="?", default=str(ROOT / "validation"))
    p.add_argument("--seeds", default="1,2,3,4", help="replicate seeds, comma-separated")
    p.add_argument("--no-dark", action="store_true", help="read without the dark frame")
    p.add_argument("--workers", type=int, default=0, help="processes for the solves")
    p.add_argument("--tag", default=None, help="suffix of the output files")
    p.add_argument("--photometry", default="camera", choices=cc.PHOTOMETRIES,
                   help="the fit's camera model: the preset, or Photometry() (blur free)")
    p.add_argument("--no-systematics", action="store_true",
                   help="the fits alone (statistical sd; no total)")
    p.add_argument("--rig", default="",
                   help="fields of the camera rig to change, e.g. exposure=1.0,flat_grain=0 "
                        "(mol_drum.verification.camera_coverage.Rig; drop=none keeps every "
                        "frame)")
    p.add_argument("--summarise", action="store_true",
                   help="only summarise an existing CSV (no fits)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "camera_coverage" + (f"_{args.tag}" if args.tag else "")
    table_path = out / f"{stem}.csv"
    if not args.summarise:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
        _fit(seeds, not args.no_dark, args.workers, table_path, args.photometry,
             not args.no_systematics, _rig(args.rig))
    table = _read(table_path)
    summary = cc.summarise_total(table)
    _report(summary, out / f"{stem}_summary.csv")
    _variants(table)
    _figure(summary, table).savefig(out / f"{stem}.png", dpi=120)
    print(f"wrote {table_path}, {stem}_summary.csv, {stem}.png")
    return 0


def _rig(text):
    """The Rig of ``--rig FIELD=VALUE,...`` (numbers; ``drop=none``)."""
    import dataclasses

    known = {f.name: f for f in dataclasses.fields(cc.Rig)}
    changes = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, _, value = item.partition("=")
        if key not in known or not value:
            raise SystemExit(f"--rig: {item!r} is not FIELD=VALUE with FIELD one of "
                             f"{', '.join(known)}")
        changes[key] = (None if value.lower() == "none" else
                        int(value) if key in ("quality", "drop") else float(value))
    return cc.Rig(**changes)


def _fit(seeds, dark, workers, table_path, photometry, systematics, rig):
    from concurrent.futures import ProcessPoolExecutor

    from mol_drum.run.solve import solve
    from mol_drum.verification.inverse_recovery import TRUTH

    begin = time.perf_counter()
    truth = solve(TRUTH)
    print(f"truth solved with the defaults in {time.perf_counter() - begin:.1f} s", flush=True)
    pool = ProcessPoolExecutor(workers) if workers > 0 else None
    try:
        for seed in seeds:
            rows, _ = cc.camera_coverage_study([seed], dark=dark, executor=pool, rig=rig,
                                               truth_run=truth, photometry=photometry,
                                               systematics=systematics,
                                               log=lambda m: print(m, flush=True))
            new = not table_path.exists()
            fields = FIELDS + sorted({k for r in rows for k in r if k.startswith("shift:")})
            if not new:             # the columns of the file's header
                with open(table_path, newline="") as f:
                    fields = next(csv.reader(f))
            with open(table_path, "a", newline="") as f:
                w = csv.DictWriter(f, fields, extrasaction="ignore")
                if new:
                    w.writeheader()
                w.writerows({k: r.get(k) for k in fields} for r in rows)
    finally:
        if pool is not None:
            pool.shutdown()


def _read(path):
    rows = list(csv.DictReader(open(path, newline="")))
    num = ("true", "fitted", "stderr", "total_stderr", "z", "z_total")
    return [{**r, **{k: float(r[k] or "nan") for k in r if k in num or k.startswith("shift:")}}
            for r in rows]


def _report(summary, path):
    keys = ["n", "within1", "within2", "within1_total", "within2_total", "mean_z",
            "mean_z_total"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["parameter"] + keys)
        for name, row in summary.items():
            w.writerow([name] + [row[k] for k in keys])
    print(f"{'parameter':28s} {'n':>3s}  within 1 / 2 sd   within 1 / 2 total sd   mean z "
          "(sd, total)")
    for name, row in summary.items():
        print(f"{name:28s} {row['n']:3d}  {100 * row['within1']:5.0f} / {100 * row['within2']:3.0f}"
              f" %      {100 * row['within1_total']:5.0f} / {100 * row['within2_total']:3.0f} %"
              f"        {row['mean_z']:+.2f}, {row['mean_z_total']:+.2f}")
    a = summary["all"]
    print(f"D: mean z (total) {a['D_mean_z']:+.2f} (statistical "
          f"{a['D_mean_z_statistical']:+.2f}), mean error {a['D_error_percent']:+.3f} % "
          f"(largest {a['D_max_error_percent']:.3f} %); thickness mean error "
          f"{a['thickness_error_mm']:+.4f} mm")
    print(f"acceptance ({cc.ACCEPT}): {'PASS' if cc.passed(summary) else 'FAIL'}")


def _variants(table):
    """What each systematics variant does to D and the thickness (mean over replicates):
    the evidence behind Photometry.camera()'s choices."""
    names = sorted({k for r in table for k in r if k.startswith("shift:")})
    if not names:
        return
    print("mean shift of the refit under each variant (its value - the fit's):")
    for par, unit in ((cc.D_NAME, "%"), (cc.H_NAME, "mm")):
        sel = [r for r in table if r["parameter"] == par]
        for k in names:
            shift = [r[k] for r in sel if r[k] == r[k]]
            if not shift:
                continue
            sd = sum(r["stderr"] for r in sel) / len(sel)
            m = sum(shift) / len(shift)
            shown = 100 * m / sel[0]["true"] if unit == "%" else m
            print(f"  {par.split('.')[-1]:18s} {k[6:]:16s} {shown:+.3f} {unit} "
                  f"({m / sd:+.2f} sd)")


def _figure(summary, table):
    import numpy as np
    from matplotlib.figure import Figure

    names = list(summary)
    fig = Figure(figsize=(11.0, 3.8), layout="constrained")
    ax, bx = fig.subplots(1, 2, width_ratios=(2.2, 1))
    k = np.arange(len(names))
    for off, key, label in ((-0.3, "within1", "1 sd (fit)"), (-0.1, "within1_total", "1 total sd"),
                            (0.1, "within2", "2 sd (fit)"), (0.3, "within2_total", "2 total sd")):
        ax.bar(k + off, [100 * summary[n][key] for n in names], 0.2, label=label)
    ax.axhline(68.3, color="k", lw=0.8, ls="--")
    ax.axhline(95.4, color="k", lw=0.8, ls=":")
    ax.set_xticks(k, [n.split(".")[-1] for n in names], rotation=45, ha="right")
    ax.set_ylabel("share within (%)")
    ax.set_title(f"camera-realism coverage, {summary['all']['n']} values (dashed 68 %, "
                 "dotted 95 %)", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    params = [n for n in names if n != "all"]
    for i, n in enumerate(params):
        for key, style, label in (("z", "s", "fit's sd"), ("z_total", "o", "total sd")):
            z = [r[key] for r in table if r["parameter"] == n and r[key] == r[key]]
            bx.plot(z, np.full(len(z), i), style, ms=4, mfc="none" if key == "z" else None,
                    color="tab:orange" if key == "z" else "tab:blue",
                    label=label if i == 0 else None)
    bx.axvspan(-2, 2, color="0.9")
    bx.set_yticks(range(len(params)), [n.split(".")[-1] for n in params], fontsize=7)
    bx.set_xlabel("(fitted - true) / sd")
    bx.legend(fontsize=7)
    return fig


if __name__ == "__main__":
    raise SystemExit(main())
