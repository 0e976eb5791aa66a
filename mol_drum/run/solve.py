"""The one entry point: scene -> mesh -> operator -> integrator -> observers -> Result."""

from __future__ import annotations

import dataclasses
import logging
import time
import warnings

from .._checks import require_flag, require_number
from ..model.scene import Scene
from ..numerics.grid import DEFAULT_GRID, Grid
from ..numerics.initial import initial_field
from ..numerics.integrators import IntegrationError
from ..numerics.method import Solver
from ..numerics.operator import assemble
from .budget import check_memory, check_steps, estimate_memory, layer_warnings
from .observers import Observers
from .progress import Progress, as_progress
from .result import Result

__all__ = ["solve", "scene_and_grid", "solver_of", "SHORTHANDS"]

log = logging.getLogger(__name__)


def solve(scene: Scene | None = None, grid: Grid | None = None, *, solver: Solver | None = None,
          scheme: str | None = None, integrator=None, rtol: float | None = None,
          atol: float | None = None, symmetry: bool | None = None,
          progress: Progress | None = None, memory_limit: float | None = None,
          sensitivities=None, sensitivity_error_control: bool = True,
          **integrator_options) -> Result:
    """Solve the tracer equation (Eq. 1) of ``scene`` by the method of lines.

    Parameters
    ----------
    scene : Scene, optional
        Default :meth:`Scene.paper`.
    grid : Grid, optional
        Default :data:`mol_drum.numerics.grid.DEFAULT_GRID`, 600 x (28 + 21) cells.
    solver : Solver, optional
        How to solve (:class:`~mol_drum.numerics.method.Solver`: scheme, integrator and its
        options, tolerances), default ``Solver()``. The four keywords below and
        ``**integrator_options`` are shorthands: each given one overrides that field (or
        option) of ``solver``; ``Result.solver`` is what was used.
    scheme : str
        Advection scheme, one of :data:`mol_drum.numerics.schemes.SCHEMES` (default
        "rational3", a smooth bounded limiter: the fastest to the benchmark's targets).
    integrator : str
        A name of :data:`mol_drum.numerics.integrators.INTEGRATORS` (default "cvode": CVODE
        BDF with GMRES preconditioned by the radial lines). An Integrator instance is
        deprecated (:class:`~mol_drum.numerics.method.Solver`).
    rtol, atol : float
        Integrator tolerances, defaults 1e-3 and 1e-6 (phi is dimensionless).
    symmetry : bool or None
        Solve a mirror-symmetric scene (B = 0, pulses symmetric about L/2) on the left half
        of the drum, with a no-flux symmetry plane at L/2, and mirror the outputs. ``None``
        (default) does so whenever the scene is symmetric and ``grid.nx`` is even; ``False``
        always solves the whole drum; ``True`` insists (ValueError if impossible).
    progress : Progress, optional
        A :class:`~mol_drum.run.progress.Progress` (e.g. ``TextProgress()``), or any object
        with ``update(done, total, **info)``: here simulated hours ``(t, t_end)``, with
        ``unit="h"``; silent by default. ``solve`` closes it when the run ends,
        also when it fails.
    memory_limit : float, optional
        Bytes the run may use; refused before anything is built when the estimate
        (:mod:`mol_drum.run.budget`) exceeds it. Default: the memory available now
        (/proc/meminfo); ``math.inf`` turns the check off.
    sensitivities : str or sequence of str, optional
        Also integrate the forward sensitivities to these parameters (dotted paths of
        ``flow``, ``diffusion``, ``geometry``, ``initial``; ``"flow.A"`` for all its entries)
        in the same run (:mod:`mol_drum.run.blocks`): ``Result.sensitivities[path]``,
        d diagram / d p, shaped like ``Result.diagram``.
    sensitivity_error_control : bool
        True (default): the sensitivities are in CVODE's error test, as accurate as the
        state; False: the state alone chooses the steps (much cheaper with a limited
        scheme; the sensitivities then 3-4x less accurate, still 5-6x more than forward
        differences;
        :mod:`mol_drum.numerics.sensitivity`).
    **integrator_options
        Options of the integrator's factory (e.g. ``krylov_dim=10``): a shorthand for
        ``Solver(options=...)``, added to ``solver.options``.

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        Bad options (naming the option and the allowed values), or a run that would not
        fit in memory (naming the estimate and the parameter responsible).
    mol_drum.numerics.integrators.IntegrationError
        The integrator failed; carries its message and the time reached.
    """
    scene, grid = scene_and_grid(scene, grid)
    solver = solver_of(solver, scheme=scheme, integrator=integrator, rtol=rtol, atol=atol,
                       **integrator_options)
    method = solver.build_integrator()
    progress = as_progress(progress, unit="h")
    if sensitivities is not None:
        from .blocks import solve_sensitivities
        return solve_sensitivities(scene, grid, sensitivities, solver, method, symmetry=symmetry,
                                   progress=progress, memory_limit=memory_limit,
                                   error_control=sensitivity_error_control)

    half = _use_half_domain(scene, grid, symmetry)
    if memory_limit is not None and memory_limit != float("inf"):
        require_number("memory_limit", memory_limit, 0, lo_open=True, unit="bytes")
    check_memory(estimate_memory(scene, grid, half=half, integrator=method), memory_limit)
    layers = check_steps(scene, grid, method) + layer_warnings(scene)
    for note in layers:
        warnings.warn(note, stacklevel=2)
    start = time.perf_counter()
    L = scene.geometry.length
    mesh = grid.build(scene.geometry, x_range=(0.0, 0.5 * L) if half else None)
    op = assemble(mesh, scene, solver.scheme)
    y0 = initial_field(mesh, scene.initial, L)
    obs = Observers(mesh, scene.observe, scene.duration, mirror=half)
    assembled = time.perf_counter()
    log.info("assembled %s in %.3f s", mesh, assembled - start)
    try:
        stats = method.integrate(op, y0, obs.times, obs.record, progress, solver.rtol,
                                 solver.atol)
    except IntegrationError as exc:
        if layers:      # the likely cause, rather than the grid or the tolerances
            exc.args = (f"{exc.args[0]}; likely cause: {layers[0]}",)
        raise
    finally:
        progress.close()
    if not obs.complete:
        raise RuntimeError(f"integrator {method!r} broke the contract: not every sample time "
                           "was recorded")
    stats = {"n": mesh.n, "bandwidth": (op.lband, op.uband), "nnz": int(op.A.nnz),
             "domain": "half (mirror plane at L/2)" if half else "whole", **stats,
             "assemble_s": assembled - start, "wall_s": time.perf_counter() - start}
    return obs.result(scene, grid, solver=solver, stats=stats)


