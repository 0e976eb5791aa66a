"""Measuring runs: one candidate in this process, or in a child process killed on a timeout.

:func:`in_child` is the one isolation mechanism of the benchmark: a forked child (which
shares the parent's warmed-up imports) or a spawned one (a fresh interpreter, for native
libraries that are not fork-safe and for an honest peak memory), a pipe for the answer and a
kill when the run takes longer than its budget.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import platform
import time
from pathlib import Path

import numpy as np

from ...model.params import Observe
from ...model.scene import Scene
from ...numerics.grid import Grid
from ...run.solve import solve
from .. import baseline
from .candidates import BASELINE, Candidate

__all__ = ["run_candidate", "warm_up", "measure", "measure_isolated", "run_all", "in_child",
           "raw_name", "peak_rss_mb", "machine_info", "ROW_FIELDS", "SPAWN_INTEGRATORS"]

#: The columns of a benchmark row (:func:`measure`; the errors are filled in by scoring).
ROW_FIELDS = ["curve", "family", "scheme", "integrator", "nx", "n_inner", "n_surface", "N",
              "rtol", "atol", "status", "wall_s", "wall_min_s", "repeats", "steps", "nfev",
              "njev", "peak_rss_mb", "diagram_error", "field_error", "phi_min", "phi_max",
              "mass_drift", "raw"]
#: Integrators whose native libraries are not fork-safe once initialised in the parent
#: (SuperLU_MT's threads); they run in a spawned child, which first warms up on its own
#: (imports and a tiny solve, not timed).
SPAWN_INTEGRATORS = ("cvode-sparse",)


def run_candidate(cand: Candidate, scene: Scene):
    """Solve one candidate; returns ``(result, wall_s, r_edges, x_edges)``.

    ``wall_s`` is the whole call (assembly, integration, observation). The edges (mm) are the
    cells the result's values stand for: the finite-volume faces of the mesh. The baseline's
    nodes sit at the centres of the same mesh, so its node values are read as the averages
    of those cells too.
    """
    t0 = time.perf_counter()
    if cand.family == BASELINE:
        res = baseline.solve(scene, cand.grid)
    else:
        res = solve(scene, cand.grid, scheme=cand.scheme, integrator=cand.integrator,
                    rtol=cand.rtol, atol=cand.atol, symmetry=cand.symmetry)
    wall = time.perf_counter() - t0
    mesh = cand.grid.build(scene.geometry)
    if res.x.size != mesh.n_x or res.r.size != mesh.n_r:
        raise RuntimeError(f"{cand.label}: result on {res.r.size} x {res.x.size} points, "
                           f"mesh {mesh.n_r} x {mesh.n_x}")
    return res, wall, mesh.r_faces, mesh.x_faces


def warm_up(scene: Scene, schemes, integrators, include_baseline: bool) -> float:
    """Solve a tiny grid once with every scheme and integrator, in this process.

    The first solve in a process pays one-time costs (the integrators' lazy imports and
    first-call set-up); the benchmark measures the solves, so the parent pays them once
    before forking the runs. Returns the time it took (s).
    """
    t0 = time.perf_counter()
    short = scene.replace(duration=0.05, observe=Observe(diagram_every=0.025))
    g = Grid(12, 2, 2)
    for sch in schemes:
        for integ in integrators:
            solve(short, g, scheme=sch, integrator=integ)
    if include_baseline:
        baseline.solve(short, g)
    return time.perf_counter() - t0


def raw_name(cand: Candidate) -> str:
    """File name of a run's raw outputs."""
    tol = "" if cand.rtol is None else f"_rtol{cand.rtol:.0e}"
    g = cand.grid
    stem = f"{cand.scheme}_{cand.integrator}_{g.nx}x{g.n_inner}+{g.n_surface}{tol}"
    return stem.replace("/", "-") + ".npz"


def measure(cand: Candidate, scene: Scene, raw_dir: Path, repeat_below_s: float = 2.0,
            max_repeats: int = 5) -> dict:
    """Run ``cand`` (repeated while short), save its outputs, return one row (a dict).

    Short runs are repeated, ``max_repeats`` times below 0.4 s and 3 times below
    ``repeat_below_s``; the row gives the median and the minimum wall time. The diagram and
    the final field (float32) and the cell edges go to ``raw_dir / raw_name(cand)``, so the
    errors can be computed (and recomputed against a new reference) by
    :func:`~mol_drum.verification.bench.reference.score_rows`.
    """
    res, wall, r_e, x_e = run_candidate(cand, scene)
    walls = [wall]
    n_rep = 1
    if wall < repeat_below_s:
        n_rep = max_repeats if wall < 0.4 else 3
    for _ in range(n_rep - 1):
        walls.append(run_candidate(cand, scene)[1])
    st = res.stats
    phi_min, phi_max = res.phi_range
    row = {**cand.row, "status": "ok", "wall_s": float(np.median(walls)),
           "wall_min_s": float(min(walls)), "repeats": len(walls), "steps": st.get("steps"),
           "nfev": st.get("nfev"), "njev": st.get("njev"), "peak_rss_mb": round(peak_rss_mb(), 1),
           "phi_min": phi_min, "phi_max": phi_max, "mass_drift": float(res.mass_drift),
           "raw": raw_name(cand)}
    raw_dir.mkdir(parents=True, exist_ok=True)
    np.savez(raw_dir / row["raw"], diagram=res.diagram.astype(np.float32),
             final=res.final.astype(np.float32), r_edges=r_e, x_edges=x_e)
    return row


