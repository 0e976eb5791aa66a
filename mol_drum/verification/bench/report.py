"""What the benchmark shows: text tables, the work-precision and scaling figures, the report.

The figures are bare :class:`matplotlib.figure.Figure` objects (no pyplot, no backend
switch), as in :mod:`mol_drum.io.plot`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...io import tables
from ...numerics.schemes import SCHEMES
from .candidates import BASELINE, CVODE_SOLVERS, SOLVE_DEFAULTS
from .measure import ROW_FIELDS, machine_info
from .pareto import RATIO_FIELDS, all_ratios, as_float, curve_times, mask_unresolved, pareto_front
from .reference import load_reference, score_rows, short_meta

__all__ = ["format_table", "run_line", "plot_work_precision", "plot_scaling", "report",
           "read_rows", "TEXT_FIELDS"]

#: Columns of the benchmark's CSVs that are text even where a value looks like a number.
TEXT_FIELDS = {"curve", "family", "scheme", "integrator", "status", "candidate", "versus",
               "note", "t_candidate_how", "t_versus_how", "fastest_single_run", "raw", "case"}


def read_rows(path) -> list[dict]:
    """The rows of one of the benchmark's CSVs (:func:`mol_drum.io.tables.read_rows`)."""
    return tables.read_rows(path, text=TEXT_FIELDS)


def _num(r, key, spec) -> str:
    v = as_float(r.get(key))
    return format(v, spec) if np.isfinite(v) else "-"


def format_table(rows) -> str:
    """A fixed-width text table of benchmark rows."""
    head = (f"{'curve':<28} {'grid':>14} {'N':>7} {'rtol':>6} {'wall_s':>8} {'steps':>6} "
            f"{'nfev':>6} {'MiB':>6} {'diag_err':>9} {'field_err':>9} {'phi_min':>8} "
            f"{'phi_max':>7}  status")
    lines = [head, "-" * len(head)]
    for r in rows:
        g = f"{r['nx']}x({r['n_inner']}+{r['n_surface']})"
        tol = "" if r.get("rtol") in (None, "") else f"{as_float(r['rtol']):.0e}"
        lines.append(f"{r['curve']:<28} {g:>14} {r['N']:>7} {tol:>6} {_num(r, 'wall_s', '8.3f')} "
                     f"{str(r.get('steps') or '-'):>6} {str(r.get('nfev') or '-'):>6} "
                     f"{_num(r, 'peak_rss_mb', '6.0f')} {_num(r, 'diagram_error', '9.4f')} "
                     f"{_num(r, 'field_error', '9.4f')} {_num(r, 'phi_min', '8.3f')} "
                     f"{_num(r, 'phi_max', '7.3f')}  {r.get('status', '')}")
    return "\n".join(lines)


def run_line(label: str, row: dict) -> str:
    """One log line of a measured run."""
    return (f"{label}: {_num(row, 'wall_s', '.3f')} s, {row.get('steps')} steps, "
            f"phi in [{_num(row, 'phi_min', '.3f')}, {_num(row, 'phi_max', '.3f')}] "
            f"{row.get('status')}")


def _log_axes(ax) -> None:
    import matplotlib.ticker
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def _curve_styles(ok) -> dict:
    """Plot keywords per curve: colour by scheme, line and marker by integrator."""
    import matplotlib
    cmap = matplotlib.colormaps["tab10"]
    schemes = sorted(set(SCHEMES) | {r["scheme"] for r in ok if r["family"] == "mol"})
    colour = {s: cmap(i % 10) for i, s in enumerate(schemes)}
    integs = sorted(set(CVODE_SOLVERS) | {"scipy-bdf"}
                    | {r["integrator"] for r in ok if r["family"] == "mol"})
    lines = ["-", "--", ":", "-.", (0, (5, 1, 1, 1))]
    markers = ["o", "s", "^", "v", "D", "P"]
    style = {}
    for r in ok:
        if r["family"] == BASELINE:
            style[r["curve"]] = dict(color="k", ls="-", lw=2.5, marker="X", ms=8)
        else:
            i = integs.index(r["integrator"])
            style[r["curve"]] = dict(color=colour[r["scheme"]], ls=lines[i % len(lines)],
                                     marker=markers[i % len(markers)], lw=1.4, ms=5)
    return style


