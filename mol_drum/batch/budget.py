"""The memory of a whole sweep, checked before its first point is solved: the largest
point's solve (:func:`mol_drum.run.budget.estimate_memory`) times the points solved at once
on this machine, the table of every point, and the Results that ``measure="result"`` keeps.
:func:`~mol_drum.batch.spec.plan_sweep` calls :func:`tasks_memory` with its planned tasks.
"""

from __future__ import annotations

import builtins

from ..numerics.integrators import DEFAULT_INTEGRATOR, get_integrator
from ..run.budget import BASE_BYTES, MemoryEstimate, estimate_memory
from .executor import Failure

__all__ = ["sweep_memory", "tasks_memory", "TABLE_BYTES_PER_POINT"]

#: Bytes per point of the sweep's table (points, observed summaries, the CSV rows): 1.4 KB
#: measured for two varied paths and the default summaries (200,000 points, ru_maxrss),
#: rounded up.
TABLE_BYTES_PER_POINT = 2000
#: Points whose memory is estimated one by one; a larger sweep is sampled evenly.
_SAMPLED = 200


def _workers(executor) -> tuple[int, bool]:
    """(points solved at once on this machine, in processes of their own?)."""
    if executor is None:
        return 1, False
    count = getattr(executor, "_max_workers", None)
    processes = "Process" in type(executor).__name__
    return (int(count) if isinstance(count, int) and count > 0 else 1), processes


def sweep_memory(scene, points, grid, grid_for, options: dict, solve_options: dict, *,
                 observe=None, executor=None) -> MemoryEstimate:
    """The memory of a whole sweep on this machine: the largest point times the points
    solved at once, the table of every point, and the kept Results of ``observe="result"``.

    The largest point is found among all points (an even sample of ``_SAMPLED`` = 200 of a
    larger sweep); points whose scene is invalid are skipped (they fail, costing nothing).
    ``grid_for(scene, grid)`` gives a point's grid (:func:`~mol_drum.batch.spec.grid_for`); a
    :class:`~mol_drum.batch.spec.SweepPlan` carries this estimate as ``memory``.
    """
    step = max(1, len(points) // _SAMPLED)
    tasks = [None] * len(points)
    for i in range(0, len(points), step):
        try:
            point_scene = scene.replace(**points[i])
            tasks[i] = (point_scene, grid_for(point_scene, grid))
        except ValueError as exc:
            tasks[i] = Failure(type(exc).__name__, str(exc))
    keep = observe == "result" and isinstance(observe, str)
    return tasks_memory(points, tasks, options, solve_options, keep=keep, executor=executor)


def tasks_memory(points, tasks, options, solve_options, *, keep, executor
                 ) -> MemoryEstimate:
    """:func:`sweep_memory` of the points' planned ``(scene, grid)`` tasks."""
    extra = {k: v for k, v in solve_options.items()
             if k not in ("scheme", "integrator", "rtol", "atol", "symmetry", "solver",
                          "progress", "memory_limit")}
    method = get_integrator(_integrator_name(solve_options),
                            **{**getattr(solve_options.get("solver"), "options", {}), **extra})
    step = max(1, len(points) // _SAMPLED)
    largest, kept = None, 0
    for point, task in builtins.zip(points[::step], tasks[::step]):
        if isinstance(task, Failure):
            continue
        try:
            est = estimate_memory(*task, half=options["symmetry"], integrator=method)
        except ValueError:
            continue
        if largest is None or est.total > largest[1].total:
            largest = (point, est)
        kept = max(kept, sum(b for b, _ in est.records.values()))
    n = len(points)
    records = {"sweep table": (TABLE_BYTES_PER_POINT * n, f"vary ({n:,} points)")}
    if keep:
        records["kept Results"] = (kept * n, f"measure = \"result\" keeps {n:,} Results "
                                             "(their diagrams and snapshots)")
    solver = {}
    if largest is not None:
        workers, processes = _workers(executor)
        point, est = largest
        size = est.total - BASE_BYTES + (BASE_BYTES if processes else 0)
        what = ", ".join(f"{k} = {v!r}" for k, v in point.items())
        solver["points being solved"] = (workers * size, f"{workers} point(s) at once, the "
                                                         f"largest {what}: {est.largest[2]}")
    return MemoryEstimate(solver, records)


def _integrator_name(solve_options: dict):
    if solve_options.get("integrator") is not None:
        return solve_options["integrator"]
    solver = solve_options.get("solver")
    return DEFAULT_INTEGRATOR if solver is None else solver.integrator
