"""Scaling: wall time and peak memory of the default method against the number of unknowns.

Every case runs in a freshly spawned interpreter (:func:`~.measure.in_child` with
``fresh=True``), so its peak resident memory (VmHWM) is its own.
"""

from __future__ import annotations

import datetime
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...io import tables
from ...model.params import Observe
from ...model.scene import Scene
from ...numerics.grid import Grid
from ...run.solve import solve
from .candidates import BASE_GRID, SOLVE_DEFAULTS
from .measure import in_child, machine_info, peak_rss_mb, warm_up
from .pareto import as_float
from .report import plot_scaling

__all__ = ["ScalingCase", "scaling_grid", "run_scaling_case", "run_fresh", "fit_exponent",
           "scaling", "SCALING_FIELDS", "GRAIN_RESOLVED_GRID"]

#: The columns of scaling.csv.
SCALING_FIELDS = ["integrator", "scheme", "nx", "n_inner", "n_surface", "N", "duration_h",
                  "rtol", "atol", "status", "wall_s", "integrate_s", "steps", "nfev", "njev",
                  "peak_rss_mb", "phi_min", "phi_max", "mass_drift", "case"]
#: Cells of about one bead (0.28 mm) in x and in r on the paper's drum.
GRAIN_RESOLVED_GRID = Grid(1232, 59, 13)
#: Band storage is N x (3 n_r + 1) doubles; band runs that need more are skipped.
BAND_STORAGE_LIMIT_GB = 4


@dataclass(frozen=True)
class ScalingCase:
    """One scaling run: ``integrator`` on ``grid`` for ``duration_h`` (h) of the paper scene,
    a diagram row every 30 s; ``extra`` is copied into the row."""

    integrator: str
    grid: Grid
    duration_h: float
    scheme: str = SOLVE_DEFAULTS["scheme"]
    rtol: float = SOLVE_DEFAULTS["rtol"]
    atol: float = SOLVE_DEFAULTS["atol"]
    extra: dict = field(default_factory=dict)
    symmetry: bool | None = False

    @property
    def row(self) -> dict:
        """The columns of a scaling row that say which run it is."""
        g = self.grid
        return {"integrator": self.integrator, "scheme": self.scheme, "nx": g.nx,
                "n_inner": g.n_inner, "n_surface": g.n_surface, "N": g.n,
                "duration_h": self.duration_h, "rtol": self.rtol, "atol": self.atol,
                **self.extra}


def scaling_grid(factor: float) -> Grid:
    """:data:`~.candidates.BASE_GRID` (345 x (16 + 12)) with every count multiplied by
    ``factor`` and rounded (N grows as factor^2)."""
    return Grid(*(max(1, round(n * factor))
                  for n in (BASE_GRID.nx, BASE_GRID.n_inner, BASE_GRID.n_surface)))


def run_scaling_case(case: ScalingCase) -> dict:
    """Run one case in this process (warmed up first, not timed) and report wall time and
    peak memory; call it in a fresh process (:func:`run_fresh`) for an honest peak."""
    scene = Scene.paper().replace(duration=case.duration_h,
                                  observe=Observe(diagram_every=1 / 120))
    warm_up(scene, [case.scheme], [case.integrator], include_baseline=False)
    t0 = time.perf_counter()
    res = solve(scene, case.grid, scheme=case.scheme, integrator=case.integrator,
                rtol=case.rtol, atol=case.atol, symmetry=case.symmetry)
    wall = time.perf_counter() - t0
    phi_min, phi_max = res.phi_range
    return {**case.row, "status": "ok", "wall_s": wall,
            "integrate_s": wall - res.stats.get("assemble_s", 0.0),
            "steps": res.stats.get("steps"), "nfev": res.stats.get("nfev"),
            "njev": res.stats.get("njev"), "peak_rss_mb": round(peak_rss_mb(), 1),
            "phi_min": phi_min, "phi_max": phi_max, "mass_drift": float(res.mass_drift)}


def run_fresh(case: ScalingCase, timeout_s: float) -> dict:
    """:func:`run_scaling_case` in a freshly spawned interpreter killed after ``timeout_s``
    (s); a failed run gives a row whose ``status`` says what went wrong."""
    row, failure = in_child(run_scaling_case, (case,), timeout_s, fresh=True)
    return {**case.row, "status": failure} if failure else row


def fit_exponent(n, t) -> float:
    """Least-squares slope of log t against log n (NaN with fewer than two positive
    finite points)."""
    n = np.asarray(n, float)
    t = np.asarray(t, float)
    ok = np.isfinite(n) & np.isfinite(t) & (t > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(n[ok]), np.log(t[ok]), 1)[0])


def _log(name: str, r: dict) -> None:
    print(f"{name} {r.get('status')}: {as_float(r.get('wall_s')):.2f} s, "
          f"{as_float(r.get('peak_rss_mb')):.0f} MiB, steps {r.get('steps')}", flush=True)


def scaling(out: Path, quick: bool, max_run_s: float) -> int:
    """The scaling study: the default method and ``cvode-band`` on :func:`scaling_grid`
    factors (1 to 10; 0.5 to 2 with ``quick``) over 0.25 h (0.1 h), each run killed after
    10 ``max_run_s``; without ``quick`` also a grain-resolved 5 h run. Writes
    ``out/scaling[_quick].csv`` and ``.png``."""
    factors = [0.5, 1, 2] if quick else [1, 2, 4, 6, 8, 10]
    duration = 0.1 if quick else 0.25
    rows = []
    for integ in (SOLVE_DEFAULTS["integrator"], "cvode-band"):
        for f in factors:
            case = ScalingCase(integ, scaling_grid(f), duration, extra={"case": "sweep"})
            g = case.grid
            if integ == "cvode-band" and g.n * (3 * g.n_r + 1) * 8 > BAND_STORAGE_LIMIT_GB * 1e9:
                r = {**case.row,
                     "status": f"skipped: band storage > {BAND_STORAGE_LIMIT_GB} GB"}
            else:
                r = run_fresh(case, timeout_s=max_run_s * 10)
            rows.append(r)
            _log(f"{integ:12s} N={g.n:>8d}", r)
    if not quick:
        case = ScalingCase(SOLVE_DEFAULTS["integrator"], GRAIN_RESOLVED_GRID, 5.0,
                           extra={"case": "grain-resolved 5 h"})
        rows.append(run_fresh(case, timeout_s=3600))
        _log(f"grain-resolved 5 h, {case.grid}:", rows[-1])
    sweep = [r for r in rows if r.get("status") == "ok" and r.get("case") == "sweep"]
    fits = {integ: fit_exponent([r["N"] for r in sweep if r["integrator"] == integ],
                                [r["wall_s"] for r in sweep if r["integrator"] == integ])
            for integ in {r["integrator"] for r in rows}}
    stem = "scaling_quick" if quick else "scaling"
    tables.write_rows(out / f"{stem}.csv", rows, SCALING_FIELDS)
    for k, v in sorted(fits.items()):
        print(f"fitted exponent of wall time vs N, {k}: {v:.3f}")
    m = machine_info()
    d = SOLVE_DEFAULTS
    plot_scaling(rows, fits, out / f"{stem}.png",
                 f"mol_drum scaling: paper scene, {duration:g} h simulated (diagram every 30 s),"
                 f" scheme {d['scheme']}, rtol {d['rtol']:g}; grids 345k x (16k + 12k); "
                 f"{m['nproc']} x {m['cpu']}, {datetime.date.today()}")
    print(f"wrote {out / (stem + '.csv')}, {out / (stem + '.png')}")
    return 0
