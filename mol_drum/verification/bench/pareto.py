"""Reading the rows: Pareto fronts, time at an error, the target ratios, the error floor.

Times at a given error are interpolated log-log along a curve's Pareto front (over all its
grids and tolerances); where a curve never reaches the error, its most accurate run's time
is used and the ratio is a bound (each ratio row says which).
"""

from __future__ import annotations

import math

import numpy as np

from ...numerics.schemes import SCHEMES
from .candidates import BASELINE, is_method

__all__ = ["pareto_front", "time_at_error", "best_at_error", "ratios", "all_ratios",
           "curve_times", "mask_unresolved", "as_float", "ALTERNATE_DEFAULTS", "TARGETS",
           "RATIO_FIELDS"]

#: (metric, error level, compared with, target ratio): the speed-ups the benchmark asks of
#: mol_drum's default.
TARGETS = (("diagram_error", 0.02, BASELINE, 10.0),
           ("diagram_error", 0.02, "scipy-bdf", 5.0),
           ("field_error", 0.20, BASELINE, 10.0))
#: Other defaults whose target ratios are reported too: mol_drum's first default (upwind,
#: rtol 1e-4) and the bounded high-resolution scheme at the loosest benchmarked tolerance.
ALTERNATE_DEFAULTS = ({"scheme": "upwind", "integrator": "cvode", "rtol": 1e-4},
                      {"scheme": "vanleer", "integrator": "cvode", "rtol": 1e-3})
#: The columns of ratios.csv.
RATIO_FIELDS = ["metric", "error_level", "candidate", "versus", "t_candidate_s",
                "t_candidate_how", "t_versus_s", "t_versus_how", "ratio", "target_ratio", "met",
                "note", "fastest_single_run"]


def as_float(v) -> float:
    """``float(v)``, or NaN for None, empty or non-numeric values (as read from a CSV)."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def pareto_front(wall, err) -> np.ndarray:
    """Indices of the runs no other run beats in both time and error, fastest first.

    A slower run must be measurably (1 %) more accurate than every faster one to count.

    Parameters
    ----------
    wall, err : array_like, shape (n,)
        Wall times (s) and errors; non-finite entries are ignored.
    """
    wall = np.asarray(wall, float)
    err = np.asarray(err, float)
    ok = np.flatnonzero(np.isfinite(wall) & np.isfinite(err))
    order = ok[np.lexsort((err[ok], wall[ok]))]
    front, best = [], np.inf
    for i in order:
        if err[i] < best * (1 - 1e-2):
            front.append(i)
            best = err[i]
    return np.array(front, dtype=int)


def time_at_error(wall, err, target: float):
    """Wall time (s) to reach relative error ``target``, log-log along the Pareto front.

    Returns
    -------
    t : float
        The interpolated time; if even the fastest run is more accurate than ``target``, that
        run's time (an upper bound); if no run reaches ``target``, the time of the most
        accurate run (the caller must treat it as a lower bound).
    how : {"interpolated", "upper bound", "not reached", "no data"}
    """
    f = pareto_front(wall, err)
    if f.size == 0:
        return float("nan"), "no data"
    w = np.asarray(wall, float)[f]
    e = np.asarray(err, float)[f]
    if e[0] <= target:
        return float(w[0]), "upper bound"
    if e[-1] > target:
        return float(w[-1]), "not reached"
    k = int(np.flatnonzero(e <= target)[0])
    s = (math.log(target) - math.log(e[k - 1])) / (math.log(e[k]) - math.log(e[k - 1]))
    return float(math.exp(math.log(w[k - 1]) + s * (math.log(w[k]) - math.log(w[k - 1])))), \
        "interpolated"


def _time(rows, metric, level):
    return time_at_error([r["wall_s"] for r in rows], [r[metric] for r in rows], level)


def best_at_error(rows, metric: str, target: float, family: str = "mol") -> dict:
    """The configuration that reaches ``target`` fastest: the cheapest single run with
    ``metric <= target`` among ``family`` rows (no interpolation), or an empty dict."""
    ok = [r for r in rows if r.get("status") == "ok" and r["family"] == family
          and as_float(r.get(metric)) <= target]
    return min(ok, key=lambda r: r["wall_s"]) if ok else {}


def ratios(rows, defaults: dict, targets=TARGETS) -> list:
    """Speed-up of mol_drum's default over the baseline and scipy BDF at given errors.

    The default curve is ``defaults["scheme"]`` with ``defaults["integrator"]`` at the default
    rtol over all grids; scipy BDF is the same scheme (the same operator) over all grids and
    tolerances; the baseline over all grids. A second row per target uses the envelope of all
    mol_drum candidates ("best mol_drum").
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    default = [r for r in ok if is_method(r, defaults)]
    every_mol = [r for r in ok if r["family"] == "mol"]
    who = ((f"default: {defaults['scheme']} / {defaults['integrator']} "
            f"rtol={defaults['rtol']:g}", default), ("best mol_drum (envelope)", every_mol))
    out = []
    for metric, level, other, target in targets:
        if other == BASELINE:
            comp = [r for r in ok if r["family"] == BASELINE]
            comp_name = "baseline explicit FD"
        else:
            comp = [r for r in ok if r["family"] == "mol" and r["integrator"] == other
                    and r["scheme"] == defaults["scheme"]]
            comp_name = f"{defaults['scheme']} / {other} (all tolerances)"
        t_b, how_b = _time(comp, metric, level)
        for name, rs in who:
            t_a, how_a = _time(rs, metric, level)
            ratio = t_b / t_a if t_a > 0 else float("nan")
            best = best_at_error(rs, metric, level)
            out.append({"metric": metric, "error_level": level, "candidate": name,
                        "versus": comp_name, "t_candidate_s": t_a, "t_candidate_how": how_a,
                        "t_versus_s": t_b, "t_versus_how": how_b, "ratio": ratio,
                        "target_ratio": target,
                        "met": bool(np.isfinite(ratio) and ratio >= target
                                    and how_a not in ("not reached", "no data")),
                        "note": _ratio_note(how_a, how_b),
                        "fastest_single_run": _describe(best) if best else ""})
    return out


