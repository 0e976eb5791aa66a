"""``python -m mol_drum.validate [--quick] [--out DIR]``: the evidence that the solver is right.

Each entry of :data:`CHECKS` measures one figure and judges it against a threshold; the
suite prints one row per check (name, measured value, threshold, PASS/FAIL, the numbers
behind it) and exits with status 0 only if every row passes. A row whose figure is reported
rather than judged (e.g. the overshoot of an unbounded scheme) prints INFO and cannot fail.
``--quick`` runs every check on coarse grids (CI runs it); the default mode uses finer
grids and prints its elapsed time. ``--out DIR`` writes ``report.csv`` and the figures
(convergence curves, baseline versus method-of-lines diagram and cross-section, tracer
drift versus time, the paper's checks). What each check proves: ``validation/README.md``.

Checks that depend on the advection scheme are registered once per entry of
:data:`mol_drum.SCHEMES` and use the scheme's declared ``order`` and ``bounded``. The cases
are in :mod:`.cases` (one module per family), the figures in :mod:`.figures`.
"""

from __future__ import annotations

import argparse
import sys
import time
from functools import partial
from pathlib import Path

from ...io.tables import write_rows
from ...numerics.schemes import SCHEMES
from ...run.progress import as_progress
from . import cases
from .cases import FULL, QUICK, Context, Row, Settings

__all__ = ["CHECKS", "run", "format_table", "summary", "write_csv", "main", "QUICK", "FULL",
           "Row", "Settings", "Context"]


def _registry() -> dict:
    schemes = list(SCHEMES)
    checks = {}
    for s in schemes:
        checks[f"conservation[{s}]"] = partial(cases.conservation.conservation, scheme=s)
    checks["baseline-drift-order[equal-spacing]"] = cases.baseline_drift_order
    checks["baseline-drift-order[unequal-spacing]"] = cases.baseline_drift_stall
    for s in schemes:
        checks[f"agreement[{s}]"] = partial(cases.agreement.agreement, scheme=s)
    for method in ("mol", "baseline"):
        checks[f"analytic-axial[{method}]"] = partial(cases.analytic_axial, method=method)
    for method in ("mol", "baseline"):
        checks[f"analytic-radial[{method}]"] = partial(cases.analytic_radial, method=method)
    for s in schemes:
        checks[f"mms[{s}]"] = partial(cases.manufactured.manufactured, scheme=s)
    for m in schemes + ["baseline"]:
        checks[f"symmetry[{m}]"] = partial(cases.symmetry.symmetry, method=m)
    for m in schemes + ["baseline"]:
        checks[f"boundedness[{m}]"] = partial(cases.boundedness, method=m)
    checks["paper-vortices"] = cases.paper_vortices
    checks["paper-inner-spacing"] = cases.paper_inner_spacing
    checks["paper-surface-outward"] = cases.paper_surface_outward
    checks["paper-upwelling"] = cases.paper_upwelling
    checks["paper-blurred-trajectories"] = cases.paper_blurred
    checks["diffusion-readback"] = cases.diffusion_readback
    checks["inverse-recovery"] = cases.inverse_recovery
    checks["fit-coverage"] = cases.fit_coverage
    for case in cases.STRESS_NAMES:
        checks[f"stress[{case}]"] = partial(cases.stress.stress, case=case)
    return checks


#: name -> check(ctx) -> Row, in the order of the table.
CHECKS = _registry()


