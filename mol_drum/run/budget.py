"""Memory a run will need, estimated from the counts alone before anything is allocated.

:func:`solve` calls :func:`check_memory` first, so a grid of 10^11 cells or a diagram sampled
every 1e-9 h is refused in milliseconds, naming the parameter responsible, instead of
growing for a minute and dying with ``MemoryError`` (or being killed by the system).

The figures are per unknown or per kept value, measured with ``ru_maxrss`` on the default
path (cvode, GMRES with the radial preconditioner, vanleer): peak RSS grew by 740 bytes per
unknown between 60,000 and 200,000 unknowns (the 966,000-unknown run of the README took
775 MiB, 840 bytes per unknown with the interpreter). Command (prints and writes
validation/memory_per_unknown.csv)::

    python validation/memory_per_unknown.py

The estimate rounds up (800 bytes per unknown, a 180 MiB interpreter with numpy, scipy and
scikit-sundae, a band or sparse LU by its full band) so that a refused run would really
not have fitted; it is a guard against the absurd, not a prediction to the megabyte.

A command holds more than its solve: ``run`` writes CSV copies, computes the summary's
observables and draws figures whose pcolormesh quads cost about 140 bytes each, all alive
at once (a 50,001-row diagram of 600 cells: 4 GB). :func:`estimate_memory` counts them with
``outputs=True, figures=True``; they replace the solver's memory, which is freed when the
solve returns. Whole ``run`` commands, peak RSS of a child process against the estimate
(prints and writes validation/memory_run_peak.csv)::

    python validation/memory_run_peak.py

gave estimate / peak between 1.13 and 1.20 (10,001 diagram rows with and without figures,
40 snapshots, 210,000 unknowns).

The pulses of ``initial.count`` and the flow's harmonics (``flow.A``, ``flow.B``) cost
little each but have no cap of their own. The same script, on a 0.1 h run of 60 x (4 + 3)
cells without figures (peak 117 MiB with 7 pulses): 10^6 pulses peaked at 139.4 MiB and
3 x 10^6 at 184.2 MiB, 23.4 bytes a pulse (the centres and the initial field's temporaries;
the estimate without them was 0.98 of that peak); 10^5 harmonics at 125.4 MiB and
3 x 10^5 at 149.7 MiB, 117 bytes a harmonic (the scene file's numbers and the flow's tuples).
They are counted (:data:`BYTES_PER_PULSE`, :data:`BYTES_PER_HARMONIC`). Their time is another
matter, not bounded here: the whole command took 74 s with 3 x 10^6 pulses and 30 s with
3 x 10^5 harmonics, against 2.3 s with the default 7 and 4 (wall time, load 1-8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.params import Pulses
from ..model.velocity import surface_velocity
from ..numerics.integrators import get_integrator

__all__ = ["MemoryEstimate", "estimate_memory", "estimate_figures", "check_memory",
           "available_memory", "BYTES_PER_UNKNOWN", "BASE_BYTES", "BYTES_PER_QUAD",
           "BYTES_PER_PULSE", "BYTES_PER_HARMONIC"]

#: Solver work per unknown (state, CVODE's BDF and GMRES vectors, operator, assembly).
BYTES_PER_UNKNOWN = 800
#: The interpreter with numpy, scipy, scikit-sundae and matplotlib loaded: 115-125 MiB
#: measured after the imports (a clean CI virtual environment the larger), with the
#: allocator's slack; 150 left a 20,000-snapshot run 4 % above its estimate there.
BASE_BYTES = 180 * 2**20
#: A drawn quadrilateral of a pcolormesh while its figure is alive and saved (the QuadMesh's
#: coordinates and colours, Agg's paths): 138 bytes fitted to two whole runs (module
#: docstring), rounded up.
BYTES_PER_QUAD = 140
#: What one kept snapshot costs beside its values (the array object, its dict entry and
#: time, the observer's bookkeeping): 20,000 snapshots of 420 values
#: peaked at 283.5 MiB where values and copies account for 3.5 kB each (module docstring).
BYTES_PER_SNAPSHOT = 400
#: One figure's canvas and cached renderer at 150 dpi: 3.3 MiB a figure fitted to a run
#: with 2,000 snapshots (2,005 figures alive at once, peak 6,854 MiB;
#: 2 MiB gave estimate / peak 0.64), rounded up.
BYTES_PER_FIGURE = 7 * 2**19
#: One pulse of ``initial.count``: its centre and the initial field's temporaries, 23.4 bytes
#: measured from 10^6 and 3 x 10^6 pulses (module docstring), rounded up.
BYTES_PER_PULSE = 24
#: One harmonic of ``flow.A`` or ``flow.B``: the scene file's number and the flow's tuple,
#: 117 bytes measured from 10^5 and 3 x 10^5 harmonics (module docstring), rounded up.
BYTES_PER_HARMONIC = 128


#: How much more steps per cell crossing the Krylov path took at most than at least
#: (0.25 / 0.069, :mod:`mol_drum.numerics.integrators.cvode`): a step bound within this
#: factor of max_steps is warned about.
STEP_RATE_SPREAD = 0.25 / 0.069


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a command needs, by part; each part maps a description to (bytes, the
    parameter that sets it).

    Parameters
    ----------
    solver : dict
        The solve's working memory (unknowns, the integrator's linear algebra), freed when
        the solve returns.
    records : dict
        What the run keeps (diagram rows, snapshots), held to the end.
    output : dict
        What the command builds after the solve, while the records are held (CSV copies,
        observables, figures and their rasters). It replaces the solver's memory, so the
        peak is ``BASE_BYTES + records + max(solver, output)``.
    """

    solver: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    output: dict = field(default_factory=dict)

    @property
    def parts(self) -> dict:
        """Every part, solver, records and output together."""
        return {**self.solver, **self.records, **self.output}

    @property
    def total(self) -> int:
        held = sum(b for b, _ in self.records.values())
        return BASE_BYTES + held + max(sum(b for b, _ in self.solver.values()),
                                       sum(b for b, _ in self.output.values()))

    @property
    def largest(self) -> tuple[str, int, str]:
        """(part, bytes, parameter) of the largest part."""
        parts = self.parts
        name = max(parts, key=lambda k: parts[k][0])
        return name, *parts[name]

    def __str__(self):
        return f"about {format_bytes(self.total)}"


