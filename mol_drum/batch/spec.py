"""A sweep checked once, into the plan that :func:`~mol_drum.batch.sweeping.sweep` executes.

:func:`plan_sweep` expands the points once (:func:`points_of`), builds each point's scene
and grid (:func:`grid_for`) and returns a :class:`SweepPlan` (:func:`check_sweep`: the same
without the plan). It refuses at once, with one ``ValueError`` naming the parameter, what
would otherwise fail point by point (on a cluster: a thousand failed tasks) or grind:

- options that are the same for every point: the solve options after defaults
  (:func:`mol_drum.batch.store.resolve_options`), the grid or cell sizes, ``zip``,
  ``measure``, ``executor``, ``progress``, ``out``, ``tie``;
- a varied value that no point can use (``initial.count = 1.5``, an unknown
  ``diffusion.interface``): refused naming the path and the value, while values that are
  bad only in some combinations stay per-point failures;
- a sweep larger than :data:`MAX_POINTS` (before its points are built), or one whose
  memory (the points solved at once, the table of every point, kept Results) exceeds the
  memory available.
"""

from __future__ import annotations

import builtins
import inspect
import itertools
import math
import numbers
import os
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._checks import require_flag, require_number
from ..analysis.observables import summaries
from ..model import paths as _paths
from ..model.params import Geometry
from ..model.scene import Scene
from ..numerics.grid import DEFAULT_GRID, Grid
from ..run.budget import MemoryEstimate, check_memory
from ..run.progress import Progress, as_progress
from ..run.solve import SHORTHANDS, solve, solver_of
from .budget import TABLE_BYTES_PER_POINT, sweep_memory, tasks_memory
from .executor import Failure
from .store import resolve_options

# (sweep_memory and TABLE_BYTES_PER_POINT live in budget.py; still importable from here.)
__all__ = ["MAX_POINTS", "TABLE_BYTES_PER_POINT", "SweepPlan", "plan_sweep", "check_sweep",
           "points_of", "grid_for", "sweep_memory", "value_range"]

#: Points of one sweep: above this, split it (the executor holds a future per point).
MAX_POINTS = 10**6
#: Distinct values of one path checked up front (the rest fail, if they do, per point).
_CHECKED_VALUES = 1000


