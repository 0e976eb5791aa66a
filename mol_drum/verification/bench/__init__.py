"""Work-precision benchmark and scaling study of the paper scene (issue 5, items 3 and 4).

Commands (run from the repository root; outputs under ``validation/benchmark/``)::

    python -m mol_drum.bench reference            # the cached reference (slow, once)
    python -m mol_drum.bench                      # work-precision: CSV, PNG, ratios
    python -m mol_drum.bench --quick              # a 1-2 minute subset
    python -m mol_drum.bench scaling              # time and memory against unknowns
    python -m mol_drum.bench profile --nx 690     # cProfile of one candidate

Every candidate runs in a forked child process (one at a time, so timings are not shared
between runs), which measures its own wall time (median of repeats when a run is short),
its peak resident memory (VmHWM), and the errors against the reference (:mod:`mol_drum.metrics`):

- diagram error: relative L2 over all 601 rows of the surface diagram, the reference averaged
  by overlap length onto the candidate's x-cells;
- field error: relative volume-weighted L2 of the 5 h cross-section, both averaged
  conservatively onto a common ~1 mm observation grid whose r-edges include r_b.

Candidates are the explicit baseline (``mol_drum.baseline``, when present) and every scheme of
:data:`mol_drum.SCHEMES` x CVODE linear solver x scipy BDF on the same operator, over a ladder
of grids (the default 345 x (16 + 12) scaled by powers of 2 in all three counts) and tolerances.
Times at a given error are interpolated log-log along each candidate's Pareto front.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import importlib.util
import inspect
import json
import math
import multiprocessing as mp
import os
import platform
import subprocess
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ...analysis import metrics
from ...numerics.grid import Grid
from ...numerics.integrators import DEFAULT_INTEGRATOR, INTEGRATORS, superlu_available
from ...numerics.schemes import SCHEMES
from ...model.params import Observe
from ...model.scene import Scene
from ...run.solve import solve

__all__ = ["Candidate", "ladder_grid", "candidates", "run_candidate", "score",
           "make_reference", "load_reference", "pareto_front", "time_at_error",
           "solve_defaults", "main"]

#: Where the benchmark writes (relative to the working directory).
DEFAULT_OUT = Path("validation") / "benchmark"
#: The base of the grid ladder: mol_drum's default grid, 1 mm x (16 + 12) cells.
BASE_GRID = Grid(345, 16, 12)
#: Reference diagrams are stored averaged onto cells of this width (mm); 0.25 mm cells hold
#: every ladder grid up to nx = 1380 as unions.
REFERENCE_DIAGRAM_CELL_MM = 0.25
#: Observation bins of the cross-section error (mm).
OBSERVATION_BIN_MM = 1.0
#: The CVODE linear-solver configurations compared (names of mol_drum.INTEGRATORS).
CVODE_SOLVERS = ("cvode", "cvode-gmres", "cvode-band", "cvode-sparse")
#: Preferred reference schemes, most accurate first.
REFERENCE_SCHEMES = ("vanleer", "kappa", "upwind")
#: Other defaults whose target ratios are reported too: mol_drum's first default (upwind,
#: rtol 1e-4) and the bounded high-resolution scheme at the loosest benchmarked tolerance.
ALTERNATE_DEFAULTS = ({"scheme": "upwind", "integrator": "cvode", "rtol": 1e-4},
                      {"scheme": "vanleer", "integrator": "cvode", "rtol": 1e-3})
#: The explicit baseline's integrator label.
BASELINE = "baseline"


# --------------------------------------------------------------------------------------------
# Candidates


@dataclass(frozen=True)
class Candidate:
    """One run of the benchmark.

    Attributes
    ----------
    family : {"mol", "baseline"}
        mol_drum's method of lines, or the paper's explicit finite differences.
    scheme : str
        Advection scheme (``"upwind"`` for the baseline, which has its own FD code).
    integrator : str
        A name of :data:`mol_drum.INTEGRATORS`, or ``"baseline"``.
    grid : Grid
    rtol, atol : float or None
        Tolerances (None for the baseline).
    symmetry : bool or None
        Passed to :func:`mol_drum.solve` where it takes it: False (default) solves the whole
        drum, as the baseline does, so every candidate does the same work per cell; True or
        None let a mirror-symmetric scene be solved on half the drum.
    """

    family: str
    scheme: str
    integrator: str
    grid: Grid
    rtol: float | None = None
    atol: float | None = None
    symmetry: bool | None = False

    @property
    def curve(self) -> str:
        """The work-precision curve this run belongs to."""
        if self.family == BASELINE:
            return "baseline explicit FD"
        half = "" if self.symmetry is False else " (half drum)"
        return f"{self.scheme} / {self.integrator}{half}"

    @property
    def label(self) -> str:
        g = self.grid
        tol = "" if self.rtol is None else f" rtol={self.rtol:g}"
        return f"{self.curve} {g.nx}x({g.n_inner}+{g.n_surface}){tol}"


def _symmetry_option(symmetry) -> dict:
    """``{"symmetry": symmetry}`` if this mol_drum's solve takes it, else ``{}``."""
    return {"symmetry": symmetry} if "symmetry" in inspect.signature(solve).parameters else {}


def ladder_grid(level: int, base: Grid = BASE_GRID) -> Grid:
    """The grid ``2**level`` times finer than ``base`` in x and in both radial layers.

    Level 0 is 345 x (16 + 12) (9,660 unknowns); -2 is 86 x (4 + 3); 3 is 2760 x (128 + 96)
    (618,240 unknowns, cells of 0.125 mm in x, 0.128 mm (inner) and 0.0375 mm (surface) in r).
    """
    f = 2.0 ** level
    return Grid(max(1, int(math.floor(base.nx * f + 0.5))),
                max(1, int(math.floor(base.n_inner * f + 0.5))),
                max(1, int(math.floor(base.n_surface * f + 0.5))))


def solve_defaults() -> dict:
    """The defaults of :func:`mol_drum.solve`: scheme, integrator, rtol, atol."""
    p = inspect.signature(solve).parameters
    return {"scheme": p["scheme"].default, "integrator": p["integrator"].default,
            "rtol": p["rtol"].default, "atol": p["atol"].default}


def baseline_available() -> bool:
    """Whether ``mol_drum.baseline`` (the explicit FD method) exists in this checkout."""
    return importlib.util.find_spec("mol_drum.baseline") is not None


