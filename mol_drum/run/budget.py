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

The estimate rounds up (800 bytes per unknown, a 150 MiB interpreter with numpy, scipy and
scikit-sundae, a band or sparse LU by its full band) so that a refused run would really
not have fitted; it is a guard against the absurd, not a prediction to the megabyte.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["MemoryEstimate", "estimate_memory", "check_memory", "available_memory",
           "BYTES_PER_UNKNOWN", "BASE_BYTES"]

#: Solver work per unknown (state, CVODE's BDF and GMRES vectors, operator, assembly).
BYTES_PER_UNKNOWN = 800
#: The interpreter with numpy, scipy, scikit-sundae and matplotlib loaded.
BASE_BYTES = 150 * 2**20


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a run needs, by part; ``parts`` maps a description to (bytes, the parameter
    that sets it)."""

    parts: dict

    @property
    def total(self) -> int:
        return BASE_BYTES + sum(b for b, _ in self.parts.values())

    @property
    def largest(self) -> tuple[str, int, str]:
        """(part, bytes, parameter) of the largest part."""
        name = max(self.parts, key=lambda k: self.parts[k][0])
        return name, *self.parts[name]

    def __str__(self):
        return f"about {format_bytes(self.total)}"


def estimate_memory(scene, grid, *, half: bool = False, integrator=None) -> MemoryEstimate:
    """Estimate the memory of solving ``scene`` on ``grid``, from counts only.

    Parameters
    ----------
    scene : Scene
    grid : Grid
    half : bool
        The half drum is solved (mirror-symmetric scene): half the unknowns.
    integrator : Integrator, optional
        Its linear algebra sets the extra memory: CVODE band (2 ml + mu + 1 diagonals, kept
        twice), a sparse LU (cvode-sparse, scipy-bdf: filled within the band), GMRES (the
        radial preconditioner). Default: the default cvode (GMRES, radial).

    Returns
    -------
    MemoryEstimate
    """
    linsolver = "gmres" if integrator is None else getattr(integrator, "linsolver", None)
    if getattr(integrator, "name", "") == "scipy-bdf":
        linsolver = "lu"
    preconditioned = integrator is None or getattr(integrator, "preconditioner", None)
    n_r, nx = grid.n_r, grid.nx
    n = (nx // 2 if half else nx) * n_r
    parts = {"unknowns": (BYTES_PER_UNKNOWN * n,
                          f"grid = {nx} x ({grid.n_inner} + {grid.n_surface}) cells "
                          f"({n:,} unknowns)")}
    if linsolver == "band":
        parts["band Jacobian"] = (2 * 8 * (3 * n_r + 1) * n,
                                  f"integrator cvode-band (bandwidth {n_r} over {n:,} "
                                  "unknowns)")
    elif linsolver in ("sparse", "lu"):
        parts["sparse LU"] = (2 * 12 * n_r * n, f"a sparse direct solver (fill within the "
                                                f"band {n_r} over {n:,} unknowns)")
    if preconditioned and linsolver == "gmres":
        parts["preconditioner"] = (5 * 8 * n, f"the radial preconditioner ({n:,} unknowns)")
    observe, T = scene.observe, scene.duration
    rows = 0
    if observe.diagram_every is not None:
        rows = math.floor(T / observe.diagram_every * (1 + 1e-12)) + 1
        # The row buffer, the sample times and the mass record, 8 bytes each.
        parts["diagram rows"] = (8 * rows * (nx + 3),
                                 f"observe.diagram_every = {observe.diagram_every:g} h over "
                                 f"duration = {T:g} h ({rows:,} rows of {nx} values)")
    snaps = 1 if observe.snapshots is None else len(observe.snapshots)
    if snaps:
        parts["snapshots"] = (8 * snaps * (n_r * nx + 2),
                              f"observe.snapshots ({snaps:,} times x {n_r * nx:,} values)")
    return MemoryEstimate(parts)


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


def check_memory(estimate: MemoryEstimate, memory_limit=None) -> None:
    """Refuse a run whose estimate exceeds ``memory_limit`` (bytes; default: the memory
    available now, :func:`available_memory`; ``math.inf`` disables the check).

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
                         f"this run needs {estimate}")
    source = "the memory available now (MemAvailable)" if memory_limit is None \
        else "memory_limit"
    raise ValueError(
        f"this run needs {estimate} but {source} is {format_bytes(limit)}; the largest part "
        f"is the {part}, {format_bytes(size)}, set by {parameter}: reduce it, or pass a "
        "larger memory_limit (CLI --memory-limit) if you know better")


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