def _error_axis(ax, errs, mark, name) -> None:
    """Log error axis in per cent around ``errs`` and the target ``mark``."""
    import matplotlib.ticker
    errs = errs[np.isfinite(errs) & (errs > 0)]
    if errs.size:
        ax.set_xlim(min(errs.min(), mark) / 1.5, max(errs.max(), mark) * 1.5)
    ax.axvline(mark, color="grey", lw=1, ls="--")
    ax.text(mark, 0.98, f" {mark:.0%}", transform=ax.get_xaxis_transform(), va="top",
            color="grey")
    _log_axes(ax)
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{100 * v:.3g} %"))
    ax.set_xlabel(f"relative L2 error of the {name} (vs reference)")
    ax.set_title(name)


def plot_work_precision(rows, path: Path, title: str, marks=(0.02, 0.20),
                        ref_change=(None, None)) -> None:
    """Two log-log panels, wall time against diagram error and against field error, one
    Pareto-front curve per candidate (all its runs drawn faintly); errors below the
    reference's own change under refinement (``ref_change``) are shaded."""
    from matplotlib.figure import Figure

    ok = [r for r in rows if r.get("status") == "ok"]
    curves = sorted({r["curve"] for r in ok}, key=lambda c: (c != "baseline explicit FD", c))
    style = _curve_styles(ok)
    fig = Figure(figsize=(15, 7.5), layout="tight")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, metric, name, mark, rc in zip(axes, ("diagram_error", "field_error"),
                                          ("surface diagram, 601 rows", "5 h cross-section"),
                                          marks, ref_change):
        if np.isfinite(as_float(rc)):
            ax.axvspan(1e-9, as_float(rc), color="0.85", zorder=0,
                       label="below the reference's change under refinement")
        for c in curves:
            rs = [r for r in ok if r["curve"] == c]
            w = np.array([r["wall_s"] for r in rs], float)
            e = np.array([as_float(r[metric]) for r in rs])
            f = pareto_front(w, e)
            kw = style[c]
            ax.plot(e, w, ls="none", marker=kw["marker"], color=kw["color"], alpha=0.25, ms=4)
            ax.plot(e[f], w[f], label=c, **kw)
        _error_axis(ax, np.array([as_float(r[metric]) for r in ok]), mark, name)
    axes[0].set_ylabel("wall time of the whole solve (s), median of repeats")
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                   title="scheme / integrator\n(line: Pareto front;\nfaint: every run)",
                   title_fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=110)


def plot_scaling(rows, fits: dict, path: Path, title: str) -> None:
    """Wall time and peak memory against unknowns, log-log, one line per integrator."""
    import matplotlib.ticker
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 5.5), layout="tight")
    axes = fig.subplots(1, 2)
    ok = [r for r in rows if r.get("status") == "ok" and r.get("case") == "sweep"]
    for i, integ in enumerate(sorted({r["integrator"] for r in ok})):
        rs = sorted((r for r in ok if r["integrator"] == integ), key=lambda r: r["N"])
        n = np.array([r["N"] for r in rs], float)
        lab = f"{integ} (time ~ N^{fits.get(integ, float('nan')):.2f})"
        axes[0].plot(n, [r["wall_s"] for r in rs], "o-", label=lab, color=f"C{i}")
        axes[1].plot(n, [r["peak_rss_mb"] for r in rs], "o-", label=integ, color=f"C{i}")
    for ax in axes:
        _log_axes(ax)
        ax.set_xlabel("unknowns N")
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    if ok:
        first = min(ok, key=lambda r: r["N"])
        n_ref = np.array([first["N"], max(r["N"] for r in ok)], float)
        axes[0].plot(n_ref, first["wall_s"] * n_ref / n_ref[0], "k:", lw=1,
                     label="slope 1 (linear in N)")
    axes[0].set_ylabel("wall time (s)")
    axes[1].set_ylabel("peak resident memory of the process (MiB)")
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    axes[0].set_title("wall time")
    axes[1].set_title("peak memory (VmHWM, fresh process per run)")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)


