"""Parameter sweeps: one solve per point, on any executor, resumable from a store.

>>> from mol_drum import Scene, Grid
>>> from mol_drum.batch import sweep
>>> s = sweep(Scene(duration=0.5), {"diffusion.surface_axial": [20, 40]}, Grid(40, 3, 2))
>>> s.observed["inner_spacing_ratio"].shape
(2,)
"""

from __future__ import annotations

import builtins
import inspect
import itertools
import time
import warnings
from typing import Any, Callable

import numpy as np

from ..analysis.observables import summaries
from ..model import paths as _paths
from ..model.params import Geometry
from ..numerics.grid import DEFAULT_GRID, Grid
from ..numerics.method import Solver
from ..run.progress import as_progress
from ..run.result import Result
from ..run.solve import SHORTHANDS, solve, solver_of
from .around import fit_ties, vary_around
from .executor import Failure, Outcome, map_ordered
from .spec import check_sweep
from .store import PointStore, point_key
from .table import Sweep

__all__ = ["sweep", "points_of"]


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


def points_of(scene, vary: dict, zip: bool = False) -> tuple[list[str], list[dict]]:
    """The varied paths and the list of points ``{path: value}`` of a sweep.

    The outer product of the values (the last path varying fastest), or the values paired
    in order when ``zip`` is true. Every bad entry is named in one ``ValueError``: unknown
    paths (with the allowed ones), values that are not a non-empty sequence, and for
    ``zip`` sequences of unequal length.
    """
    if not isinstance(vary, dict) or not vary:
        raise ValueError(f"vary must be a non-empty dict {{path: values}}, got {vary!r}")
    problems, columns = [], {}
    for path, values in vary.items():
        try:
            _paths.get(scene, path)
        except ValueError as exc:
            problems.append(str(exc))
            continue
        if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__"):
            problems.append(f"vary[{path!r}] = {values!r} must be a sequence of values")
            continue
        values = [v.item() if isinstance(v, np.generic) else v for v in values]
        if not values:
            problems.append(f"vary[{path!r}] is empty: need at least one value")
            continue
        columns[path] = values
    if zip and not problems and len({len(v) for v in columns.values()}) > 1:
        lengths = ", ".join(f"{p}: {len(v)}" for p, v in columns.items())
        problems.append(f"zip=True needs values of one length, got {lengths}")
    if problems:
        raise ValueError("bad vary: " + "; ".join(problems))
    names = list(columns)
    combos = (builtins.zip(*columns.values()) if zip
              else itertools.product(*columns.values()))
    return names, [dict(builtins.zip(names, c)) for c in combos]


def _grid_for(scene, grid):
    """The grid of one point: a Grid as is; a spacing (mm) re-counted on its geometry."""
    if grid is None:
        return DEFAULT_GRID
    if isinstance(grid, Grid):
        return grid
    if isinstance(grid, str) and grid == "spacing":
        return Grid.from_spacing(scene.geometry, *DEFAULT_GRID.spacing(Geometry()))
    if isinstance(grid, (tuple, list)) and len(grid) == 3:
        return Grid.from_spacing(scene.geometry, *grid)
    raise ValueError(f"grid must be None, a Grid, \"spacing\" or a cell-size tuple "
                     f"(dx, dr_inner, dr_surface) in mm, got {grid!r}")


def _measurer(measure):
    """(function run on the worker or None for the Result itself, its name for the store
    key, keep Results?)."""
    if measure is None:
        return summaries, "mol_drum.summaries", False
    if isinstance(measure, str):
        if measure == "result":
            return None, "result", True
        raise ValueError(f"measure = {measure!r}: need None (the default summaries), "
                         "\"result\" or a callable Result -> dict | array")
    if not callable(measure):
        raise ValueError(f"measure must be None, \"result\" or a callable, got {measure!r}")
    name = getattr(measure, "__qualname__", type(measure).__qualname__)
    return measure, f"{getattr(measure, '__module__', '?')}.{name}", False


def _one_solver(solver, solve_options: dict) -> dict:
    """``solve_options`` with the method in one Solver: ``solver`` with the shorthands
    (``scheme=``, ...) and the integrator's options (``krylov_dim=``) folded in; the other
    keywords of :func:`mol_drum.solve` (``symmetry``, ...) as they are."""
    keywords = {n for n, p in inspect.signature(solve).parameters.items()
                if p.kind is p.KEYWORD_ONLY or p.kind is p.POSITIONAL_OR_KEYWORD}
    keywords -= {"solver", *SHORTHANDS}
    rest = {k: v for k, v in solve_options.items() if k in keywords}
    method = {k: v for k, v in solve_options.items() if k not in keywords}
    return {"solver": solver_of(solver, **method), **rest}


def sweep(scene, vary: dict | None = None, grid=None, *, zip: bool = False,
          tie: dict | None = None, measure=None, solver: Solver | None = None, executor=None,
          out=None, progress=None, observe=None, around=None, n: int | None = None,
          seed=None, **solve_options) -> Sweep:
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
    solve_options = _one_solver(solver, solve_options)
    check_sweep(scene, vary, grid, zip=zip, observe=measure, executor=executor,
                progress=progress, out=out, solve_options=solve_options)
    names, points = points_of(scene, vary, zip)
    tie = _paths.check_ties(scene, tie, varied=names)
    fn, observer, keep = _measurer(measure)
    store = None if out is None else PointStore(out)
    values: list[Any] = [None] * len(points)
    results: list[Result | None] = [None] * len(points)
    errors: dict[int, Failure] = {}
    todo, keys = [], {}
    for i, point in enumerate(points):
        try:
            point_scene = _paths.apply_ties(scene.replace(**point), tie)
            point_grid = _grid_for(point_scene, grid)
        except ValueError as exc:
            errors[i] = Failure(type(exc).__name__, str(exc))
            continue
        keys[i] = point_key(point_scene, point_grid, solve_options, fn) if store else None
        stored = store.get(keys[i], with_result=keep) if store is not None else None
        if stored is not None:
            values[i], results[i] = stored
            continue
        todo.append((i, (point_scene, point_grid)))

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
                errors[i] = Failure(type(exc).__name__, f"not stored: {exc}")

    progress = _Offset(as_progress(progress, unit="points"), len(points) - len(todo),
                       len(errors), len(points))
    map_ordered(_Point(fn, solve_options), [item for _, item in todo], executor,
                progress=progress, on_result=arrived)
    stats = {"points": len(points), "solved": len(todo), "reused": len(keys) - len(todo),
             "failed": len(errors), "wall_s": time.perf_counter() - start}
    return Sweep(vary=tuple(names), points_list=points, values=values,
                 errors=dict(sorted(errors.items())),
                 results=results if keep else None, zipped=bool(zip), stats=stats,
                 tie=tie)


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
