"""Parameter sweeps: one solve per point, on any executor, resumable from a store.

>>> from mol_drum import Scene, Grid
>>> from mol_drum.batch import sweep
>>> s = sweep(Scene(duration=0.5), {"diffusion.surface_axial": [20, 40]}, Grid(40, 3, 2))
>>> s.observed["inner_spacing_ratio"].shape
(2,)
"""

from __future__ import annotations

import time
import warnings
from typing import Any, Callable

from ..analysis.observables import OBSERVABLES, summaries
from ..numerics.method import Solver
from ..run.result import Result
from ..run.solve import solve
from .around import fit_ties, vary_around
from .batched import map_points
from .executor import Failure, Outcome
from .spec import SweepPlan, plan_sweep, points_of
from .store import PointStore, point_key
from .table import Sweep

__all__ = ["sweep", "run_plan", "points_of"]


class _Point:
    """What a worker runs: solve one (scene, grid) and measure it (picklable)."""

    def __init__(self, measure: Callable | None, solve_options: dict):
        self.measure = measure
        self.solve_options = solve_options

    def __call__(self, item):
        scene, grid = item
        start = time.process_time()
        result = solve(scene, grid, **self.solve_options)
        result.stats["cpu_s"] = time.process_time() - start
        return result if self.measure is None else self.measure(result)




def sweep(scene, vary: dict | None = None, grid=None, *, zip: bool = False,
          tie: dict | None = None, measure=None, solver: Solver | None = None, executor=None,
          out=None, progress=None, observe=None, around=None, n: int | None = None,
          seed=None, batch: int | None = None, **solve_options) -> Sweep:
    """Solve ``scene`` at every point of ``vary`` and observe each run.

    Parameters
    ----------
    scene : Scene or None
        The base scene; each point is ``scene.replace(**point)`` (:mod:`mol_drum.model.paths`).
        None with ``around``: the fitted scene.
    vary : dict
        ``{dotted path: values}``, e.g. ``{"diffusion.surface_axial": [20, 30, 40],
        "geometry.surface_thickness": [2.5, 3.6, 5.0]}``: the same paths as scene files and a
        fit's ``free`` (not with ``around``).
    grid : Grid, "spacing" or (dx, dr_inner, dr_surface), optional
        A Grid is used for every point (default :data:`~mol_drum.numerics.grid.DEFAULT_GRID`).
        A cell-size tuple (mm) re-counts the cells on each point's geometry with
        :meth:`Grid.from_spacing`, so a thicker surface layer is not coarsened; ``"spacing"``
        is the default grid's cell sizes on the paper drum (0.575, 0.586, 0.171 mm).
    zip : bool
        Pair the values in order instead of taking their outer product.
    tie : dict target -> source, optional
        Paths that follow another one at every point, as in a fit:
        ``{"diffusion.surface_radial": "diffusion.surface_axial"}`` keeps D_r^s = D_x^s
        while D_x^s is varied. A target may not be varied itself.
    measure : None, "result" or callable, optional
        ``None``: the scalars of :data:`mol_drum.analysis.observables.OBSERVABLES`
        (:func:`~mol_drum.analysis.observables.summaries`), computed on the worker. A
        picklable callable ``Result -> dict | array``: its value. ``"result"``: the whole
        Result is sent back and kept (``Sweep.results``; ~0.8 MB per 5 h diagram), with the
        summaries computed here.
    solver : Solver, optional
        How every point is solved (default ``Solver()``); ``scheme=``, ``integrator=``,
        ``rtol=``, ``atol=`` and integrator options in ``solve_options`` override its
        fields and options, as for :func:`mol_drum.solve`.
    executor : concurrent.futures.Executor, optional
        Serial when None; see :mod:`mol_drum.batch.executor` (processes, dask).
    out : str or path-like, optional
        A resumable store (:mod:`mol_drum.batch.store`): each finished point is written as
        it arrives, and points already there are not solved again. Unlike the CLI's output
        folder, this folder is meant to be re-used and grows; nothing in it is deleted.
    progress : Progress, optional
        A :class:`~mol_drum.run.progress.Progress` over points (e.g. ``TextProgress()`` or
        :class:`~mol_drum.batch.executor.PointProgress`): ``update(done, total,
        unit="points", failed=...)``; closed at the end.
    observe : deprecated
        The former name of ``measure``.
    around : fit, optional
        Sweep over ``n`` points drawn from a fit's uncertainty instead of ``vary``: a
        :class:`~mol_drum.inverse.result.FitResult` or any object with ``scene``, ``values`` and
        ``covariance`` by dotted path (:mod:`mol_drum.batch.around`). Its scene parameters
        are drawn from N(values, covariance) and zipped; its camera parameters do not enter;
        its ties (``settings.tie``) apply unless ``tie`` is given.
    n : int
        The number of points drawn with ``around``.
    seed : int, optional
        Of the draws with ``around``.
    batch : int, optional
        Solve up to this many points that share a grid in one run
        (:mod:`mol_drum.batch.batched`: cheaper for small grids, values within the
        tolerances of their own solves); default point by point.
    **solve_options
        Passed to :func:`mol_drum.solve` (the Solver shorthands, ``symmetry``, integrator
        options, ...).

    Returns
    -------
    Sweep
        Failed points (a parameter out of range, an integration failure, a lost worker) are
        in ``Sweep.errors`` with their exception's type and message; the others complete.
    """
    start = time.perf_counter()
    if observe is not None:
        if measure is not None:
            raise ValueError("give measure= only (observe= is its former name)")
        warnings.warn("sweep(observe=) is now sweep(measure=)", DeprecationWarning,
                      stacklevel=2)
        measure = observe
    if around is not None or n is not None:
        scene, vary, zip, tie = _around(scene, vary, tie, around, n, seed)
    plan = plan_sweep(scene, vary, grid, zip=zip, tie=tie, measure=measure, solver=solver,
                      executor=executor, out=out, progress=progress, **solve_options)
    return run_plan(plan, start=start, batch=batch)