def run(settings: Settings = QUICK, names=None, progress=None, *, context: Context | None = None):
    """Run the checks ``names`` (default all) in ``settings``' mode.

    Parameters
    ----------
    settings : Settings
        QUICK or FULL.
    names : list of str, optional
        Keys of :data:`CHECKS`.
    progress : Progress, optional
        A :class:`~mol_drum.run.progress.Progress` over rows: ``update(done, total,
        unit="rows", stage=<check name>, row=<the Row>, failed=<rows failed so far>)``
        after each check; closed at the end.
    context : Context, optional
        Share the runs of an earlier call (its memo), or perturb the operator
        (``Context(QUICK, operator_hook=...)``); its settings must be ``settings``.

    Returns
    -------
    rows : list of Row
    ctx : Context
        The runs and the figure data, for :func:`.figures.write_figures`.

    A check that raises becomes a failing row carrying the exception, so one broken case
    does not hide the others.
    """
    names = list(CHECKS) if names is None else list(names)
    unknown = [n for n in names if n not in CHECKS]
    if unknown:
        raise ValueError(f"unknown check(s) {unknown}; available: {list(CHECKS)}")
    if context is not None and context.settings != settings:
        raise ValueError(f"context is for the {context.settings.name} mode, not {settings.name}")
    progress = as_progress(progress, unit="rows")
    ctx = Context(settings) if context is None else context
    rows = []
    try:
        for name in names:
            start = time.perf_counter()
            try:
                row = CHECKS[name](ctx)
            except Exception as exc:  # noqa: BLE001 - reported as a failing row
                row = Row(name, float("nan"), "runs", False, f"{type(exc).__name__}: {exc}")
            row.detail = f"{row.detail} [{time.perf_counter() - start:.1f} s]"
            rows.append(row)
            progress.update(len(rows), len(names), stage=name, row=row,
                            failed=sum(not r.passed for r in rows))
    finally:
        progress.close()
    return rows, ctx


def format_table(rows) -> str:
    """The rows as a fixed-width text table."""
    head = ("check", "measured", "threshold", "result")
    body = [(r.name, f"{r.value:.3g}", r.threshold, r.result) for r in rows]
    widths = [max(len(str(c)) for c in col) for col in zip(head, *body)]
    line = "  ".join("{:<%d}" % w for w in widths)
    out = [line.format(*head), line.format(*("-" * w for w in widths))]
    for cells, r in zip(body, rows):
        out.append(line.format(*cells))
        out.append("    " + r.detail)
    return "\n".join(out)


def write_csv(rows, path) -> Path:
    """report.csv: name, value, threshold, result (PASS, FAIL or INFO), passed, detail."""
    fields = ["name", "value", "threshold", "result", "passed", "detail"]
    return write_rows(path, [dict(name=r.name, value=float(r.value), threshold=r.threshold,
                                  result=r.result, passed=bool(r.passed), detail=r.detail)
                             for r in rows], fields)


def summary(rows) -> str:
    """"N rows: p/j checks passed, i informational": informational rows are not judged."""
    judged = [r for r in rows if not r.info]
    passed = sum(r.passed for r in judged)
    text = f"{len(rows)} row{'s' * (len(rows) != 1)}: {passed}/{len(judged)} checks passed"
    n_info = len(rows) - len(judged)
    return text + (f", {n_info} informational" if n_info else "")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mol_drum.validate",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="coarse grids (about a minute); default: finer grids")
    parser.add_argument("--out", type=Path, default=None,
                        help="write report.csv and PNG figures to this folder (new, empty, "
                             "or with --force a folder mol_drum wrote)")
    parser.add_argument("--force", action="store_true",
                        help="replace a previous --out folder (only the files mol_drum wrote)")
    parser.add_argument("--only", nargs="+", metavar="CHECK", default=None,
                        help="run only these checks (names as in the table)")
    parser.add_argument("--list", action="store_true", help="list the checks and exit")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(CHECKS))
        return 0
    settings = QUICK if args.quick else FULL
    out = None
    try:
        if args.out is not None:        # checked before the checks run (minutes)
            from ...io.provenance import Provenance
            from ...io.runfolder import OutputFolder
            out = OutputFolder(args.out, force=args.force, what="validation", rescue=True,
                               label="--out folder", provenance=Provenance(
                                   "validate", ["python", "-m", "mol_drum.validate",
                                                *(sys.argv[1:] if argv is None else argv)]))
        start = time.perf_counter()
        rows, ctx = run(settings, args.only)
    except ValueError as exc:
        parser.error(str(exc))
    elapsed = time.perf_counter() - start
    print(format_table(rows))
    n_fail = sum(not r.passed for r in rows)
    print(f"\n{summary(rows)} ({settings.name} mode, {elapsed:.1f} s)")
    if out is not None:
        from .figures import write_figures

        def write(folder):
            write_csv(rows, folder / "report.csv")
            write_figures(ctx, folder)

        for path in out.write(write):
            print(f"wrote {path}")
    return 0 if n_fail == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