def candidates(levels, rtols, integrators=None, schemes=None, include_baseline=True,
               atol_ratio: float = 1e-3, extra_rtols=(), extra_for=("cvode",)
               ) -> list[Candidate]:
    """Every benchmark run: schemes x integrators x grids x tolerances, plus the baseline.

    Parameters
    ----------
    levels : sequence of int
        Grid ladder levels (see :func:`ladder_grid`).
    rtols : sequence of float
        Relative tolerances; atol = ``atol_ratio`` * rtol (phi is of order 1).
    integrators : sequence of str, optional
        Default: the CVODE solvers available in this build and "scipy-bdf".
    schemes : sequence of str, optional
        Default: every scheme of :data:`mol_drum.SCHEMES`.
    include_baseline : bool
        Add the explicit baseline over the same grids when ``mol_drum.baseline`` exists.
    extra_rtols, extra_for : sequence
        Further tolerances run only with the integrators ``extra_for`` (the tolerance barely
        moves the errors, which are set by the scheme and the grid).

    Returns
    -------
    list of Candidate
        Ordered curve by curve, coarse to fine, so a curve can stop when it gets too slow.
    """
    if integrators is None:
        integrators = [n for n in CVODE_SOLVERS
                       if n in INTEGRATORS and (n != "cvode-sparse" or superlu_available())]
        integrators.append("scipy-bdf")
    schemes = sorted(SCHEMES) if schemes is None else list(schemes)
    out = []
    if include_baseline and baseline_available():
        out += [Candidate(BASELINE, "upwind", BASELINE, ladder_grid(lv)) for lv in levels]
    for scheme in schemes:
        for integ in integrators:
            tols = list(rtols) + [t for t in extra_rtols if integ in extra_for]
            for rtol in tols:
                out += [Candidate("mol", scheme, integ, ladder_grid(lv), float(rtol),
                                  float(rtol) * atol_ratio) for lv in levels]
    return out


def run_candidate(cand: Candidate, scene: Scene):
    """Solve one candidate; returns ``(result, wall_s, r_edges, x_edges)``.

    ``wall_s`` is the whole call (assembly, integration, observation). The edges (mm) are the
    cells the result's values stand for: the finite-volume faces of the mesh. The baseline's
    nodes sit at the centres of the same mesh, so its node values are read as the averages
    of those cells too.
    """
    t0 = time.perf_counter()
    if cand.family == BASELINE:
        from .. import baseline
        res = baseline.solve(scene, cand.grid)
    else:
        res = solve(scene, cand.grid, scheme=cand.scheme, integrator=cand.integrator,
                    rtol=cand.rtol, atol=cand.atol, **_symmetry_option(cand.symmetry))
    wall = time.perf_counter() - t0
    mesh = cand.grid.build(scene.geometry)
    if res.x.size != mesh.n_x or res.r.size != mesh.n_r:
        raise RuntimeError(f"{cand.label}: result on {res.r.size} x {res.x.size} points, "
                           f"mesh {mesh.n_r} x {mesh.n_x}")
    return res, wall, mesh.r_faces, mesh.x_faces


def warm_up(scene: Scene, schemes, integrators, include_baseline: bool) -> float:
    """Solve a tiny grid once with every scheme and integrator, in this process.

    The first assembly in a process pays a one-time just-in-time compilation (numba, through
    ``sparse.COO.reshape``: about 6 s measured here); the benchmark measures the solves, so
    the parent pays it once before forking the runs. Returns the time it took (s).
    """
    t0 = time.perf_counter()
    short = scene.replace(duration=0.05, observe=Observe(diagram_every=0.025))
    g = Grid(12, 2, 2)
    for sch in schemes:
        for integ in integrators:
            solve(short, g, scheme=sch, integrator=integ)
    if include_baseline and baseline_available():
        from .. import baseline
        baseline.solve(short, g)
    return time.perf_counter() - t0


def score(result, r_edges, x_edges, ref: dict) -> dict:
    """Errors of a result against the reference, and its range of phi.

    Returns
    -------
    dict
        ``diagram_error``, ``field_error`` (relative, dimensionless), ``phi_min``, ``phi_max``
        over the diagram and the final field, ``mass_drift``.
    """
    final = result.final
    return {
        "diagram_error": metrics.diagram_error(result.diagram, x_edges, ref["diagram"],
                                               ref["diagram_x_edges"]),
        "field_error": metrics.field_error(final, r_edges, x_edges, ref["field_obs"],
                                           ref["obs_r_edges"], ref["obs_x_edges"]),
        "phi_min": float(min(result.diagram.min(), final.min())),
        "phi_max": float(max(result.diagram.max(), final.max())),
        "mass_drift": float(result.mass_drift),
    }


# --------------------------------------------------------------------------------------------
# Reference


def project_reference(result, r_edges, x_edges, scene: Scene,
                      cell_mm: float = REFERENCE_DIAGRAM_CELL_MM) -> dict:
    """What the reference file keeps of a fine run: the diagram averaged onto ``cell_mm``
    cells (float32) and the final field averaged onto the observation grid."""
    g = scene.geometry
    n_cells = max(1, int(round(g.length / cell_mm)))
    dx_edges = np.linspace(0.0, g.length, n_cells + 1)
    if n_cells >= x_edges.size - 1:          # the run is no finer than the storage cells
        dx_edges = np.asarray(x_edges, float)
    diagram = metrics.average_1d(result.diagram, x_edges, dx_edges)
    obs_r, obs_x = metrics.observation_edges(g.r_inner, g.r_boundary, g.r_outer, g.length,
                                             OBSERVATION_BIN_MM)
    field_obs = metrics.average_2d(result.final, r_edges, x_edges, obs_r, obs_x)
    return {"diagram": diagram.astype(np.float32), "diagram_x_edges": dx_edges,
            "diagram_times": np.asarray(result.diagram_times, float),
            "field_obs": field_obs, "obs_r_edges": obs_r, "obs_x_edges": obs_x}


def make_reference(scene: Scene, level: int, scheme: str, integrator: str = "cvode",
                   rtol: float = 1e-6, atol: float = 1e-9, verify: bool = True,
                   progress=None) -> dict:
    """Solve the reference on ladder ``level`` and, with ``verify``, on ``level - 1``.

    Returns the reference arrays (see :func:`project_reference`) and ``meta``, a dict of how
    it was made, with ``change_diagram`` and ``change_field``: the errors of the one-level
    coarser run against it (its change under one refinement).
    """
    def one(lv):
        cand = Candidate("mol", scheme, integrator, ladder_grid(lv), rtol, atol)
        res, wall, r_e, x_e = run_candidate(cand, scene)
        return cand, res, wall, r_e, x_e, _vm_hwm_mb()

    coarse = one(level - 1) if verify else None
    cand, res, wall, r_e, x_e, hwm = one(level)
    ref = project_reference(res, r_e, x_e, scene)
    from ... import __version__
    meta = {"grid": asdict(cand.grid), "n": cand.grid.n, "level": level, "scheme": scheme,
            "integrator": integrator, "method": res.method, "rtol": rtol, "atol": atol,
            "wall_s": wall, "steps": res.stats.get("steps"), "nfev": res.stats.get("nfev"),
            "peak_rss_mb": hwm, "phi_min": float(res.final.min()),
            "phi_max": float(res.final.max()), "mass_drift": float(res.mass_drift),
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "mol_drum_version": __version__, "machine": machine_info(),
            "scene": "Scene.paper()", "duration_h": scene.duration,
            "diagram_cell_mm": float(np.diff(ref["diagram_x_edges"]).max()),
            "observation_bin_mm": OBSERVATION_BIN_MM}
    if coarse is not None:
        c_cand, c_res, c_wall, c_r, c_x, c_hwm = coarse
        s = score(c_res, c_r, c_x, ref)
        meta.update(verify_grid=asdict(c_cand.grid), verify_n=c_cand.grid.n,
                    verify_wall_s=c_wall, change_diagram=s["diagram_error"],
                    change_field=s["field_error"])
    ref["meta"] = meta
    return ref


