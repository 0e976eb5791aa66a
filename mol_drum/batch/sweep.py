"""Parameter sweeps: one solve per point, on any executor, resumable from a store.

>>> from mol_drum import Scene, Grid
>>> from mol_drum.batch import sweep
>>> s = sweep(Scene(duration=0.5), {"diffusion.surface_axial": [20, 40]}, Grid(40, 3, 2))
>>> s.observed["inner_spacing_ratio"].shape
(2,)
"""

from __future__ import annotations

import builtins
import itertools
import time
from typing import Any, Callable

import numpy as np

from ..model import paths as _paths
from ..model.params import Geometry
from ..numerics.grid import DEFAULT_GRID, Grid
from ..run import observables as ob
from ..run.result import Result
from ..run.solve import solve
from .executor import Failure, Outcome, map_ordered
from .table import Sweep
from .spec import check_sweep
from .store import PointStore, point_key

__all__ = ["sweep", "summaries", "SUMMARIES", "points_of"]

#: The default observations of a sweep point (computed on the worker), name -> meaning.
SUMMARIES = {
    "inner_spacing_ratio": "mean interval of the inner-layer pulses at the end over the "
                           "initial one (Fig. 1c; <1: the pulses drew together)",
    "surface_contrast_end": "std over x of phi at the wall in the last diagram row (Fig. 1b)",
    "surface_mixing": "1 - surface contrast at the end / at t = 0: 0 unmixed, 1 uniform",
    "washout_half_time_h": "when the surface contrast first falls to half its start (h); "
                           "nan if not within the run",
    "upwelling_share": "share of the wall's tracer above the upwelling zone v_r^i(r_b) > 0 "
                       "at the end (Figs. 1b, 3a)",
    "wall_s": "wall time of the solve (s)",
    "cpu_s": "CPU time of the solve on its worker (s): its cost without the machine's load",
    "tracer_drift": "max |M(t) - M(0)| / M(0), the conservation check",
    "steps": "integrator steps",
}


def summaries(result: Result) -> dict:
    """The :data:`SUMMARIES` of one run: scalars from :mod:`mol_drum.run.observables`.

    Observables the run did not keep (no diagram, no snapshot) are nan.
    """
    nan = float("nan")
    out = dict.fromkeys(SUMMARIES, nan)
    if result.snapshots:
        out["inner_spacing_ratio"] = ob.inner_spacing_ratio(result)
    if result.diagram.size:
        c = ob.surface_contrast(result)
        out["surface_contrast_end"] = float(c[-1])
        out["surface_mixing"] = float(1 - c[-1] / c[0]) if c[0] > 0 else nan
        out["washout_half_time_h"] = ob.washout_half_time(result)
        out["upwelling_share"] = ob.upwelling_share(result)
    out["wall_s"] = float(result.stats.get("wall_s", nan))
    out["cpu_s"] = float(result.stats.get("cpu_s", nan))
    out["tracer_drift"] = result.mass_drift
    out["steps"] = result.stats.get("steps", nan)
    return out


def _keep_result(result: Result) -> Result:
    return result


class _Point:
    """What a worker runs: solve one (scene, grid) and observe it (picklable)."""

    def __init__(self, observe: Callable, solve_options: dict):
        self.observe = observe
        self.solve_options = solve_options

    def __call__(self, item):
        scene, grid = item
        start = time.process_time()
        result = solve(scene, grid, **self.solve_options)
        result.stats["cpu_s"] = time.process_time() - start
        return self.observe(result)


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


def _observer(observe):
    """(function run on the worker, its name for the store key, keep Results?)."""
    if observe is None:
        return summaries, "mol_drum.summaries", False
    if isinstance(observe, str):
        if observe == "result":
            return _keep_result, "result", True
        raise ValueError(f"observe = {observe!r}: need None (the default summaries), "
                         "\"result\" or a callable Result -> dict | array")
    if not callable(observe):
        raise ValueError(f"observe must be None, \"result\" or a callable, got {observe!r}")
    name = getattr(observe, "__qualname__", type(observe).__qualname__)
    return observe, f"{getattr(observe, '__module__', '?')}.{name}", False