def all_ratios(rows, defaults: dict, alternates=ALTERNATE_DEFAULTS) -> list:
    """:func:`ratios` for ``defaults``, then the default rows of the same targets for each
    of ``alternates`` that differs from it (candidate ``"if default were: ..."``)."""
    out = ratios(rows, defaults)
    for alt in alternates:
        proposed = {**defaults, **alt}
        if alt["scheme"] not in SCHEMES or all(proposed[k] == defaults[k] for k in alt):
            continue
        for r in ratios(rows, proposed):
            if r["candidate"].startswith("default"):
                out.append({**r, "candidate": r["candidate"].replace("default:",
                                                                     "if default were:")})
    return out


def curve_times(rows, targets=(("diagram_error", 0.02), ("field_error", 0.20))) -> list:
    """Per curve, the interpolated time to reach each target error and the fastest single
    run that reaches it; sorted by the time at the first target (curves that do not reach
    it last)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out = []
    for c in sorted({r["curve"] for r in ok}):
        rs = [r for r in ok if r["curve"] == c]
        row = {"curve": c}
        for metric, level in targets:
            t, how = _time(rs, metric, level)
            best = best_at_error(rs, metric, level, family=rs[0]["family"])
            key = f"{metric}_{level:g}"
            row[f"t_{key}_s"] = t
            row[f"how_{key}"] = how
            row[f"fastest_run_{key}"] = _describe(best) if best else ""
        out.append(row)
    first = f"t_{targets[0][0]}_{targets[0][1]:g}_s"
    reached = f"how_{targets[0][0]}_{targets[0][1]:g}"
    out.sort(key=lambda r: (r[reached] == "not reached", as_float(r[first])))
    return out


def mask_unresolved(rows, ref_meta: dict, factor: float = 3.0, factor_coarser: float = 1.5
                    ) -> list:
    """Copies of ``rows`` with errors that the reference cannot measure set to NaN.

    An error below ``factor_coarser`` times the reference's own change under refinement
    (``change_diagram``, ``change_field``) is not resolved by the reference; a run on a grid
    at least as fine in x as the reference's is compared with a solution no better resolved
    than itself, so its error is kept only above ``factor`` times that change. The CSV keeps
    every error; fronts, ratios and plots use these masked copies.
    """
    ref_nx = ref_meta.get("grid", {}).get("nx", np.inf)
    floors = {"diagram_error": as_float(ref_meta.get("change_diagram")),
              "field_error": as_float(ref_meta.get("change_field"))}
    out = []
    for r in rows:
        r = dict(r)
        if r.get("status") == "ok":
            f = factor if as_float(r.get("nx")) >= ref_nx else factor_coarser
            for k, floor in floors.items():
                if np.isfinite(floor) and not (as_float(r.get(k)) > f * floor):
                    r[k] = float("nan")
        out.append(r)
    return out


def _ratio_note(how_a, how_b):
    if how_a == "no data" or how_b == "no data":
        return "missing runs"
    if how_a == "not reached":
        return "candidate does not reach this error on the ladder: ratio not meaningful"
    if how_b == "not reached" and how_a != "upper bound":
        return "lower bound: the comparison never reaches this error; its most accurate run used"
    if how_b == "not reached":
        return "lower bound (comparison not reached; candidate time is an upper bound)"
    if how_a == "upper bound" and how_b == "upper bound":
        return "both reach the error on their coarsest grid: ratio of coarsest runs"
    if how_a == "upper bound":
        return "lower bound: candidate reaches the error already at its fastest run"
    if how_b == "upper bound":
        return "upper bound: comparison reaches the error already at its fastest run"
    return "interpolated log-log along both Pareto fronts"


def _describe(r) -> str:
    tol = "" if r.get("rtol") in (None, "") else f" rtol={as_float(r['rtol']):g}"
    return (f"{r['scheme']} / {r['integrator']} {r['nx']}x({r['n_inner']}+{r['n_surface']})"
            f"{tol}: {r['wall_s']:.3g} s, diagram {r['diagram_error']:.3g}, "
            f"field {r['field_error']:.3g}")