def reference_change(coarse: dict, fine: dict) -> dict:
    """The change of a reference under one refinement, from two stored references.

    The coarse run's stored diagram must sit on its own cells (it does when the run is no
    finer than the storage cells) and both fields on the same observation grid.
    """
    d = metrics.diagram_error(coarse["diagram"], coarse["diagram_x_edges"], fine["diagram"],
                              fine["diagram_x_edges"])
    vol = (np.pi * np.diff(fine["obs_r_edges"] ** 2)[:, None]
           * np.diff(fine["obs_x_edges"])[None, :])
    f = metrics.relative_l2(coarse["field_obs"], fine["field_obs"], vol)
    cm = coarse["meta"]
    return {"verify_grid": cm["grid"], "verify_n": cm["n"], "verify_wall_s": cm["wall_s"],
            "verify_scheme": cm["scheme"], "verify_rtol": cm["rtol"],
            "change_diagram": d, "change_field": f}


def save_reference(ref: dict, path: Path) -> None:
    """Write the reference as a compressed npz (metadata as a JSON string)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: v for k, v in ref.items() if k != "meta"}
    np.savez_compressed(path, meta=json.dumps(ref["meta"]), **arrays)


def load_reference(path) -> dict:
    """Read a reference written by :func:`save_reference`."""
    with np.load(path) as f:
        ref = {k: f[k] for k in f.files if k != "meta"}
        ref["meta"] = json.loads(str(f["meta"]))
    ref["diagram"] = ref["diagram"].astype(float)
    return ref


# --------------------------------------------------------------------------------------------
# Measuring one run


def _vm_hwm_mb() -> float:
    """Peak resident memory of this process (MiB), from /proc/self/status."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def raw_name(cand: Candidate) -> str:
    """File name of a run's raw outputs."""
    tol = "" if cand.rtol is None else f"_rtol{cand.rtol:.0e}"
    g = cand.grid
    stem = f"{cand.scheme}_{cand.integrator}_{g.nx}x{g.n_inner}+{g.n_surface}{tol}"
    return stem.replace("/", "-") + ".npz"


def measure(cand: Candidate, scene: Scene, raw_dir: Path, repeat_below_s: float = 2.0,
            max_repeats: int = 5) -> dict:
    """Run ``cand`` (repeated while short), save its outputs, return one CSV row (a dict).

    Short runs are repeated, 5 times below 0.4 s and 3 times below ``repeat_below_s``; the
    row gives the median and the minimum wall time. The diagram and the final field (float32)
    and the cell edges go to ``raw_dir / raw_name(cand)``, so the errors can be computed (and
    recomputed against a new reference) by :func:`score_rows`.
    """
    res, wall, r_e, x_e = run_candidate(cand, scene)
    walls = [wall]
    n_rep = 1
    if wall < repeat_below_s:
        n_rep = max_repeats if wall < 0.4 else 3
    for _ in range(n_rep - 1):
        walls.append(run_candidate(cand, scene)[1])
    row = _row_head(cand)
    st = res.stats
    final = res.final
    row.update(status="ok", wall_s=float(np.median(walls)), wall_min_s=float(min(walls)),
               repeats=len(walls), steps=st.get("steps"), nfev=st.get("nfev"),
               njev=st.get("njev"), peak_rss_mb=round(_vm_hwm_mb(), 1),
               phi_min=float(min(res.diagram.min(), final.min())),
               phi_max=float(max(res.diagram.max(), final.max())),
               mass_drift=float(res.mass_drift), raw=raw_name(cand))
    raw_dir.mkdir(parents=True, exist_ok=True)
    np.savez(raw_dir / row["raw"], diagram=res.diagram.astype(np.float32),
             final=final.astype(np.float32), r_edges=r_e, x_edges=x_e)
    return row


def mask_unresolved(rows, ref_meta: dict, factor: float = 3.0, factor_coarser: float = 1.5
                    ) -> list:
    """Copies of ``rows`` with errors that the reference cannot measure set to NaN.

    An error below ``factor_coarser`` times the reference's own change under refinement
    (``change_diagram``, ``change_field``) is not resolved by the reference; a run on a grid at least as fine in x
    as the reference's is compared with a solution no better resolved than itself, so its
    error is kept only above ``factor`` times that change. The CSV keeps every error; fronts,
    ratios and plots use these masked copies.
    """
    ref_nx = ref_meta.get("grid", {}).get("nx", np.inf)
    floors = {"diagram_error": _f(ref_meta.get("change_diagram")),
              "field_error": _f(ref_meta.get("change_field"))}
    out = []
    for r in rows:
        r = dict(r)
        if r.get("status") == "ok":
            f = factor if _f(r.get("nx")) >= ref_nx else factor_coarser
            for k, floor in floors.items():
                if np.isfinite(floor) and not (_f(r.get(k)) > f * floor):
                    r[k] = float("nan")
        out.append(r)
    return out


def score_rows(rows, raw_dir: Path, ref: dict) -> None:
    """Fill ``diagram_error`` and ``field_error`` of every run with raw outputs (in place)."""
    for r in rows:
        if r.get("status") != "ok" or not r.get("raw"):
            continue
        with np.load(raw_dir / r["raw"]) as f:
            r["diagram_error"] = metrics.diagram_error(f["diagram"], f["x_edges"],
                                                       ref["diagram"], ref["diagram_x_edges"])
            r["field_error"] = metrics.field_error(f["final"], f["r_edges"], f["x_edges"],
                                                   ref["field_obs"], ref["obs_r_edges"],
                                                   ref["obs_x_edges"])


