"""A sweep's specification checked before its first point.

:func:`check_sweep` refuses at once, with one ``ValueError`` naming the parameter, what
would otherwise fail point by point (on a cluster: a thousand failed tasks) or grind:

- options that are the same for every point: the solve options after defaults
  (:func:`mol_drum.batch.store.resolve_options`), the grid or cell sizes, ``zip``,
  ``observe``, ``executor``, ``progress``, ``out``;
- a varied value that no point can use (``initial.count = 1.5``, an unknown
  ``diffusion.interface``): refused naming the path and the value, while values that are
  bad only in some combinations stay per-point failures;
- a sweep larger than :data:`MAX_POINTS`, or one whose memory (the points being solved at
  once, the table of every point, kept Results) exceeds the memory available, before the
  list of points is even built.
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

from .._checks import require_flag, require_number
from ..model import paths as _paths
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..numerics.integrators import DEFAULT_INTEGRATOR, get_integrator
from ..run.budget import BASE_BYTES, MemoryEstimate, check_memory, estimate_memory
from .store import resolve_options

__all__ = ["MAX_POINTS", "TABLE_BYTES_PER_POINT", "check_sweep", "sweep_memory",
           "value_range"]

#: Points of one sweep: above this, split it (the executor holds a future per point).
MAX_POINTS = 10**6
#: Bytes per point of the sweep's table (points, observed summaries, the CSV rows): 1.4 KB
#: measured for two varied paths and the default summaries (200,000 points, ru_maxrss),
#: rounded up.
TABLE_BYTES_PER_POINT = 2000
#: Points whose memory is estimated one by one; a larger sweep is sampled evenly.
_SAMPLED = 200
#: Distinct values of one path checked up front (the rest fail, if they do, per point).
_CHECKED_VALUES = 1000


def check_sweep(scene, vary, grid=None, *, zip=False, observe=None, executor=None,
                progress=None, out=None, solve_options=None) -> None:
    """Refuse a sweep that cannot run, before any point is solved (see the module).

    Parameters are those of :func:`mol_drum.batch.sweep`.

    Raises
    ------
    ValueError
        Naming the parameter (``scene``, ``vary``, ``grid``, ``zip``, ``observe``,
        ``executor``, ``progress``, ``out`` or the solve option) and what is allowed.
    """
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    require_flag("zip", zip)
    if not (observe is None or observe == "result" and isinstance(observe, str)
            or callable(observe)):
        raise ValueError(f"measure must be None, \"result\" or a callable Result -> dict | "
                         f"array, got {observe!r}")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must be None or a concurrent.futures.Executor (with "
                         f"submit), got {type(executor).__name__}")
    if progress is not None and not callable(getattr(progress, "update", None)):
        raise ValueError(f"progress must be None or have a callable update, got "
                         f"{type(progress).__name__}")
    if out is not None and not isinstance(out, (str, os.PathLike)):
        raise ValueError(f"out must be None or a folder path, got {type(out).__name__}")
    options = resolve_options({} if solve_options is None else solve_options)
    _check_grid(grid)
    count = _count(vary, zip)
    if count is not None and count > MAX_POINTS:
        raise ValueError(f"vary gives {count:,} points, more than {MAX_POINTS:,}: split the "
                         "sweep (fewer values per path, or --zip)")
    from .sweep import _grid_for, points_of

    _, points = points_of(scene, vary, zip)
    _check_values(scene, points)
    check_memory(sweep_memory(scene, points, grid, _grid_for, options, solve_options or {},
                              observe=observe, executor=executor), what="this sweep")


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

    The largest point is found among all points (an even sample of :data:`_SAMPLED` of a
    larger sweep); points whose scene is invalid are skipped (they fail, costing nothing).
    """
    extra = {k: v for k, v in solve_options.items()
             if k not in ("scheme", "integrator", "rtol", "atol", "symmetry", "solver",
                          "progress", "memory_limit")}
    method = get_integrator(_integrator_name(solve_options),
                            **{**getattr(solve_options.get("solver"), "options", {}), **extra})
    step = max(1, len(points) // _SAMPLED)
    largest, kept = None, 0
    for point in points[::step]:
        try:
            point_scene = scene.replace(**point)
            point_grid = grid_for(point_scene, grid)
            est = estimate_memory(point_scene, point_grid, half=options["symmetry"],
                                  integrator=method)
        except ValueError:
            continue
        if largest is None or est.total > largest[1].total:
            largest = (point, est)
        kept = max(kept, sum(b for b, _ in est.records.values()))
    n = len(points)
    records = {"sweep table": (TABLE_BYTES_PER_POINT * n, f"vary ({n:,} points)")}
    if observe == "result" and isinstance(observe, str):
        records["kept Results"] = (kept * n, f"observe = \"result\" keeps {n:,} Results "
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