def run_plan(plan: SweepPlan, *, start: float | None = None, batch: int | None = None) -> Sweep:
    """Execute a :class:`~mol_drum.batch.spec.SweepPlan`: reuse the points in its store,
    solve the others on its executor, and gather them into a :class:`Sweep`.

    ``start`` is the :func:`time.perf_counter` the wall time is counted from (default now);
    ``batch`` as for :func:`sweep`.
    A plan runs once: its progress is closed at the end (plan again to rerun).
    """
    start = time.perf_counter() if start is None else start
    points, fn, keep = plan.points, plan.measure, plan.keep
    store = None if plan.out is None else PointStore(plan.out)
    schema = tuple(OBSERVABLES) if fn is summaries or keep else None
    values: list[Any] = [None] * len(points)
    results: list[Result | None] = [None] * len(points)
    errors: dict[int, Failure] = {}
    todo, keys = [], {}
    for i, task in enumerate(plan.tasks):
        if isinstance(task, Failure):
            errors[i] = task
            continue
        keys[i] = point_key(*task, plan.solve_options, fn) if store else None
        stored = store.get(keys[i], with_result=keep, schema=schema) if store else None
        if stored is not None:
            values[i], results[i] = stored
            continue
        todo.append((i, task))
    if store is not None and todo:
        store.check_writable()          # before the first point, not after the last
    unstored: list[str] = []

    def arrived(k: int, outcome: Outcome):
        i = todo[k][0]
        if not outcome.ok:
            errors[i] = outcome.error
            return
        value = outcome.value
        if keep:
            results[i], value = value, summaries(value)
        values[i] = value
        if store is not None:
            try:
                store.put(keys[i], points[i], value, results[i])
            except (TypeError, ValueError, OSError) as exc:
                unstored.append(f"point {i}: {exc}")    # its value is kept all the same

    progress = _Offset(plan.progress, len(points) - len(todo), len(errors), len(points))
    map_points(_Point(fn, plan.solve_options), [item for _, item in todo], plan.executor,
               batch=batch, progress=progress, on_result=arrived)
    stats = {"points": len(points), "solved": len(todo), "reused": len(keys) - len(todo),
             "failed": len(errors), "not_stored": len(unstored),
             "wall_s": time.perf_counter() - start}
    if unstored:
        warnings.warn(f"sweep store: {len(unstored)} computed point(s) not stored in "
                      f"{plan.out} (kept in this sweep's table; a rerun solves them again): "
                      f"{unstored[0]}", UserWarning, stacklevel=2)
    return Sweep(vary=plan.names, points_list=points, values=values,
                 errors=dict(sorted(errors.items())),
                 results=results if keep else None, zipped=bool(plan.zipped), stats=stats,
                 tie=plan.tie)


def _around(scene, vary, tie, around, n, seed):
    """(scene, vary, zip, tie) of a sweep over ``n`` draws from the fit ``around``."""
    if around is None or n is None:
        raise ValueError("around= and n= go together: a sweep over n points drawn from a "
                         "fit's uncertainty")
    if vary is not None:
        raise ValueError("give vary= or around=, not both")
    vary = vary_around(around, n, seed)
    return (around.scene if scene is None else scene), vary, True, \
        (fit_ties(around) if tie is None else tie)


class _Offset:
    """Progress over the whole sweep: points reused or invalid count as done from the start."""

    def __init__(self, progress, done: int, failed: int, total: int):
        self.progress, self.done, self.failed, self.total = progress, done, failed, total
        progress.update(done, total, failed=failed)

    def update(self, done: float, total: float, **info) -> None:
        info["failed"] = self.failed + info.get("failed", 0)
        self.progress.update(self.done + done, self.total, **info)

    def close(self) -> None:
        self.progress.close()