def _row_head(cand: Candidate) -> dict:
    return {"curve": cand.curve, "family": cand.family, "scheme": cand.scheme,
            "integrator": cand.integrator, "nx": cand.grid.nx, "n_inner": cand.grid.n_inner,
            "n_surface": cand.grid.n_surface, "N": cand.grid.n, "rtol": cand.rtol,
            "atol": cand.atol}


#: Integrators whose native libraries are not fork-safe once initialised in the parent
#: (SuperLU_MT's threads: a forked child deadlocked at 602 unknowns); they run in a spawned
#: child, which first warms up on its own (import and a tiny solve, not timed).
SPAWN_INTEGRATORS = ("cvode-sparse",)


def _child(conn, cand, scene, raw_dir, warm=False):
    try:
        if warm:
            warm_up(scene, [cand.scheme], [cand.integrator], cand.family == BASELINE)
        conn.send(measure(cand, scene, raw_dir))
    except BaseException as exc:   # report any failure as a row, never hang the parent
        conn.send({**_row_head(cand), "status": f"error: {type(exc).__name__}: {exc}"[:300]})
    finally:
        conn.close()


def measure_isolated(cand: Candidate, scene: Scene, raw_dir: Path, timeout_s: float) -> dict:
    """:func:`measure` in a forked child killed after ``timeout_s`` seconds (status
    ``"timeout"``); its VmHWM is the run's own peak memory plus the inherited interpreter."""
    spawn = cand.integrator in SPAWN_INTEGRATORS
    ctx = mp.get_context("spawn" if spawn else "fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, cand, scene, raw_dir, spawn))
    t0 = time.perf_counter()
    proc.start()
    child.close()
    row = None
    if parent.poll(timeout_s):
        try:
            row = parent.recv()
        except EOFError:
            row = None
    proc.join(5)
    if proc.is_alive():
        proc.kill()
        proc.join()
    if row is None:
        status = (f"timeout after {timeout_s:.0f} s" if time.perf_counter() - t0 >= timeout_s
                  else f"crashed (exit code {proc.exitcode})")
        row = {**_row_head(cand), "status": status, "wall_s": time.perf_counter() - t0}
    return row


# --------------------------------------------------------------------------------------------
# Pareto fronts and ratios


def pareto_front(wall, err) -> np.ndarray:
    """Indices of the runs no other run beats in both time and error, fastest first.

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
        if err[i] < best * (1 - 1e-2):   # a slower run must be measurably (1 %) more accurate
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


def best_at_error(rows, metric: str, target: float, family: str = "mol") -> dict:
    """The configuration that reaches ``target`` fastest: the cheapest single run with
    ``metric <= target`` among ``family`` rows (no interpolation), or an empty dict."""
    ok = [r for r in rows if r.get("status") == "ok" and r["family"] == family
          and _f(r.get(metric)) <= target]
    return min(ok, key=lambda r: r["wall_s"]) if ok else {}


def ratios(rows, defaults: dict, targets=(("diagram_error", 0.02, BASELINE, 10.0),
                                          ("diagram_error", 0.02, "scipy-bdf", 5.0),
                                          ("field_error", 0.20, BASELINE, 10.0))) -> list:
    """Speed-up of mol_drum's default over the baseline and scipy BDF at given errors.

    The default curve is ``defaults["scheme"]`` with ``defaults["integrator"]`` at the default
    tolerances over all grids; scipy BDF is the same scheme (the same operator) over all grids
    and tolerances; the baseline over all grids. A second row per target uses the envelope of
    all mol_drum candidates ("best mol_drum").
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    default = [r for r in ok if r["family"] == "mol" and r["scheme"] == defaults["scheme"]
               and r["integrator"] == defaults["integrator"]
               and _close(r["rtol"], defaults["rtol"])]
    every_mol = [r for r in ok if r["family"] == "mol"]
    out = []
    for metric, level, other, target in targets:
        if other == BASELINE:
            comp = [r for r in ok if r["family"] == BASELINE]
            comp_name = "baseline explicit FD"
        else:
            comp = [r for r in ok if r["family"] == "mol" and r["integrator"] == other
                    and r["scheme"] == defaults["scheme"]]
            comp_name = f"{defaults['scheme']} / {other} (all tolerances)"
        t_b, how_b = time_at_error([r["wall_s"] for r in comp], [r[metric] for r in comp],
                                   level)
        for who, rs in ((f"default: {defaults['scheme']} / {defaults['integrator']} "
                         f"rtol={defaults['rtol']:g}", default),
                        ("best mol_drum (envelope)", every_mol)):
            t_a, how_a = time_at_error([r["wall_s"] for r in rs], [r[metric] for r in rs],
                                       level)
            ratio = t_b / t_a if t_a > 0 else float("nan")
            note = _ratio_note(how_a, how_b)
            best = best_at_error(rs, metric, level)
            out.append({"metric": metric, "error_level": level, "candidate": who,
                        "versus": comp_name, "t_candidate_s": t_a, "t_candidate_how": how_a,
                        "t_versus_s": t_b, "t_versus_how": how_b, "ratio": ratio,
                        "target_ratio": target,
                        "met": bool(np.isfinite(ratio) and ratio >= target
                                    and how_a not in ("not reached", "no data")),
                        "note": note,
                        "fastest_single_run": _describe(best) if best else ""})
    return out


def curve_times(rows, targets=(("diagram_error", 0.02), ("field_error", 0.20))) -> list:
    """Per curve, the interpolated time to reach each target error and the fastest single
    run that reaches it; sorted by the time at the first target."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out = []
    for c in sorted({r["curve"] for r in ok}):
        rs = [r for r in ok if r["curve"] == c]
        row = {"curve": c}
        for metric, level in targets:
            t, how = time_at_error([r["wall_s"] for r in rs], [r[metric] for r in rs], level)
            best = best_at_error(rs, metric, level, family=rs[0]["family"])
            key = f"{metric}_{level:g}"
            row[f"t_{key}_s"] = t
            row[f"how_{key}"] = how
            row[f"fastest_run_{key}"] = _describe(best) if best else ""
        out.append(row)
    first = f"t_{targets[0][0]}_{targets[0][1]:g}_s"
    reached = f"how_{targets[0][0]}_{targets[0][1]:g}"
    out.sort(key=lambda r: (r[reached] == "not reached", _f(r[first])))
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
    tol = "" if r.get("rtol") in (None, "") else f" rtol={_f(r['rtol']):g}"
    return (f"{r['scheme']} / {r['integrator']} {r['nx']}x({r['n_inner']}+{r['n_surface']})"
            f"{tol}: {r['wall_s']:.3g} s, diagram {r['diagram_error']:.3g}, "
            f"field {r['field_error']:.3g}")


def _f(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _close(a, b) -> bool:
    return a is not None and b is not None and abs(_f(a) - _f(b)) <= 1e-12 * abs(_f(b))


# --------------------------------------------------------------------------------------------
# Output


ROW_FIELDS = ["curve", "family", "scheme", "integrator", "nx", "n_inner", "n_surface", "N",
              "rtol", "atol", "status", "wall_s", "wall_min_s", "repeats", "steps", "nfev",
              "njev", "peak_rss_mb", "diagram_error", "field_error", "phi_min", "phi_max",
              "mass_drift", "raw"]


def write_csv(rows, path: Path, fields) -> None:
    """One row per dict; missing keys left empty."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k)) for k in fields})


def read_csv(path: Path) -> list:
    """Rows of :func:`write_csv` with numbers parsed."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k in ("curve", "family", "scheme", "integrator", "status", "candidate",
                     "versus", "note", "t_candidate_how", "t_versus_how",
                     "fastest_single_run", "raw", "case"):
                continue
            if v in ("", None):
                r[k] = None
                continue
            try:
                r[k] = int(v) if v.lstrip("-").isdigit() else float(v)
            except ValueError:
                pass
    return rows


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return "" if v is None else v


def format_table(rows) -> str:
    """A fixed-width text table of benchmark rows."""
    head = (f"{'curve':<28} {'grid':>14} {'N':>7} {'rtol':>6} {'wall_s':>8} {'steps':>6} "
            f"{'nfev':>6} {'MiB':>6} {'diag_err':>9} {'field_err':>9} {'phi_min':>8} "
            f"{'phi_max':>7}  status")
    lines = [head, "-" * len(head)]
    for r in rows:
        g = f"{r['nx']}x({r['n_inner']}+{r['n_surface']})"
        tol = "" if r.get("rtol") in (None, "") else f"{_f(r['rtol']):.0e}"

        def num(k, spec):
            v = _f(r.get(k))
            return format(v, spec) if np.isfinite(v) else "-"
        lines.append(f"{r['curve']:<28} {g:>14} {r['N']:>7} {tol:>6} {num('wall_s', '8.3f')} "
                     f"{str(r.get('steps') or '-'):>6} {str(r.get('nfev') or '-'):>6} "
                     f"{num('peak_rss_mb', '6.0f')} {num('diagram_error', '9.4f')} "
                     f"{num('field_error', '9.4f')} {num('phi_min', '8.3f')} "
                     f"{num('phi_max', '7.3f')}  {r.get('status', '')}")
    return "\n".join(lines)


def plot_work_precision(rows, path: Path, title: str, marks=(0.02, 0.20),
                        ref_change=(None, None)) -> None:
    """Two log-log panels, wall time against diagram error and against field error, one
    Pareto-front curve per candidate (all its runs drawn faintly); errors below the
    reference's own change under refinement (``ref_change``) are shaded."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    ok = [r for r in rows if r.get("status") == "ok"]
    curves = sorted({r["curve"] for r in ok}, key=lambda c: (c != "baseline explicit FD", c))
    schemes = sorted(set(SCHEMES) | {r["scheme"] for r in ok if r["family"] == "mol"})
    cmap = plt.get_cmap("tab10")
    colour = {s: cmap(i % 10) for i, s in enumerate(schemes)}
    integs = sorted(set(CVODE_SOLVERS) | {"scipy-bdf"}
                    | {r["integrator"] for r in ok if r["family"] == "mol"})
    styles = ["-", "--", ":", "-.", (0, (5, 1, 1, 1))]
    markers = ["o", "s", "^", "v", "D", "P"]
    style = {n: (styles[i % len(styles)], markers[i % len(markers)])
             for i, n in enumerate(integs)}
    fig, axes = plt.subplots(1, 2, figsize=(15, 7.5), sharey=True)
    for ax, metric, name, mark, rc in zip(axes, ("diagram_error", "field_error"),
                                          ("surface diagram, 601 rows", "5 h cross-section"),
                                          marks, ref_change):
        if rc is not None and np.isfinite(_f(rc)):
            ax.axvspan(1e-9, _f(rc), color="0.85", zorder=0,
                       label="below the reference's change under refinement")
        for c in curves:
            rs = [r for r in ok if r["curve"] == c]
            w = np.array([r["wall_s"] for r in rs])
            e = np.array([r[metric] for r in rs])
            f = pareto_front(w, e)
            if rs[0]["family"] == BASELINE:
                kw = dict(color="k", ls="-", lw=2.5, marker="X", ms=8)
            else:
                ls, mk = style[rs[0]["integrator"]]
                kw = dict(color=colour[rs[0]["scheme"]], ls=ls, marker=mk, lw=1.4, ms=5)
            ax.plot(e, w, ls="none", marker=kw["marker"], color=kw["color"], alpha=0.25,
                    ms=4)
            ax.plot(e[f], w[f], label=c, **kw)
        errs = np.array([_f(r[metric]) for r in ok])
        errs = errs[np.isfinite(errs) & (errs > 0)]
        if errs.size:
            ax.set_xlim(min(errs.min(), mark) / 1.5, max(errs.max(), mark) * 1.5)
        ax.axvline(mark, color="grey", lw=1, ls="--")
        ax.text(mark, 0.98, f" {mark:.0%}", transform=ax.get_xaxis_transform(), va="top",
                color="grey")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(
            lambda v, _: f"{100 * v:.3g} %"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel(f"relative L2 error of the {name} (vs reference)")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"{name}")
    axes[0].set_ylabel("wall time of the whole solve (s), median of repeats")
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                   title="scheme / integrator\n(line: Pareto front;\nfaint: every run)",
                   title_fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def machine_info() -> dict:
    """nproc, CPU model, memory, Python and platform of this machine."""
    cpu = ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")),
                       "")
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            kb = int(next(ln for ln in f if ln.startswith("MemTotal")).split()[1])
            mem = f"{kb / 1024**2:.1f} GiB"
    except (OSError, StopIteration):
        pass
    return {"nproc": os.cpu_count(), "cpu": cpu or platform.processor(), "memory": mem,
            "python": platform.python_version(), "platform": platform.platform()}


