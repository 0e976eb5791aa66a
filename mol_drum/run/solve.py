"""The one entry point: scene -> mesh -> operator -> integrator -> observers -> Result."""

from __future__ import annotations

import logging
import time
import warnings

import numpy as np

from .._checks import require_flag, require_number
from ..numerics.grid import DEFAULT_GRID, Grid
from ..numerics.initial import initial_field
from ..numerics.integrators import (DEFAULT_ATOL, DEFAULT_INTEGRATOR, DEFAULT_RTOL,
                                   IntegrationError, get_integrator, integrator_spec)
from .budget import check_memory, estimate_memory, layer_warnings
from .observers import Observers
from ..numerics.operator import DEFAULT_SCHEME, assemble
from .progress import Progress, as_progress
from .result import Result
from ..model.scene import Scene

__all__ = ["solve", "scene_and_grid"]

log = logging.getLogger(__name__)



def solve(scene: Scene | None = None, grid: Grid | None = None, *, scheme: str = DEFAULT_SCHEME,
          integrator=DEFAULT_INTEGRATOR, rtol: float = DEFAULT_RTOL,
          atol: float = DEFAULT_ATOL, symmetry: bool | None = None,
          progress: Progress | None = None, memory_limit: float | None = None,
          **integrator_options) -> Result:
    """Solve the tracer equation (Eq. 1) of ``scene`` by the method of lines.

    Parameters
    ----------
    scene : Scene, optional
        Default :meth:`Scene.paper`.
    grid : Grid, optional
        Default :data:`mol_drum.grid.DEFAULT_GRID`, 600 x (28 + 21) cells.
    scheme : str
        Advection scheme, one of :data:`mol_drum.numerics.schemes.SCHEMES` (default
        "rational3", a smooth bounded limiter: the fastest to the benchmark's targets).
    integrator : str or Integrator
        A name of :data:`mol_drum.integrators.INTEGRATORS` (default "cvode": CVODE BDF with
        GMRES preconditioned by the radial lines) or an instance. ``Result.integrator`` is
        its registry name either way (:func:`~mol_drum.numerics.integrators.integrator_spec`).
    rtol, atol : float
        Integrator tolerances, defaults 1e-3 and 1e-6 (phi is dimensionless).
    symmetry : bool or None
        Solve a mirror-symmetric scene (B = 0, pulses symmetric about L/2) on the left half
        of the drum, with a no-flux symmetry plane at L/2, and mirror the outputs. ``None``
        (default) does so whenever the scene is symmetric and ``grid.nx`` is even; ``False``
        always solves the whole drum; ``True`` insists (ValueError if impossible).
    progress : Progress, optional
        A :class:`~mol_drum.run.progress.Progress` (e.g. ``TextProgress()``), or any object
        with ``update(t, t_end)``; silent by default. ``solve`` closes it when the run ends,
        also when it fails.
    memory_limit : float, optional
        Bytes the run may use; refused before anything is built when the estimate
        (:mod:`mol_drum.run.budget`) exceeds it. Default: the memory available now
        (/proc/meminfo); ``math.inf`` turns the check off.
    **integrator_options
        Passed to the integrator's factory (e.g. ``krylov_dim=10``).

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        Bad options (naming the option and the allowed values), or a run that would not
        fit in memory (naming the estimate and the parameter responsible).
    mol_drum.integrators.IntegrationError
        The integrator failed; carries its message and the time reached.
    """
    scene, grid = scene_and_grid(scene, grid)
    rtol, atol = (require_number(k, v, 0, 1, lo_open=True, hi_open=True)
                  for k, v in (("rtol", rtol), ("atol", atol)))
    method = get_integrator(integrator, **integrator_options)
    name, options = integrator_spec(method) or ("", {})
    progress = as_progress(progress)

    half = _use_half_domain(scene, grid, symmetry)
    if memory_limit is not None and memory_limit != float("inf"):
        require_number("memory_limit", memory_limit, 0, lo_open=True, unit="bytes")
    check_memory(estimate_memory(scene, grid, half=half, integrator=method), memory_limit)
    layers = layer_warnings(scene)
    for note in layers:
        warnings.warn(note, stacklevel=2)
    start = time.perf_counter()
    L = scene.geometry.length
    mesh = grid.build(scene.geometry, x_range=(0.0, 0.5 * L) if half else None)
    op = assemble(mesh, scene, scheme)
    y0 = initial_field(mesh, scene.initial, L)
    obs = Observers(mesh, scene.observe, scene.duration, mirror=half)
    assembled = time.perf_counter()
    log.info("assembled %s in %.3f s", mesh, assembled - start)
    try:
        stats = method.integrate(op, y0, obs.times, obs.record, progress, rtol, atol)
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
    return obs.result(scene, grid, scheme=scheme, method=repr(method), integrator=name,
                      integrator_options=options, rtol=float(rtol), atol=float(atol),
                      stats=stats)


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