@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep, ready to run: what :func:`plan_sweep` returns and
    :func:`~mol_drum.batch.sweeping.sweep` executes.

    Attributes
    ----------
    scene, names, zipped, tie : Scene, tuple of str, bool, dict
        The base scene, the varied paths, ``zip`` and the checked ties (target -> source).
    points : list of dict
        ``{path: value}`` of every point, in the sweep's order (expanded once).
    tasks : list
        Per point, ``(scene, grid)`` to solve (ties applied, the grid counted on the point's
        geometry), or the :class:`~mol_drum.batch.executor.Failure` of an invalid point.
    solve_options : dict
        The keywords of every point's :func:`mol_drum.solve`, with the whole ``solver``.
    measure, keep : callable or None, bool
        Run on the worker on each Result (None: the Result is sent back and kept).
    executor, out : concurrent.futures.Executor or None, path-like or None
        Where the points are solved, and the resumable store's folder.
    progress : Progress
        The reporter, already through :func:`~mol_drum.run.progress.as_progress`.
    memory : MemoryEstimate
        The whole sweep's memory, checked against the memory available.
    """

    scene: Scene
    names: tuple
    points: list
    zipped: bool
    tasks: list
    tie: dict
    solve_options: dict
    measure: Callable | None
    keep: bool
    executor: object
    out: object
    progress: Progress
    memory: MemoryEstimate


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


def plan_sweep(scene, vary, grid=None, *, zip=False, tie=None, measure=None, solver=None,
               executor=None, out=None, progress=None, **solve_options) -> SweepPlan:
    """Check a sweep and plan it: the points expanded once, each point's scene and grid.

    Parameters are those of :func:`mol_drum.batch.sweeping.sweep` (without ``observe``).
    Nothing is solved and nothing is written.

    Raises
    ------
    ValueError
        Naming the parameter (``scene``, ``vary``, ``grid``, ``zip``, ``tie``, ``measure``,
        ``executor``, ``progress``, ``out`` or the solve option) and what is allowed.
    """
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    require_flag("zip", zip)
    fn, keep = _measurer(measure)
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must be None or a concurrent.futures.Executor (with "
                         f"submit), got {type(executor).__name__}")
    reporter = as_progress(progress, unit="points")
    if out is not None and not isinstance(out, (str, os.PathLike)):
        raise ValueError(f"out must be None or a folder path, got {type(out).__name__}")
    solve_options = _one_solver(solver, solve_options)
    options = resolve_options(solve_options)
    _check_grid(grid)
    count = _count(vary, zip)
    if count is not None and count > MAX_POINTS:
        raise ValueError(f"vary gives {count:,} points, more than {MAX_POINTS:,}: split the "
                         "sweep (fewer values per path, or --zip)")
    names, points = points_of(scene, vary, zip)
    _check_values(scene, points)
    tie = _paths.check_ties(scene, tie, varied=names)
    tasks = []
    for point in points:
        try:
            point_scene = _paths.apply_ties(scene.replace(**point), tie)
            tasks.append((point_scene, grid_for(point_scene, grid)))
        except ValueError as exc:
            tasks.append(Failure(type(exc).__name__, str(exc)))
    memory = tasks_memory(points, tasks, options, solve_options, keep=keep,
                          executor=executor)
    check_memory(memory, what="this sweep")
    return SweepPlan(scene, tuple(names), points, zip, tasks, tie, solve_options, fn, keep,
                     executor, out, reporter, memory)


def check_sweep(scene, vary, grid=None, *, zip=False, measure=None, executor=None,
                progress=None, out=None, solve_options=None, observe=None) -> None:
    """Refuse a sweep that cannot run (the ``ValueError`` of :func:`plan_sweep`), before
    any point is solved: :func:`plan_sweep` without the plan. Parameters are those of
    :func:`mol_drum.batch.sweeping.sweep` (``solve_options``: its other keywords, ``solver``
    among them; ``observe``: deprecated, ``measure``)."""
    if observe is not None:
        warnings.warn("check_sweep(observe=) is now check_sweep(measure=)",
                      DeprecationWarning, stacklevel=2)
        measure = observe if measure is None else measure
    plan_sweep(scene, vary, grid, zip=zip, measure=measure, executor=executor,
               progress=progress, out=out, **dict(solve_options or {}))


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


def grid_for(scene, grid) -> Grid:
    """The grid of one point: a Grid as is; a spacing (mm) re-counted on its geometry
    (see ``grid`` of :func:`mol_drum.batch.sweeping.sweep`)."""
    _check_grid(grid)
    if grid is None:
        return DEFAULT_GRID
    if isinstance(grid, Grid):
        return grid
    if isinstance(grid, str):
        return Grid.from_spacing(scene.geometry, *DEFAULT_GRID.spacing(Geometry()))
    return Grid.from_spacing(scene.geometry, *grid)


def _measurer(measure):
    """(function run on the worker, or None for the Result itself; keep Results?)."""
    if measure is None:
        return summaries, False
    if isinstance(measure, str) and measure == "result":
        return None, True
    if isinstance(measure, str) or not callable(measure):
        raise ValueError(f"measure must be None, \"result\" or a callable Result -> dict | "
                         f"array, got {measure!r}")
    return measure, False


def value_range(a, b, n, name: str = "vary") -> list[float]:
    """``n`` values evenly from ``a`` to ``b`` (the CLI's ``PATH=a:b:n``), checked first:
    finite ends, ``1 <= n <=`` :data:`MAX_POINTS` (no 745 GiB ``linspace``).

    Raises
    ------
    ValueError
        Starting with ``name`` (e.g. ``--vary 'flow.A[0]=1:inf:3'``).
    """
    for end, value in (("a", a), ("b", b)):
        try:
            require_number(end, value)
        except ValueError as exc:
            raise ValueError(f"{name}: a:b:n needs finite numbers a and b: {exc}") from None
    try:
        n = require_number("n", n, 1, MAX_POINTS, integer=True)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc} (values per path)") from None
    return [float(v) for v in np.linspace(a, b, n)]


def _check_grid(grid) -> None:
    if grid is None or isinstance(grid, Grid) or isinstance(grid, str) and grid == "spacing":
        return
    if isinstance(grid, (tuple, list)) and len(grid) == 3:
        for name, value in zip(("dx", "dr_inner", "dr_surface"), grid):
            require_number(f"grid spacing {name}", value, 0, lo_open=True, unit="mm")
        return
    raise ValueError(f"grid must be None, a Grid, \"spacing\" or a cell-size tuple "
                     f"(dx, dr_inner, dr_surface) in mm, got {grid!r}")


def _count(vary, zip) -> int | None:
    """Points of ``vary`` from the lengths alone (None when a value has no length)."""
    if not isinstance(vary, dict) or not vary:
        return None
    lengths = []
    for values in vary.values():
        if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__len__"):
            return None
        lengths.append(len(values))
    return max(lengths) if zip else math.prod(lengths)


def _same(a, b) -> bool:
    try:
        return type(a) is type(b) and bool(a == b)
    except (TypeError, ValueError):
        return a is b


def _check_values(scene, points) -> None:
    """Refuse a varied value of the wrong kind (a word for a number, 1.5 for a count, an
    unknown name) that fails in every point it is part of. A number of the right kind out
    of its range stays a per-point failure: ranges can depend on other parameters
    (``surface_thickness`` on the gap)."""
    if not points:
        return
    bad = []
    for path in points[0]:
        tried: set = set()
        current = _paths.get(scene, path)
        for point in points:
            value = point[path]
            try:
                key = (type(value).__name__, value)
                if key in tried:
                    continue
                tried.add(key)
            except TypeError:        # unhashable: checked each time it appears
                pass
            if len(tried) > _CHECKED_VALUES:
                break
            if _number_like(current, value):
                continue
            try:
                scene.replace(**{path: value})
                continue
            except ValueError as exc:
                why = str(exc)
            if not any(_valid(scene, p) for p in points if _same(p[path], value)):
                bad.append(f"{path} = {value!r}: {why}")
    if bad:
        raise ValueError("bad vary value(s), no point can use them: " + "; ".join(bad))


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _number_like(current, value) -> bool:
    """``value`` is a number of the kind of ``current`` (an integer for an integer)."""
    if not (_is_number(current) and _is_number(value)):
        return False
    return not isinstance(current, numbers.Integral) or isinstance(value, numbers.Integral)


def _valid(scene, point) -> bool:
    try:
        scene.replace(**point)
    except ValueError:
        return False
    return True