# --------------------------------------------------------------------------------------------
# Scaling


@dataclass(frozen=True)
class ScalingCase:
    """One scaling run: integrator on a grid for ``duration_h`` of the paper scene."""

    integrator: str
    grid: Grid
    duration_h: float
    scheme: str = "upwind"
    rtol: float = 1e-4
    atol: float = 1e-7
    extra: dict = field(default_factory=dict)
    symmetry: bool | None = False


def scaling_grid(factor: float) -> Grid:
    """The default grid with every count multiplied by ``factor`` (N grows as factor^2)."""
    return Grid(max(1, round(BASE_GRID.nx * factor)), max(1, round(BASE_GRID.n_inner * factor)),
                max(1, round(BASE_GRID.n_surface * factor)))


def run_scaling_case(case: ScalingCase) -> dict:
    """Run one case in this process and report wall time and peak memory (call it in a fresh
    process: see :func:`run_fresh`)."""
    scene = Scene.paper().replace(duration=case.duration_h,
                                  observe=Observe(diagram_every=1 / 120))
    warm_up(scene, [case.scheme], [case.integrator], include_baseline=False)
    t0 = time.perf_counter()
    res = solve(scene, case.grid, scheme=case.scheme, integrator=case.integrator,
                rtol=case.rtol, atol=case.atol, **_symmetry_option(case.symmetry))
    wall = time.perf_counter() - t0
    return {"integrator": case.integrator, "scheme": case.scheme, "nx": case.grid.nx,
            "n_inner": case.grid.n_inner, "n_surface": case.grid.n_surface, "N": case.grid.n,
            "duration_h": case.duration_h, "rtol": case.rtol, "atol": case.atol,
            "wall_s": wall, "integrate_s": wall - res.stats.get("assemble_s", 0.0),
            "steps": res.stats.get("steps"), "nfev": res.stats.get("nfev"),
            "njev": res.stats.get("njev"), "peak_rss_mb": round(_vm_hwm_mb(), 1),
            "phi_min": float(res.final.min()), "phi_max": float(res.final.max()),
            "mass_drift": float(res.mass_drift), "status": "ok", **case.extra}


