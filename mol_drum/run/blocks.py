"""Many vectors in one CVODE run: forward sensitivities of a solve, and batched solves.

Both integrate a :class:`~mol_drum.numerics.blocks.BlockOperator` with the solve's own
integrator, tolerances and sample times, and hand each block to its own
:class:`~mol_drum.run.observers.Observers`: one run's Python overhead for all blocks, plus a
matrix product and a preconditioner solve per block per callback.

- ``solve(scene, grid, sensitivities=paths)`` (:func:`solve_sensitivities`): the state and
  ds/dp for every named parameter; ``Result.sensitivities[path]`` is shaped like
  ``Result.diagram`` (1/unit of the parameter) and ``Result.sensitivity_snapshots[path]``
  like ``Result.snapshots``.
- :func:`solve_many`: scenes that share a grid, duration and observe, one Result each.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .._checks import require_flag
from ..model import paths as scene_paths
from ..model.scene import Scene
from ..numerics.blocks import batch_system, initial_blocks, sensitivity_system
from ..numerics.grid import Grid
from ..numerics.initial import initial_field
from ..numerics.operator import assemble
from ..numerics.sensitivity import derivative
from .budget import MemoryEstimate, check_memory, check_steps, estimate_memory, layer_warnings
from .observers import Observers, cross_section
from .progress import as_progress
from .solve import _use_half_domain, scene_and_grid, solver_of

__all__ = ["solve_sensitivities", "solve_many", "SYMMETRIC_PATHS", "SENSITIVITY_ATOL_FACTOR"]

#: Path prefixes whose sensitivity keeps a mirror-symmetric scene symmetric (so the half
#: drum serves): B_k and the pulse centres break the symmetry, and so does the length
#: (explicit centres stay where they are).
SYMMETRIC_PATHS = ("diffusion.", "flow.A", "geometry.surface_thickness", "geometry.r_",
                   "initial.width", "initial.edge")


#: The factor on the sensitivities' atol when ``error_control=False``. One weight vector
#: serves CVODE's error test, its Newton convergence test and GMRES' residual, so weights
#: of ~0 (atol x 1e8) left the sensitivities unconverged: on the fit-grade grid with
#: rational3, 5 h, errors of 3e-2 - 1.2 against central differences (D_r worst), 158 steps;
#: x 1e3: 2.9e-3 - 5.6e-3, 286 steps (in the error test: 0.8e-3 - 1.9e-3).
SENSITIVITY_ATOL_FACTOR = 1e3


def solve_sensitivities(scene: Scene, grid: Grid, sensitivities, solver, method, *,
                        symmetry=None, progress=None, memory_limit=None, error_control=True):
    """The solve of ``scene`` and its forward sensitivities (what ``solve(...,
    sensitivities=...)`` calls; the arguments are those of :func:`~mol_drum.run.solve.solve`
    after its defaults).

    Parameters
    ----------
    sensitivities : str or sequence of str
        Dotted paths (:mod:`mol_drum.model.paths`) of ``flow``, ``diffusion``, ``geometry``
        or ``initial``; a tuple field given whole (``"flow.A"``) stands for its entries.
    error_control : bool
        True (default): CVODE's error test covers the sensitivities as the state (CVODES'
        ``errconS = True``), so they are as accurate as the state. False: their atol times
        :data:`SENSITIVITY_ATOL_FACTOR`, so that the state chooses the steps (CVODES'
        ``errconS = False``, as far as one weight vector allows); with a limited scheme far
        fewer steps, the sensitivities then 3-4x less accurate (medians), still 5-6x more
        than forward differences of solves at the same tolerances (docs/performance.md).

    Returns
    -------
    Result
        With ``sensitivities[path]`` (n_t, n_x), d diagram / d p, and
        ``sensitivity_snapshots[path]`` {t: (n_r, n_x)}; ``stats["blocks"]`` = 1 + the
        number of parameters.

    Raises
    ------
    ValueError
        An unknown or unsupported path, ``cvode-band`` (its band Jacobian would span every
        block), or ``symmetry=True`` with a parameter that breaks the mirror symmetry.
    """
    names = scene_paths.scalar_paths(scene, sensitivities, what="a sensitivity needs")
    error_control = require_flag("sensitivity_error_control", error_control)
    _check_method(method, "sensitivities")
    symmetric = all(n.startswith(SYMMETRIC_PATHS) for n in names)
    if symmetry and not symmetric:
        raise ValueError("symmetry=True is not possible with sensitivities to flow.B or "
                         "initial.centres: they break the mirror symmetry")
    half = _use_half_domain(scene, grid, symmetry) and symmetric
    _check_run(scene, grid, method, half, 1 + len(names), memory_limit)
    start = time.perf_counter()
    x_range = (0.0, 0.5 * scene.geometry.length) if half else None

    def build_mesh(geometry):
        return grid.build(geometry, x_range=x_range)

    mesh = build_mesh(scene.geometry)
    op = assemble(mesh, scene, solver.scheme)
    derivs = [derivative(op, scene, n, build_mesh) for n in names]
    system = sensitivity_system(op, derivs)
    y0 = initial_blocks(initial_field(mesh, scene.initial, scene.geometry.length), derivs)
    observers = [Observers(mesh, scene.observe, scene.duration, mirror=half)
                 for _ in range(system.n_blocks)]
    atol = solver.atol
    if not error_control:
        atol = np.full(system.n, float(solver.atol))
        atol[mesh.n:] *= SENSITIVITY_ATOL_FACTOR
    stats = _integrate(system, y0, observers, method, solver, progress, start, atol)
    stats["sensitivity_error_control"] = error_control
    result = observers[0].result(scene, grid, solver=solver, stats={**stats, "n": mesh.n})
    for d, obs in zip(derivs, observers[1:]):
        result.sensitivities[d.path] = obs.diagram / d.scale
        result.sensitivity_snapshots[d.path] = {t: v / d.scale for t, v in obs.snapshots.items()}
    return result


def solve_many(scenes, grid: Grid | None = None, *, solver=None, scheme=None, integrator=None,
               rtol=None, atol=None, symmetry=None, progress=None, memory_limit=None,
               **integrator_options) -> list:
    """Solve many scenes that share a grid in one run (a block-diagonal system).

    Parameters
    ----------
    scenes : sequence of Scene
        At least one; all with the same ``duration`` and ``observe`` (the sample times are
        shared). Their geometries may differ (each block has its own mesh).
    grid, solver, scheme, integrator, rtol, atol, symmetry, progress, memory_limit,
    **integrator_options
        As for :func:`~mol_drum.run.solve.solve`; the half drum is used when every scene
        allows it.

    Returns
    -------
    list of Result
        One per scene, in order; each ``stats`` holds the batch's work (``blocks`` = the
        number of scenes, ``wall_s`` of the whole batch).

    Raises
    ------
    ValueError
        No scene, scenes with different durations or observe, or ``cvode-band``.
    """
    scenes = list(scenes)
    if not scenes:
        raise ValueError("scenes must hold at least one Scene")
    scenes = [scene_and_grid(s, grid)[0] for s in scenes]
    grid = scene_and_grid(scenes[0], grid)[1]
    first = scenes[0]
    if any(s.duration != first.duration or s.observe != first.observe for s in scenes):
        raise ValueError("solve_many needs scenes with the same duration and observe (their "
                         "sample times are shared); solve the others separately")
    solver = solver_of(solver, scheme=scheme, integrator=integrator, rtol=rtol, atol=atol,
                       **integrator_options)
    method = solver.build_integrator()
    _check_method(method, "solve_many")
    half = all(_use_half_domain(s, grid, symmetry) for s in scenes)
    for s in scenes[1:]:
        check_steps(s, grid, method)
    _check_run(first, grid, method, half, len(scenes), memory_limit)
    start = time.perf_counter()
    x_range = (0.0, 0.5 * first.geometry.length) if half else None
    meshes = [grid.build(s.geometry, x_range=x_range) for s in scenes]
    system = batch_system([assemble(m, s, solver.scheme) for m, s in zip(meshes, scenes)])
    y0 = np.concatenate([initial_field(m, s.initial, s.geometry.length)
                         for m, s in zip(meshes, scenes)])
    observers = [Observers(m, first.observe, first.duration, mirror=half) for m in meshes]
    stats = _integrate(system, y0, observers, method, solver, progress, start)
    return [obs.result(s, grid, solver=solver, stats={**stats, "n": m.n})
            for obs, s, m in zip(observers, scenes, meshes)]


def _check_method(method, what: str) -> None:
    if getattr(method, "linsolver", None) == "band":
        raise ValueError(f"{what}: integrator cvode-band is not supported (its band Jacobian "
                         "would span every block of the system); use 'cvode', 'cvode-gmres' "
                         "or 'cvode-sparse'")


def _check_run(scene, grid, method, half, blocks, memory_limit) -> None:
    """The solve's checks, with the memory of ``blocks`` solves."""
    one = estimate_memory(scene, grid, half=half, integrator=method)
    scaled = MemoryEstimate(
        {k: (b * blocks, f"{t} x {blocks} blocks") for k, (b, t) in one.solver.items()},
        {k: (b * blocks, f"{t} x {blocks} blocks") for k, (b, t) in one.records.items()})
    check_memory(scaled, memory_limit)
    check_steps(scene, grid, method)
    for note in layer_warnings(scene):
        warnings.warn(note, stacklevel=3)


