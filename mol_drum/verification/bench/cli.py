"""``python -m mol_drum.bench``: the work-precision benchmark and scaling study.

Commands (run from the repository root; outputs under ``validation/benchmark/``)::

    python -m mol_drum.bench reference            # the cached reference (slow, once)
    python -m mol_drum.bench                      # work-precision: CSV, PNG, ratios
    python -m mol_drum.bench --quick              # a 1-2 minute subset
    python -m mol_drum.bench rescore              # score the last run again (new reference)
    python -m mol_drum.bench scaling              # time and memory against unknowns
    python -m mol_drum.bench profile --nx 690     # cProfile of one candidate
    python -m mol_drum.bench defaults             # the figures behind mol_drum's defaults

``run`` is the default command. ``python -m mol_drum.bench COMMAND --help`` lists a
command's options; the method and the results are in validation/benchmark/README.md.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

from ...io import tables
from ...model.scene import Scene
from .candidates import BASELINE, candidates, ladder_grid, with_defaults
from .defaults import defaults
from .measure import ROW_FIELDS, SPAWN_INTEGRATORS, machine_info, run_all, warm_up
from .profile import profile_candidate, profiled_candidate
from .reference import (
    load_reference,
    make_reference,
    reference_change,
    reference_scheme,
    save_reference,
)
from .report import report, run_line
from .scaling import scaling

__all__ = ["main", "parser", "with_command", "COMMANDS", "DEFAULT_OUT"]

#: Where the benchmark writes (relative to the working directory).
DEFAULT_OUT = Path("validation") / "benchmark"
COMMANDS = ("run", "rescore", "reference", "scaling", "profile", "defaults")


def _add_out(p, reference=True):
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help=f"output folder (default {DEFAULT_OUT})")
    if reference:
        p.add_argument("--reference", type=Path, default=None,
                       help="reference npz (default OUT/reference.npz)")


def _add_run_outputs(p):
    p.add_argument("--quick", action="store_true",
                   help="the quick subset (its files are named *_quick*)")
    p.add_argument("--raw", type=Path, default=None,
                   help="folder of the runs' raw outputs (default OUT/raw, not committed)")


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m mol_drum.bench`` (one subparser per command)."""
    p = argparse.ArgumentParser(prog="python -m mol_drum.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="work-precision runs, then scored (the default)")
    _add_out(run)
    _add_run_outputs(run)
    run.add_argument("--only", nargs="*", default=None,
                     help="keep candidates whose curve contains any of these strings")
    run.add_argument("--levels", type=int, nargs="*", default=None,
                     help="grid ladder levels (0 = 345x(16+12); default -2..2, quick -2 -1)")
    run.add_argument("--rtols", type=float, nargs="*", default=None,
                     help="tolerances (default 1e-3 1e-4, and 1e-6 for cvode unless quick)")
    run.add_argument("--max-run-s", type=float, default=60.0,
                     help="skip the finer grids of a curve once its predicted run time exceeds "
                          "this (s); a run is killed after 3x this")
    run.add_argument("--baseline-max-s", type=float, default=600.0,
                     help="the budget of one explicit-baseline run (s): predicted longer runs "
                          "are skipped, longer runs killed")

    rescore = sub.add_parser("rescore", help="score the rows of the last run against the "
                                             "reference again")
    _add_out(rescore)
    _add_run_outputs(rescore)

    ref = sub.add_parser("reference", help="solve and save the reference (slow)")
    _add_out(ref)
    ref.add_argument("--scheme", default=None,
                     help="advection scheme (default vanleer)")
    ref.add_argument("--integrator", default="cvode", help="integrator (default cvode)")
    ref.add_argument("--level", type=int, default=3, help="ladder level (default 3)")
    ref.add_argument("--rtol", type=float, default=None, help="rtol (default 1e-6)")
    ref.add_argument("--verify-with", type=Path, default=None,
                     help="a reference npz one level coarser, already computed, to measure the "
                          "change under refinement against (instead of solving it)")

    sc = sub.add_parser("scaling", help="time and memory against unknowns")
    _add_out(sc, reference=False)
    sc.add_argument("--quick", action="store_true", help="three small grids over 0.1 h")
    sc.add_argument("--max-run-s", type=float, default=60.0,
                    help="a sweep run is killed after 10x this (s)")

    prof = sub.add_parser("profile", help="cProfile of one candidate")
    prof.add_argument("--nx", type=int, default=690,
                      help="the ladder grid with about this nx (default 690)")
    prof.add_argument("--scheme", default=None, help="advection scheme (default mol_drum's)")
    prof.add_argument("--integrator", default="cvode",
                      help="integrator, or 'baseline' (default cvode)")
    prof.add_argument("--rtol", type=float, default=None, help="rtol (default mol_drum's)")

    de = sub.add_parser("defaults", help="the figures behind mol_drum's defaults")
    de.add_argument("--reference", type=Path, default=DEFAULT_OUT / "reference.npz",
                    help=f"reference npz (default {DEFAULT_OUT / 'reference.npz'})")
    return p


def main(argv=None) -> int:
    """Entry point of ``python -m mol_drum.bench``; ``run`` when no command is given."""
    given = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(with_command(given))
    out = getattr(args, "out", None)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    ref_path = (getattr(args, "reference", None)
                or (out / "reference.npz" if out is not None else None))
    if args.command == "reference":
        return _reference(args, ref_path)
    if args.command == "scaling":
        return scaling(args.out, args.quick, args.max_run_s)
    if args.command == "profile":
        print(profile_candidate(profiled_candidate(args.nx, args.integrator, args.scheme,
                                                   args.rtol)))
        return 0
    if args.command == "defaults":
        return defaults(ref_path)
    if args.command == "rescore":
        return report(args.out, _stem(args), ref_path, _raw(args), args.quick)
    return _run(args, ref_path, given)


def with_command(argv) -> list:
    """``argv`` with ``run`` in front when it names no command (nor asks for help)."""
    argv = list(argv)
    if argv and (argv[0] in COMMANDS or argv[0] in ("-h", "--help")):
        return argv
    return ["run", *argv]


def _stem(args) -> str:
    return "work_precision_quick" if args.quick else "work_precision"


def _raw(args) -> Path:
    return args.raw or args.out / "raw"


def _reference(args, ref_path) -> int:
    scheme = reference_scheme(args.scheme)
    rtol = 1e-6 if args.rtol is None else args.rtol
    print(f"reference: {scheme} / {args.integrator}, level {args.level} "
          f"({ladder_grid(args.level)}), rtol={rtol:g}, verified against level "
          f"{args.level - 1}", flush=True)
    ref = make_reference(Scene.paper(), args.level, scheme, args.integrator, rtol, rtol * 1e-3,
                         verify=args.verify_with is None)
    if args.verify_with is not None:
        ref["meta"].update(reference_change(load_reference(args.verify_with), ref))
    save_reference(ref, ref_path)
    print(json.dumps(ref["meta"], indent=1))
    print(f"wrote {ref_path} ({ref_path.stat().st_size / 1e6:.2f} MB)")
    return 0


def _select(args) -> tuple[list, list]:
    """The candidates of a run and its ladder levels."""
    levels = args.levels if args.levels is not None else (
        [-2, -1] if args.quick else [-2, -1, 0, 1, 2])
    rtols = args.rtols or [1e-3, 1e-4]
    integrators = ["cvode", "cvode-band", "scipy-bdf"] if args.quick else None
    cands = with_defaults(candidates(levels, rtols, integrators,
                                     extra_rtols=() if args.quick or args.rtols else [1e-6]),
                          levels)
    if args.only:
        cands = [c for c in cands if any(s in c.curve for s in args.only)]
    return cands, levels


def _run(args, ref_path, given) -> int:
    scene = Scene.paper()
    cands, levels = _select(args)
    used_schemes = sorted({c.scheme for c in cands if c.family == "mol"})
    used_integ = sorted({c.integrator for c in cands if c.family == "mol"})
    print(f"{len(cands)} candidate runs; schemes {used_schemes}; integrators {used_integ}",
          flush=True)
    warm = warm_up(scene, used_schemes, [i for i in used_integ if i not in SPAWN_INTEGRATORS],
                   any(c.family == BASELINE for c in cands))
    print(f"warm-up (one-time start-up costs, not counted in any run): {warm:.1f} s",
          flush=True)
    t_start = time.perf_counter()

    def log(cand, row):
        print(f"[{time.perf_counter() - t_start:7.1f} s] {run_line(cand.label, row)}",
              flush=True)

    rows = run_all(cands, scene, _raw(args), args.max_run_s, args.baseline_max_s, on_row=log)
    total = time.perf_counter() - t_start
    stem = _stem(args)
    meta = {"command": "python -m mol_drum.bench " + " ".join(given),
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "machine": machine_info(), "total_s": total, "warm_up_s": warm}
    (args.out / f"{stem}_run.json").write_text(json.dumps(meta, indent=1))
    tables.write_rows(args.out / f"{stem}.csv", rows, ROW_FIELDS)
    print(f"\nbenchmark runs took {total:.0f} s", flush=True)
    if not ref_path.exists():
        if not args.quick:
            print(f"no reference at {ref_path}: run `python -m mol_drum.bench reference`, then "
                  f"`python -m mol_drum.bench rescore` to compute the errors")
            return 0
        lv = max(levels) + 1
        print(f"no reference at {ref_path}: a stand-in on level {lv} "
              f"({reference_scheme()}); errors are only indicative", flush=True)
        save_reference(make_reference(scene, lv, reference_scheme(), verify=False), ref_path)
    return report(args.out, stem, ref_path, _raw(args), args.quick)


if __name__ == "__main__":
    sys.exit(main())