def _print_ratios(rat) -> None:
    for r in rat:
        print(f"at {r['metric']} = {r['error_level']:.0%}: {r['candidate']} vs {r['versus']}: "
              f"{as_float(r['t_candidate_s']):.3g} s vs {as_float(r['t_versus_s']):.3g} s -> "
              f"ratio {as_float(r['ratio']):.3g} (target >= {r['target_ratio']:g}: "
              f"{'met' if r['met'] else 'MISSED'}; {r['note']})")
        if r["fastest_single_run"]:
            print(f"    fastest single run reaching it: {r['fastest_single_run']}")


def _print_curve_times(times) -> None:
    print("\ntime to reach 2 % diagram error and 20 % field error, per curve "
          "(log-log along its Pareto front; 'not reached': its most accurate run):")
    for t in times:
        print(f"  {t['curve']:<28} diagram 2 %: {as_float(t['t_diagram_error_0.02_s']):8.3g} s "
              f"({t['how_diagram_error_0.02']:<12}) field 20 %: "
              f"{as_float(t['t_field_error_0.2_s']):8.3g} s ({t['how_field_error_0.2']})")


def report(out: Path, stem: str, ref_path: Path, raw_dir: Path, quick: bool) -> int:
    """Score the rows of ``out/stem.csv`` against the reference; write the scored CSV,
    ratios, times at the targets and the figure; print them."""
    ref = load_reference(ref_path)
    rm = ref["meta"]
    print(f"reference {ref_path}: {json.dumps(short_meta(rm))}")
    rows = read_rows(out / f"{stem}.csv")
    score_rows(rows, raw_dir, ref)
    tables.write_rows(out / f"{stem}.csv", rows, ROW_FIELDS)
    print()
    print(format_table(rows))
    masked = mask_unresolved(rows, rm)
    n_masked = sum(np.isnan(as_float(m.get(k))) and np.isfinite(as_float(r.get(k)))
                   for m, r in zip(masked, rows) for k in ("diagram_error", "field_error"))
    print(f"\n{n_masked} errors below 1.5x the reference's own change under refinement (3x "
          "for runs as fine as the reference) are left out of the fronts, ratios and plot")
    rat = all_ratios(masked, SOLVE_DEFAULTS)
    tables.write_rows(out / ("ratios_quick.csv" if quick else "ratios.csv"), rat, RATIO_FIELDS)
    print()
    _print_ratios(rat)
    times = curve_times(masked)
    if times:
        tables.write_rows(out / f"{stem}_time_at_target.csv", times, list(times[0]))
        _print_curve_times(times)
    run_json = out / f"{stem}_run.json"
    run_meta = json.loads(run_json.read_text()) if run_json.exists() else {}
    m = run_meta.get("machine", machine_info())
    title = (f"mol_drum work-precision: paper scene, 5 h, 601 diagram rows; reference "
             f"{short_meta(rm)['grid']} {rm['scheme']} rtol {rm['rtol']:g}\n"
             f"{m['nproc']} x {m['cpu']}, {run_meta.get('date', '')[:10]}"
             f"{'  (quick subset)' if quick else ''}")
    plot_work_precision(masked, out / f"{stem}.png", title,
                        ref_change=(rm.get("change_diagram"), rm.get("change_field")))
    print(f"\nwrote {out / (stem + '.csv')}, {out / (stem + '.png')}")
    return 0