def _integrate(system, y0, observers, method, solver, progress, start, atol=None) -> dict:
    """Integrate the block system, each block recorded by its observers; the stats.
    ``atol``: the solver's (None) or one per unknown."""
    progress = as_progress(progress, unit="h")
    record = _BlockRecorder(system, observers)
    assembled = time.perf_counter()
    try:
        stats = method.integrate(system, y0, observers[0].times, record, progress,
                                 solver.rtol, solver.atol if atol is None else atol)
    finally:
        progress.close()
    if not all(o.complete for o in observers):
        raise RuntimeError(f"integrator {method!r} broke the contract: not every sample time "
                           "was recorded")
    half = observers[0].mirror
    return {"blocks": system.n_blocks, "n_system": system.n, "nnz": int(system.A.nnz),
            "domain": "half (mirror plane at L/2)" if half else "whole", **stats,
            "assemble_s": assembled - start, "wall_s": time.perf_counter() - start}


class _BlockRecorder:
    """``record(t, Y)`` and ``record.block(times, Ys)`` handing each block to its
    observers. One sample of all blocks is recorded at once (the surface rows and tracer
    totals of every block by one slice and one ``einsum``): recording block by block cost
    more than the integration for 16 blocks of 860 cells."""

    def __init__(self, system, observers):
        self.split = system.split
        self.observers = observers
        self.shape = (system.n_blocks, system.block_n)
        self.volumes = system.volumes.reshape(self.shape)
        self.n_r = observers[0].mesh.n_r

    def __call__(self, t, y):
        first = self.observers[0]
        Y = y.reshape(self.shape)
        i = first._diagram_index.get(t)
        j = first._mass_index.get(t)
        rows = None if i is None else Y[:, self.n_r - 1::self.n_r]
        mass = None if j is None else np.einsum("ij,ij->i", Y, self.volumes)
        for b, obs in enumerate(self.observers):
            obs.n_recorded += 1
            if rows is not None:
                n_x = rows.shape[1]
                obs.diagram[i, :n_x] = rows[b]
                if obs.mirror:
                    obs.diagram[i, n_x:] = rows[b, ::-1]
            if mass is not None:
                obs.mass[j] = mass[b] * (2 if obs.mirror else 1)
        if t in first._snapshot_set:
            for obs, part in zip(self.observers, self.split(y)):
                obs.snapshots[t] = obs._whole(cross_section(obs.mesh, part))

    def block(self, times, ys):
        for obs, part in zip(self.observers, self.split(ys)):
            obs.record.block(times, part)