#: The fields of a Solver that solve, sweep and fit also take as keywords.
SHORTHANDS = ("scheme", "integrator", "rtol", "atol")


def solver_of(solver: Solver | None = None, *, scheme: str | None = None,
              integrator: str | None = None, rtol: float | None = None,
              atol: float | None = None, **integrator_options) -> Solver:
    """``solver`` (default ``Solver()``) with the given shorthands replacing its fields
    (None: not given) and ``integrator_options`` added to its ``options``.

    Raises
    ------
    ValueError
        ``solver`` is not a Solver, or a field or option is out of range (naming it).
    """
    if solver is None:
        solver = Solver()
    if not isinstance(solver, Solver):
        raise ValueError(f"solver must be a mol_drum.Solver, got {type(solver).__name__}")
    given = {k: v for k, v in dict(scheme=scheme, integrator=integrator, rtol=rtol,
                                   atol=atol).items() if v is not None}
    for k in ("rtol", "atol"):
        if k in given:
            given[k] = float(require_number(k, given[k], 0, 1, lo_open=True, hi_open=True))
    if integrator_options:
        given["options"] = {**solver.options, **integrator_options}
    return dataclasses.replace(solver, **given) if given else solver


def scene_and_grid(scene: Scene | None, grid: Grid | None) -> tuple[Scene, Grid]:
    """The defaults (paper scene, default grid) for None; ValueError for wrong types."""
    scene = Scene.paper() if scene is None else scene
    grid = DEFAULT_GRID if grid is None else grid
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    if not isinstance(grid, Grid):
        raise ValueError(f"grid must be a Grid, got {type(grid).__name__}")
    return scene, grid


def _use_half_domain(scene: Scene, grid: Grid, symmetry) -> bool:
    if symmetry is not None:
        symmetry = require_flag("symmetry", symmetry)      # 1 is not True
    possible = scene.is_mirror_symmetric and grid.nx % 2 == 0
    if symmetry and not possible:
        raise ValueError("symmetry=True needs a mirror-symmetric scene (all B_k = 0, pulses "
                         "symmetric about L/2) and an even grid.nx")
    return possible if symmetry is None else bool(symmetry)