def estimate_memory(scene, grid, *, half: bool | None = False, integrator=None,
                    figures: bool = False, outputs: bool = False) -> MemoryEstimate:
    """Estimate the memory of solving ``scene`` on ``grid``, from counts only.

    Parameters
    ----------
    scene : Scene
    grid : Grid
    half : bool or None
        The half drum is solved (mirror-symmetric scene): half the unknowns. None: as
        :func:`mol_drum.solve` decides by default (a symmetric scene on an even ``nx``).
    integrator : Integrator, optional
        Its :meth:`~mol_drum.numerics.integrators.base.Integrator.memory_bytes` gives the
        extra memory of its linear algebra. Default: the default integrator.
    outputs : bool
        Also count what ``run`` builds after the solve: the CSV tables' copies and the
        summary's observables (one float copy of the diagram).
    figures : bool
        Also count the figures of the run folder (:func:`estimate_figures`).

    Returns
    -------
    MemoryEstimate
    """
    method = get_integrator() if integrator is None else integrator
    if half is None:
        half = scene.is_mirror_symmetric and grid.nx % 2 == 0
    n_r, nx = grid.n_r, grid.nx
    n = (nx // 2 if half else nx) * n_r
    solver = {"unknowns": (BYTES_PER_UNKNOWN * n,
                           f"grid = {nx} x ({grid.n_inner} + {grid.n_surface}) cells "
                           f"({n:,} unknowns)")}
    solver.update(method.memory_bytes(n, n_r))
    rows, snaps = _records(scene)
    observe, T = scene.observe, scene.duration
    records = {}
    if rows:
        # The row buffer, the sample times and the mass record, 8 bytes each.
        records["diagram rows"] = (8 * rows * (nx + 3),
                                   f"observe.diagram_every = {observe.diagram_every:g} h "
                                   f"over duration = {T:g} h ({rows:,} rows of {nx} values)")
    if snaps:
        records["snapshots"] = (snaps * (8 * (n_r * nx + 2) + BYTES_PER_SNAPSHOT),
                                f"observe.snapshots ({snaps:,} times x {n_r * nx:,} values)")
    records.update(_scene_parts(scene))
    output = {}
    if outputs and rows:
        output["tables and observables"] = (
            2 * 8 * rows * (nx + 1), f"the diagram's CSV copy and its observables ({rows:,} "
            f"rows, observe.diagram_every = {observe.diagram_every:g} h)")
    if outputs and snaps:
        output["snapshot stack"] = (8 * snaps * n_r * nx,
                                    f"result.npz's copy of the snapshots ({snaps:,} times, "
                                    "observe.snapshots)")
    if figures:
        output.update(estimate_figures(rows, nx, n_r, snaps))
    return MemoryEstimate(solver, records, output)


def _scene_parts(scene) -> dict:
    """The pulses and the flow's harmonics, held from the scene's reading to the end."""
    pulses = scene.initial.count if isinstance(scene.initial, Pulses) else 0
    harmonics = len(scene.flow.A) + len(scene.flow.B)
    parts = {"flow harmonics": (BYTES_PER_HARMONIC * harmonics,
                                f"flow.A and flow.B ({harmonics:,} harmonics)")}
    if pulses:
        parts["initial pulses"] = (BYTES_PER_PULSE * pulses,
                                   f"initial.count = {pulses:,} pulses")
    return parts


def _records(scene) -> tuple[int, int]:
    """(diagram rows, snapshots) the run keeps."""
    observe, T = scene.observe, scene.duration
    rows = 0
    if observe.diagram_every is not None:
        rows = math.floor(T / observe.diagram_every * (1 + 1e-12)) + 1
    snaps = 1 if observe.snapshots is None else len(observe.snapshots)
    return rows, snaps


def estimate_figures(rows: int, nx: int, n_r: int, snapshots: int, *,
                     per_snapshot: bool | None = None) -> dict:
    """The parts of a run folder's figures (:func:`mol_drum.io.plot.run_figures`), all alive
    at once: the diagram's ``rows x nx`` quads, the cross-section panels (``n_r x nx`` quads
    each, twice when every snapshot also gets its own file) and each figure's raster.

    Returns
    -------
    dict
        Part -> (bytes, the parameter that sets it), as :attr:`MemoryEstimate.parts`.
    """
    if per_snapshot is None:
        per_snapshot = snapshots > 1
    parts = {}
    if rows:
        parts["diagram figure"] = (BYTES_PER_QUAD * rows * nx,
                                   f"diagram.png ({rows:,} rows x {nx} cells drawn; "
                                   "observe.diagram_every, or run --no-figures)")
    panels = snapshots * (2 if per_snapshot else 1)
    if panels:
        parts["cross-section figures"] = (
            BYTES_PER_QUAD * panels * n_r * nx,
            f"cross_section*.png ({panels:,} panels of {n_r} x {nx} cells; "
            "observe.snapshots, or run --no-figures)")
    count = 4 + (snapshots if per_snapshot else 0) + (1 if snapshots else 0)
    parts["figure rasters"] = (BYTES_PER_FIGURE * count,
                               f"{count} figures (observe.snapshots, or run --no-figures)")
    return parts


def available_memory() -> int | None:
    """``MemAvailable`` of /proc/meminfo (bytes), or None where there is no such file."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_memory(estimate: MemoryEstimate, memory_limit=None, *, what: str = "this run"
                 ) -> None:
    """Refuse a command whose estimate exceeds ``memory_limit`` (bytes; default: the memory
    available now, :func:`available_memory`; ``math.inf`` disables the check).

    ``what`` names the command in the message ("this run", "this sweep", "these figures").

    Raises
    ------
    ValueError
        Naming the estimate, the limit, the largest part and the parameter behind it.
    """
    limit = available_memory() if memory_limit is None else memory_limit
    if limit is None or estimate.total <= limit:
        return
    part, size, parameter = estimate.largest
    if limit < BASE_BYTES:
        raise ValueError(f"memory_limit = {format_bytes(limit)} is below the "
                         f"{format_bytes(BASE_BYTES)} that Python and its libraries take: "
                         f"{what} needs {estimate}")
    source = "the memory available now (MemAvailable)" if memory_limit is None \
        else "memory_limit"
    raise ValueError(
        f"{what} needs {estimate} but {source} is {format_bytes(limit)}; the largest part "
        f"is the {part}, {format_bytes(size)}, set by {parameter}: reduce it"
        + (", or pass a larger memory_limit (CLI --memory-limit) if you know better"
           if what == "this run" else ""))


def format_bytes(n) -> str:
    """1536 -> '1.5 KiB'."""
    if n == math.inf:
        return "unlimited"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} B" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024


#: Eq. (5): |v_x^i / v_x^s| = (r_s^2 - r_b^2)/(r_b^2 - r_i^2). Above WARN the run is slow (19.999
#: of a 20 mm gap: ratio 3e4, 87 s for 420 cells); above REFUSE it grinds for many minutes and
#: fails (20 - 1e-12 mm: ratio 3e13, 754 s, then max_steps), so it is refused.
LAYER_RATIO_WARN, LAYER_RATIO_REFUSE = 1e2, 1e6
#: surface_thickness / (r_outer - r_inner): 1e-9 mm of 20 (5e-11) ground 421 s and failed,
#: 1e-3 mm (5e-5) ran and conserved, so below REFUSE it is refused, below WARN warned.
THIN_SURFACE_WARN, THIN_SURFACE_REFUSE = 1e-4, 1e-6


def layer_warnings(scene) -> list[str]:
    """Refuse layers so uneven that the run cannot finish; describe the merely slow ones.

    Returns
    -------
    list of str
        Warnings (the run is slow and stiff but possible); empty for ordinary drums.

    Raises
    ------
    ValueError
        Naming ``surface_thickness``, the layer ratio of Eq. (5) and the velocity it implies.
    """
    g = scene.geometry
    ratio = abs(scene.velocity.inner_ratio)
    gap = g.r_outer - g.r_inner
    fastest = sum(abs(a) for a in scene.flow.A) + sum(abs(b) for b in scene.flow.B)
    why = (f"surface_thickness = {g.surface_thickness!r} mm of the {gap:g} mm gap leaves "
           f"{g.r_boundary - g.r_inner:.3g} mm to the inner layer, so by Eq. (5) its return "
           f"velocity is (r_s^2 - r_b^2)/(r_b^2 - r_i^2) = {ratio:.3g} times the surface one, "
           f"up to {ratio * fastest:.3g} mm/h")
    thin = (f"surface_thickness = {g.surface_thickness!r} mm is {g.surface_thickness / gap:.2g} "
            f"of the {gap:g} mm gap: its cells are {g.surface_thickness:.3g} mm thick or less, "
            "the stiffest layer of the run")
    if ratio > LAYER_RATIO_REFUSE:
        raise ValueError(f"{why}: the run cannot finish; need a ratio <= "
                         f"{LAYER_RATIO_REFUSE:g} (a thicker inner layer)")
    if g.surface_thickness / gap < THIN_SURFACE_REFUSE:
        raise ValueError(f"{thin}; the run cannot finish: need surface_thickness >= "
                         f"{THIN_SURFACE_REFUSE * gap:g} mm")
    notes = []
    if ratio > LAYER_RATIO_WARN:
        notes.append(f"{why}: expect a slow, stiff run")
    if g.surface_thickness / gap < THIN_SURFACE_WARN:
        notes.append(f"{thin}: expect a slow, stiff run")
    return notes


def check_steps(scene, grid, integrator) -> list[str]:
    """Refuse up front a run whose integrator cannot finish it within its step budget, and
    describe one that will likely run out.

    The fastest surface speed of Eq. (3) on a fine lattice, the run's duration and the
    axial cell length go to ``integrator.min_steps`` (a lower bound: the fewest steps per
    cell crossing measured; 0 for a method that knows none); a bound above
    ``integrator.max_steps`` is refused instead of grinding through the budget first
    (``flow.A[0] = 1e8`` ran 70 s, then ran out of steps). A bound
    within ``STEP_RATE_SPREAD`` of the budget (the most steps per crossing measured
    reach it) is returned as a note: :func:`mol_drum.solve` warns with it and names it as
    the likely cause if the integrator then runs out of steps.

    Returns
    -------
    list of str
        The note for a run that will likely run out of steps (empty otherwise).

    Raises
    ------
    ValueError
        Naming flow.A/flow.B, the speed, the bound and the integrators that can do it.
    """
    budget = getattr(integrator, "max_steps", None)
    if budget is None:
        return []
    g = scene.geometry
    x = np.linspace(0.0, g.length, 513)        # a lower speed only lowers the bound
    speed = float(np.max(np.abs(surface_velocity(x, scene.flow, g.length))))
    dx = g.length / grid.nx
    need = integrator.min_steps(speed, scene.duration, dx)
    crossings = speed * scene.duration / dx
    what = (f"flow.A/flow.B give a surface speed of up to {speed:.3g} mm/h: a "
            f"{scene.duration:g} h run on cells of {dx:.3g} mm crosses a cell "
            f"{crossings:.3g} times, and {getattr(integrator, 'name', integrator)} (GMRES)")
    advice = ("use integrator='cvode-band' (CLI --integrator cvode-band), whose exact "
              "Jacobian is not limited by the crossing time, a larger Krylov space "
              "(krylov_dim=50), a slower flow, or a coarser grid")
    if need > budget:
        raise ValueError(f"{what} needs at least {need:.3g} steps, more than max_steps = "
                         f"{budget}; {advice}")
    if need * STEP_RATE_SPREAD > budget:
        return [f"{what} takes {need:.3g} to {need * STEP_RATE_SPREAD:.3g} steps by the "
                f"rates measured, against max_steps = {budget}: it will likely run out; "
                f"{advice}"]
    return []