def run_fresh(case: ScalingCase, timeout_s: float) -> dict:
    """:func:`run_scaling_case` in a fresh Python process (honest peak memory), with a
    timeout."""
    spec = json.dumps({"integrator": case.integrator, "grid": asdict(case.grid),
                       "duration_h": case.duration_h, "scheme": case.scheme,
                       "rtol": case.rtol, "atol": case.atol, "extra": case.extra,
                       "symmetry": case.symmetry})
    head = {"integrator": case.integrator, "scheme": case.scheme, "nx": case.grid.nx,
            "n_inner": case.grid.n_inner, "n_surface": case.grid.n_surface, "N": case.grid.n,
            "duration_h": case.duration_h, "rtol": case.rtol, **case.extra}
    try:
        p = subprocess.run([sys.executable, "-m", "mol_drum.bench", "_one", spec],
                           capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {**head, "status": f"timeout after {timeout_s:.0f} s"}
    if p.returncode != 0:
        return {**head, "status": f"error: {p.stderr.strip().splitlines()[-1:]}"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def fit_exponent(n, t) -> float:
    """Least-squares slope of log t against log n."""
    n = np.asarray(n, float)
    t = np.asarray(t, float)
    ok = np.isfinite(n) & np.isfinite(t) & (t > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(n[ok]), np.log(t[ok]), 1)[0])


SCALING_FIELDS = ["integrator", "scheme", "nx", "n_inner", "n_surface", "N", "duration_h",
                  "rtol", "atol", "status", "wall_s", "integrate_s", "steps", "nfev", "njev",
                  "peak_rss_mb", "phi_min", "phi_max", "mass_drift", "case"]


def plot_scaling(rows, fits: dict, path: Path, title: str) -> None:
    """Wall time and peak memory against unknowns, log-log, one line per integrator."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    ok = [r for r in rows if r.get("status") == "ok" and r.get("case") == "sweep"]
    for i, integ in enumerate(sorted({r["integrator"] for r in ok})):
        rs = sorted((r for r in ok if r["integrator"] == integ), key=lambda r: r["N"])
        n = np.array([r["N"] for r in rs], float)
        lab = f"{integ} (time ~ N^{fits.get(integ, float('nan')):.2f})"
        axes[0].plot(n, [r["wall_s"] for r in rs], "o-", label=lab, color=f"C{i}")
        axes[1].plot(n, [r["peak_rss_mb"] for r in rs], "o-", label=integ, color=f"C{i}")
    import matplotlib.ticker
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("unknowns N")
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# Command line


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m mol_drum.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", nargs="?", default="run",
                   choices=["run", "rescore", "reference", "scaling", "profile", "_one"])
    p.add_argument("spec", nargs="?", help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    p.add_argument("--reference", type=Path, default=None,
                   help="reference npz (default OUT/reference.npz)")
    p.add_argument("--quick", action="store_true", help="a 1-2 minute subset")
    p.add_argument("--raw", type=Path, default=None,
                   help="folder of the runs' raw outputs (default OUT/raw, not committed)")
    p.add_argument("--only", nargs="*", default=None,
                   help="keep candidates whose curve contains any of these strings")
    p.add_argument("--levels", type=int, nargs="*", default=None,
                   help="grid ladder levels (0 = 345x(16+12); default -2..2)")
    p.add_argument("--rtols", type=float, nargs="*", default=None)
    p.add_argument("--max-run-s", type=float, default=60.0,
                   help="skip the finer grids of a curve once its predicted run time exceeds "
                        "this (s); a run is killed after 3x this")
    p.add_argument("--baseline-max-s", type=float, default=600.0,
                   help="the budget of one explicit-baseline run (s): predicted longer runs are "
                        "skipped, longer runs killed (the issue's 10 minutes)")
    p.add_argument("--scheme", default=None, help="reference/profile: advection scheme")
    p.add_argument("--integrator", default="cvode", help="reference/profile: integrator")
    p.add_argument("--level", type=int, default=3, help="reference: ladder level")
    p.add_argument("--verify-with", type=Path, default=None,
                   help="reference: a reference npz one level coarser, already computed, to "
                        "measure the change under refinement against (instead of solving it)")
    p.add_argument("--nx", type=int, default=690, help="profile: ladder grid with this nx")
    p.add_argument("--rtol", type=float, default=None, help="reference/profile: rtol")
    return p


def main(argv=None) -> int:
    """Entry point of ``python -m mol_drum.bench``."""
    args = _parser().parse_args(argv)
    if args.command == "_one":
        case = json.loads(args.spec)
        case["grid"] = Grid(**case["grid"])
        print(json.dumps(run_scaling_case(ScalingCase(**case))))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    ref_path = args.reference or args.out / "reference.npz"
    if args.command == "reference":
        return _main_reference(args, ref_path)
    if args.command == "scaling":
        return _main_scaling(args)
    if args.command == "profile":
        return _main_profile(args, ref_path)
    if args.command == "rescore":
        return _main_rescore(args, ref_path)
    return _main_run(args, ref_path)


def _reference_scheme(requested):
    if requested:
        return requested
    return next(s for s in REFERENCE_SCHEMES if s in SCHEMES)


def _main_reference(args, ref_path):
    scheme = _reference_scheme(args.scheme)
    rtol = 1e-6 if args.rtol is None else args.rtol
    print(f"reference: {scheme} / {args.integrator}, level {args.level} "
          f"({ladder_grid(args.level)}), rtol={rtol:g}, verified against level "
          f"{args.level - 1}", flush=True)
    ref = make_reference(Scene.paper(), args.level, scheme, args.integrator, rtol, rtol * 1e-3,
                         verify=args.verify_with is None)
    if args.verify_with is not None:
        coarse = load_reference(args.verify_with)
        ref["meta"].update(reference_change(coarse, ref))
    save_reference(ref, ref_path)
    m = ref["meta"]
    print(json.dumps(m, indent=1))
    print(f"wrote {ref_path} ({ref_path.stat().st_size / 1e6:.2f} MB)")
    return 0


def _main_run(args, ref_path):
    scene = Scene.paper()
    defaults = solve_defaults()
    if args.quick:
        levels = args.levels if args.levels is not None else [-2, -1]
        rtols = args.rtols or [1e-3, 1e-4]
        integrators = ["cvode", "cvode-band", "scipy-bdf"]
    else:
        levels = args.levels if args.levels is not None else [-2, -1, 0, 1, 2]
        rtols = args.rtols or [1e-3, 1e-4]
        integrators = None
    cands = candidates(levels, rtols, integrators,
                       extra_rtols=() if args.quick or args.rtols else [1e-6])
    if not any(c.family == "mol" and c.scheme == defaults["scheme"]
               and c.integrator == defaults["integrator"]
               and _close(c.rtol, defaults["rtol"]) for c in cands):
        cands += [Candidate("mol", defaults["scheme"], defaults["integrator"], ladder_grid(lv),
                            defaults["rtol"], defaults["atol"]) for lv in levels]
    if args.only:
        cands = [c for c in cands if any(s in c.curve for s in args.only)]
    used_schemes = sorted({c.scheme for c in cands if c.family == "mol"})
    used_integ = sorted({c.integrator for c in cands if c.family == "mol"})
    print(f"{len(cands)} candidate runs; baseline "
          f"{'included' if baseline_available() else 'NOT AVAILABLE (mol_drum.baseline missing)'}"
          f"; schemes {used_schemes}; integrators {used_integ}", flush=True)
    jit = warm_up(scene, used_schemes, [i for i in used_integ if i not in SPAWN_INTEGRATORS],
                  any(c.family == BASELINE for c in cands))
    print(f"warm-up (one-time JIT compilation, not counted in any run): {jit:.1f} s",
          flush=True)
    raw_dir = args.raw or args.out / "raw"
    rows = []
    t_start = time.perf_counter()
    last_wall = {}
    for c in cands:
        key = (c.curve, c.rtol)
        budget = args.baseline_max_s if c.family == BASELINE else args.max_run_s
        prev = last_wall.get(key)
        expo = 2.0 if c.family == BASELINE else 1.5
        if prev is not None and prev[0] * _growth(prev[1], c.grid.n, expo) > budget:
            row = {**_row_head(c), "status": f"skipped: predicted > {budget:.0f} s"}
            last_wall[key] = (prev[0] * _growth(prev[1], c.grid.n, expo), c.grid.n)
        else:
            row = measure_isolated(c, scene, raw_dir,
                                   timeout_s=budget if c.family == BASELINE else 3 * budget)
            if row.get("status") == "ok":
                last_wall[key] = (row["wall_s"], c.grid.n)
            else:
                last_wall[key] = (np.inf, c.grid.n)
        rows.append(row)
        print(f"[{time.perf_counter() - t_start:7.1f} s] {c.label}: "
              f"{_f(row.get('wall_s')):.3f} s, {row.get('steps')} steps, "
              f"phi in [{_f(row.get('phi_min')):.3f}, {_f(row.get('phi_max')):.3f}] "
              f"{row.get('status')}", flush=True)
    total = time.perf_counter() - t_start
    stem = "work_precision_quick" if args.quick else "work_precision"
    meta = {"command": "python -m mol_drum.bench " + " ".join(sys.argv[1:]),
            "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "machine": machine_info(), "total_s": total, "warm_up_s": jit}
    (args.out / f"{stem}_run.json").write_text(json.dumps(meta, indent=1))
    write_csv(rows, args.out / f"{stem}.csv", ROW_FIELDS)
    print(f"\nbenchmark runs took {total:.0f} s", flush=True)
    if not ref_path.exists():
        if not args.quick:
            print(f"no reference at {ref_path}: run `python -m mol_drum.bench reference`, then "
                  f"`python -m mol_drum.bench rescore` to compute the errors")
            return 0
        lv = max(levels) + 1
        print(f"no reference at {ref_path}: a stand-in on level {lv} "
              f"({_reference_scheme(None)}); errors are only indicative", flush=True)
        ref = make_reference(scene, lv, _reference_scheme(None), verify=False)
        save_reference(ref, ref_path)
    return _report(args, stem, ref_path, raw_dir)


def _main_rescore(args, ref_path):
    stem = "work_precision_quick" if args.quick else "work_precision"
    return _report(args, stem, ref_path, args.raw or args.out / "raw")


def _report(args, stem, ref_path, raw_dir):
    """Score the rows of OUT/stem.csv against the reference; write CSV, ratios, PNG."""
    ref = load_reference(ref_path)
    print(f"reference {ref_path}: {json.dumps(_short_meta(ref['meta']))}")
    rows = read_csv(args.out / f"{stem}.csv")
    score_rows(rows, raw_dir, ref)
    write_csv(rows, args.out / f"{stem}.csv", ROW_FIELDS)
    print()
    print(format_table(rows))
    masked = mask_unresolved(rows, ref["meta"])
    n_masked = sum(np.isnan(_f(m.get(k))) and np.isfinite(_f(r.get(k)))
                   for m, r in zip(masked, rows) for k in ("diagram_error", "field_error"))
    print(f"\n{n_masked} errors below 1.5x the reference's own change under refinement (3x "
          "for runs as fine as the reference) are left out of the fronts, ratios and plot")
    defaults = solve_defaults()
    rat = ratios(masked, defaults)
    for alt in ALTERNATE_DEFAULTS:
        # The same targets for other candidate defaults (e.g. the default before a change).
        proposed = {**defaults, **alt}
        if alt["scheme"] not in SCHEMES or all(proposed[k] == defaults[k] for k in alt):
            continue
        for r in ratios(masked, proposed):
            if r["candidate"].startswith("default"):
                r["candidate"] = r["candidate"].replace("default:", "if default were:")
                rat.append(r)
    rfields = ["metric", "error_level", "candidate", "versus", "t_candidate_s",
               "t_candidate_how", "t_versus_s", "t_versus_how", "ratio", "target_ratio", "met",
               "note", "fastest_single_run"]
    write_csv(rat, args.out / ("ratios_quick.csv" if args.quick else "ratios.csv"), rfields)
    print()
    for r in rat:
        print(f"at {r['metric']} = {r['error_level']:.0%}: {r['candidate']} vs {r['versus']}: "
              f"{_f(r['t_candidate_s']):.3g} s vs {_f(r['t_versus_s']):.3g} s -> ratio "
              f"{_f(r['ratio']):.3g} (target >= {r['target_ratio']:g}: "
              f"{'met' if r['met'] else 'MISSED'}; {r['note']})")
        if r["fastest_single_run"]:
            print(f"    fastest single run reaching it: {r['fastest_single_run']}")
    times = curve_times(masked)
    if times:
        write_csv(times, args.out / f"{stem}_time_at_target.csv", list(times[0]))
        print("\ntime to reach 2 % diagram error and 20 % field error, per curve "
              "(log-log along its Pareto front; 'not reached': its most accurate run):")
        for t in times:
            print(f"  {t['curve']:<28} diagram 2 %: {_f(t['t_diagram_error_0.02_s']):8.3g} s "
                  f"({t['how_diagram_error_0.02']:<12}) field 20 %: "
                  f"{_f(t['t_field_error_0.2_s']):8.3g} s ({t['how_field_error_0.2']})")
    run_meta = {}
    if (args.out / f"{stem}_run.json").exists():
        run_meta = json.loads((args.out / f"{stem}_run.json").read_text())
    m = run_meta.get("machine", machine_info())
    rm = ref["meta"]
    title = (f"mol_drum work-precision: paper scene, 5 h, 601 diagram rows; reference "
             f"{_short_meta(rm)['grid']} {rm['scheme']} rtol {rm['rtol']:g}\n"
             f"{m['nproc']} x {m['cpu']}, {run_meta.get('date', '')[:10]}"
             f"{'  (quick subset)' if args.quick else ''}")
    plot_work_precision(masked, args.out / f"{stem}.png", title,
                        ref_change=(rm.get("change_diagram"), rm.get("change_field")))
    print(f"\nwrote {args.out / (stem + '.csv')}, {args.out / (stem + '.png')}")
    return 0


def _growth(n_prev, n_new, exponent=1.5):
    """Predicted growth of run time from n_prev to n_new unknowns: N^1.5 for the implicit
    runs (more steps too), N^2 for forward Euler (its step falls as the cell width squared)."""
    return (n_new / max(n_prev, 1)) ** exponent


def _short_meta(meta):
    g = meta.get("grid", {})
    out = {"grid": f"{g.get('nx')}x({g.get('n_inner')}+{g.get('n_surface')})",
           "scheme": meta.get("scheme"), "integrator": meta.get("integrator"),
           "rtol": meta.get("rtol"), "wall_s": round(meta.get("wall_s", float("nan")), 1)}
    for k in ("change_diagram", "change_field"):
        if k in meta:
            out[k] = round(meta[k], 5)
    return out


def _main_scaling(args):
    factors = [1, 2, 4, 6, 8, 10] if not args.quick else [0.5, 1, 2]
    duration = 0.25 if not args.quick else 0.1
    default = solve_defaults()
    rows = []
    for integ in (default["integrator"], "cvode-band"):
        for f in factors:
            g = scaling_grid(f)
            # Band storage: N x (3 n_r + 1) doubles; keep it below ~4 GB.
            if integ == "cvode-band" and g.n * (3 * g.n_r + 1) * 8 > 4e9:
                rows.append({"integrator": integ, "N": g.n, "nx": g.nx, "n_inner": g.n_inner,
                             "n_surface": g.n_surface, "duration_h": duration,
                             "case": "sweep",
                             "status": "skipped: band storage > 4 GB"})
                continue
            case = ScalingCase(integ, g, duration, scheme=default["scheme"],
                               rtol=default["rtol"], atol=default["atol"],
                               extra={"case": "sweep"})
            r = run_fresh(case, timeout_s=args.max_run_s * 10)
            rows.append(r)
            print(f"{integ:12s} N={g.n:>8d} {r.get('status')}: {_f(r.get('wall_s')):.2f} s, "
                  f"{_f(r.get('peak_rss_mb')):.0f} MiB, steps {r.get('steps')}", flush=True)
    if not args.quick:
        g = Grid(1232, 59, 13)
        case = ScalingCase(default["integrator"], g, 5.0, scheme=default["scheme"],
                           rtol=default["rtol"], atol=default["atol"],
                           extra={"case": "grain-resolved 5 h"})
        r = run_fresh(case, timeout_s=3600)
        rows.append(r)
        print(f"grain-resolved 5 h, {g}: {r.get('status')} {_f(r.get('wall_s')):.1f} s, "
              f"{_f(r.get('peak_rss_mb')):.0f} MiB", flush=True)
    fits = {}
    for integ in {r["integrator"] for r in rows}:
        rs = [r for r in rows if r["integrator"] == integ and r.get("status") == "ok"
              and r.get("case") == "sweep"]
        fits[integ] = fit_exponent([r["N"] for r in rs], [r["wall_s"] for r in rs])
    stem = "scaling_quick" if args.quick else "scaling"
    write_csv(rows, args.out / f"{stem}.csv", SCALING_FIELDS)
    for k, v in sorted(fits.items()):
        print(f"fitted exponent of wall time vs N, {k}: {v:.3f}")
    m = machine_info()
    plot_scaling(rows, fits, args.out / f"{stem}.png",
                 f"mol_drum scaling: paper scene, {duration:g} h simulated (diagram every 30 s),"
                 f" scheme {default['scheme']}, rtol {default['rtol']:g}; grids 345k x "
                 f"(16k + 12k); {m['nproc']} x {m['cpu']}, {datetime.date.today()}")
    print(f"wrote {args.out / (stem + '.csv')}, {args.out / (stem + '.png')}")
    return 0


def _main_profile(args, ref_path):
    import cProfile
    import io
    import pstats
    lv = int(round(math.log2(args.nx / BASE_GRID.nx)))
    d = solve_defaults()
    cand = (Candidate(BASELINE, "upwind", BASELINE, ladder_grid(lv))
            if args.integrator == BASELINE else
            Candidate("mol", args.scheme or d["scheme"], args.integrator, ladder_grid(lv),
                      args.rtol or d["rtol"], (args.rtol or d["rtol"]) * 1e-3))
    prof = cProfile.Profile()
    prof.enable()
    _, wall, _, _ = run_candidate(cand, Scene.paper())
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(15)
    print(f"profile of {cand.label}: {wall:.2f} s")
    print(s.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