def _warm_and_measure(cand, scene, raw_dir, warm):
    if warm:
        warm_up(scene, [cand.scheme], [cand.integrator], cand.family == BASELINE)
    return measure(cand, scene, raw_dir)


def measure_isolated(cand: Candidate, scene: Scene, raw_dir: Path, timeout_s: float) -> dict:
    """:func:`measure` in a child process (:func:`in_child`) killed after ``timeout_s``.

    The child is forked (its VmHWM is the run's own peak memory plus the inherited
    interpreter), or spawned for :data:`SPAWN_INTEGRATORS`. A run that fails, crashes or
    times out gives a row whose ``status`` says so, with the time until then.
    """
    fresh = cand.integrator in SPAWN_INTEGRATORS
    t0 = time.perf_counter()
    row, failure = in_child(_warm_and_measure, (cand, scene, raw_dir, fresh), timeout_s,
                            fresh=fresh)
    if failure:
        row = {**cand.row, "status": failure, "wall_s": time.perf_counter() - t0}
    return row


def run_all(cands, scene: Scene, raw_dir: Path, max_run_s: float, baseline_max_s: float,
            on_row=None) -> list[dict]:
    """Measure every candidate in turn, each in its own child; returns one row per candidate.

    A curve (same curve and rtol) stops refining once its next run is predicted to exceed its
    budget, ``baseline_max_s`` for the baseline and ``max_run_s`` otherwise (from the last
    run's time, growing as N^2 for forward Euler, whose step falls as the cell width squared,
    and as N^1.5 for the implicit runs); the row says ``skipped``. A run is killed after its
    budget (baseline) or three times it (the others). ``on_row(cand, row)`` is called after
    every candidate.
    """
    rows, last = [], {}
    for c in cands:
        base = c.family == BASELINE
        budget = baseline_max_s if base else max_run_s
        prev = last.get((c.curve, c.rtol))
        predicted = (None if prev is None
                     else prev[0] * (c.grid.n / max(prev[1], 1)) ** (2.0 if base else 1.5))
        if predicted is not None and predicted > budget:
            row = {**c.row, "status": f"skipped: predicted > {budget:.0f} s"}
            wall = predicted
        else:
            row = measure_isolated(c, scene, raw_dir, timeout_s=budget if base else 3 * budget)
            wall = row["wall_s"] if row.get("status") == "ok" else np.inf
        last[(c.curve, c.rtol)] = (wall, c.grid.n)
        rows.append(row)
        if on_row is not None:
            on_row(c, row)
    return rows


# --------------------------------------------------------------------------------------------
# The child process


def _call(conn, func, args):
    try:
        reply = (True, func(*args))
    except BaseException as exc:   # report any failure, never leave the parent waiting
        reply = (False, f"error: {type(exc).__name__}: {exc}"[:300])
    try:
        conn.send(reply)
    finally:
        conn.close()


def in_child(func, args=(), timeout_s: float = 60.0, fresh: bool = False):
    """Call ``func(*args)`` in a child process, killed after ``timeout_s`` seconds.

    Parameters
    ----------
    func : callable
        A module-level function (it is pickled for a spawned child); it returns something
        picklable.
    args : tuple
    timeout_s : float
        The child is killed when it has not answered by then (s).
    fresh : bool
        Spawn a new interpreter (its own imports and memory) instead of forking this one.

    Returns
    -------
    value : object or None
        What ``func`` returned (None when it failed).
    failure : str
        ``""``, or what went wrong: ``"error: <type>: <message>"`` (an exception in the
        child), ``"timeout after <timeout_s> s"``, ``"crashed (exit code <k>)"``.
    """
    ctx = mp.get_context("spawn" if fresh else "fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_call, args=(child, func, args))
    t0 = time.perf_counter()
    proc.start()
    child.close()
    reply, ended = None, False
    try:
        ended = parent.poll(timeout_s)       # an answer, or the pipe closed by its death
        if ended:
            try:
                reply = parent.recv()
            except EOFError:
                reply = None
    finally:
        proc.join(5 if ended else 0)
        if proc.is_alive():
            proc.kill()
            proc.join()
        parent.close()
    if reply is None:
        if time.perf_counter() - t0 >= timeout_s:
            return None, f"timeout after {timeout_s:.0f} s"
        return None, f"crashed (exit code {proc.exitcode})"
    ok, value = reply
    return (value, "") if ok else (None, value)


# --------------------------------------------------------------------------------------------
# The machine and the process


def peak_rss_mb() -> float:
    """Peak resident memory of this process (MiB): VmHWM from /proc/self/status, else
    ``getrusage``'s maxrss."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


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