def sweep(scene, vary: dict, grid=None, *, zip: bool = False, observe=None, executor=None,
          out=None, progress=None, **solve_options) -> Sweep:
    """Solve ``scene`` at every point of ``vary`` and observe each run.

    Parameters
    ----------
    scene : Scene
        The base scene; each point is ``scene.replace(**point)`` (:mod:`mol_drum.model.paths`).
    vary : dict
        ``{dotted path: values}``, e.g. ``{"diffusion.surface_axial": [20, 30, 40],
        "geometry.surface_thickness": [2.5, 3.6, 5.0]}``: the same paths as scene files and a
        fit's ``free``.
    grid : Grid, "spacing" or (dx, dr_inner, dr_surface), optional
        A Grid is used for every point (default :data:`~mol_drum.numerics.grid.DEFAULT_GRID`).
        A cell-size tuple (mm) re-counts the cells on each point's geometry with
        :meth:`Grid.from_spacing`, so a thicker surface layer is not coarsened; ``"spacing"``
        is the default grid's cell sizes on the paper drum (0.575, 0.586, 0.171 mm).
    zip : bool
        Pair the values in order instead of taking their outer product.
    observe : None, "result" or callable, optional
        ``None``: the scalars of :data:`SUMMARIES`, computed on the worker. A picklable
        callable ``Result -> dict | array``: its value. ``"result"``: the whole Result is
        sent back and kept (``Sweep.results``; ~0.8 MB per 5 h diagram), with the summaries
        computed here.
    executor : concurrent.futures.Executor, optional
        Serial when None; see :mod:`mol_drum.batch.executor` (processes, dask).
    out : str or path-like, optional
        A resumable store (:mod:`mol_drum.batch.store`): each finished point is written as
        it arrives, and points already there are not solved again. Unlike the CLI's output
        folder, this folder is meant to be re-used and grows; nothing in it is deleted.
    progress : object with ``update(done, failed, total)``, optional
        E.g. :class:`~mol_drum.batch.executor.PointProgress`.
    **solve_options
        Passed to :func:`mol_drum.solve` (``scheme``, ``rtol``, ``integrator``, ...).

    Returns
    -------
    Sweep
        Failed points (a parameter out of range, an integration failure, a lost worker) are
        in ``Sweep.errors`` with their exception's type and message; the others complete.
    """
    start = time.perf_counter()
    check_sweep(scene, vary, grid, zip=zip, observe=observe, executor=executor,
                progress=progress, out=out, solve_options=solve_options)
    names, points = points_of(scene, vary, zip)
    fn, _, keep = _observer(observe)
    store = None if out is None else PointStore(out)
    values: list[Any] = [None] * len(points)
    results: list[Result | None] = [None] * len(points)
    errors: dict[int, Failure] = {}
    todo, keys = [], {}
    for i, point in enumerate(points):
        try:
            point_scene = scene.replace(**point)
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

    if progress is not None:
        progress = _Offset(progress, len(points) - len(todo), len(errors), len(points))
    map_ordered(_Point(fn, solve_options), [item for _, item in todo], executor,
                progress=progress, on_result=arrived)
    stats = {"points": len(points), "solved": len(todo), "reused": len(keys) - len(todo),
             "failed": len(errors), "wall_s": time.perf_counter() - start}
    return Sweep(vary=tuple(names), points_list=points, values=values,
                 errors=dict(sorted(errors.items())),
                 results=results if keep else None, zipped=bool(zip), stats=stats)


class _Offset:
    """Progress over the whole sweep: points reused or invalid count as done from the start."""

    def __init__(self, progress, done: int, failed: int, total: int):
        self.progress, self.done, self.failed, self.total = progress, done, failed, total
        progress.update(done, failed, total)

    def update(self, done: int, failed: int, total: int) -> None:
        self.progress.update(self.done + done, self.failed + failed, self.total)

    def close(self) -> None:
        self.progress.close()
