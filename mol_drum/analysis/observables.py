"""The paper's observables, read from a :class:`~mol_drum.run.result.Result`.

Each function reads one thing the paper looks at, so that sweeps, fits and reports compute
it the same way (lengths mm, times h, phi dimensionless):

* :func:`inner_depth_average` -- phi averaged over the depth of the inner layer, the
  cross-section of Fig. 1c / 4b seen through the bulk;
* :func:`pulse_positions` and :func:`mean_spacing` -- the pulses of a profile and their
  mean interval ("the intervals between the pulses remain nearly equal but narrower than
  the initial configuration", Fig. 1c); :func:`inner_spacing_ratio` compares the end of the
  run with the initial pulses (Fig. 1a);
* :func:`surface_contrast` and :func:`washout_half_time` -- how fast the pulse tracks of the
  spatio-temporal diagram (Figs. 1b / 4a) fade;
* :func:`uniform_time` -- when the wall concentration becomes uniform to a relative ``tol``
  for the rest of the run;
* :func:`upwelling_share` -- the part of the tracer seen at the wall above the zone where the
  inner layer wells up into the surface layer (v_r^i(x, r_b) > 0, Fig. 3a, Eq. 6): the
  "blurred trajectories exuding from the subsurface" of Fig. 1b.

:data:`OBSERVABLES` is the registry of the scalar read-outs a sweep records for every point
(:func:`summaries`, the table of :func:`mol_drum.batch.sweep`). To add one, write a function
``Result -> float`` here and decorate it::

    @observable("my_ratio", "what it means (Fig. n)", unit="mm", needs="diagram")
    def my_ratio(result): ...

``needs`` ("diagram" or "snapshots") makes it nan for a run that kept no such record;
``cost=True`` marks bookkeeping (wall time, steps, drift) that a sweep's figure leaves out
by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np
from scipy.signal import find_peaks

from .._checks import require_number
from ..model.params import Pulses

if TYPE_CHECKING:
    from ..run.result import Result

__all__ = ["inner_depth_average", "pulse_positions", "mean_spacing", "inner_spacing_ratio",
           "surface_contrast", "washout_half_time", "uniform_time", "upwelling_share", "Observable",
           "OBSERVABLES", "observable", "summaries"]


@dataclass(frozen=True)
class Observable:
    """A scalar read-out of a Result: ``fn(result) -> float``, what it means, its unit.

    Attributes
    ----------
    fn : callable
    doc : str
        One line: the meaning and the paper's figure.
    unit : str
        "" for dimensionless, else e.g. "h", "s", "mm".
    needs : str
        "diagram", "snapshots" or "" (nothing beyond the Result).
    cost : bool
        Bookkeeping of the solve rather than physics (off in a sweep's default figure).
    """

    fn: Callable
    doc: str
    unit: str = ""
    needs: str = ""
    cost: bool = False

    @property
    def label(self) -> str:
        """``name (unit)`` style axis label suffix: " (h)", or "" when dimensionless."""
        return f" ({self.unit})" if self.unit else ""


#: name -> :class:`Observable`, in the column order of a sweep's table.
OBSERVABLES: dict[str, Observable] = {}


def observable(name: str, doc: str, *, unit: str = "", needs: str = "", cost: bool = False):
    """Register the decorated ``fn(result) -> float`` in :data:`OBSERVABLES` as ``name``."""
    if needs not in ("", "diagram", "snapshots"):
        raise ValueError(f"needs must be '', 'diagram' or 'snapshots', got {needs!r}")

    def register(fn):
        OBSERVABLES[name] = Observable(fn, doc, unit, needs, cost)
        return fn
    return register


def summaries(result: Result, names=None) -> dict:
    """The :data:`OBSERVABLES` (or those ``names``) of one run, ``{name: float}``.

    An observable whose record the run did not keep (``needs``) is nan.
    """
    names = list(OBSERVABLES) if names is None else list(names)
    unknown = [n for n in names if n not in OBSERVABLES]
    if unknown:
        raise ValueError(f"unknown observable(s) {unknown}; have {list(OBSERVABLES)}")
    kept = {"": True, "diagram": bool(result.diagram.size), "snapshots": bool(result.snapshots)}
    return {n: float(OBSERVABLES[n].fn(result)) if kept[OBSERVABLES[n].needs] else float("nan")
            for n in names}


def _snapshot(result: Result, time: float | None) -> tuple[float, np.ndarray]:
    if not result.snapshots:
        raise ValueError("this run kept no snapshot (Observe(snapshots=())); the inner "
                         "layer is only seen in snapshots")
    times = np.array(sorted(result.snapshots))
    t = times[-1] if time is None else float(time)
    k = int(np.argmin(np.abs(times - t)))
    if not np.isclose(times[k], t, rtol=0, atol=1e-9):
        raise ValueError(f"time = {time!r} h is not a kept snapshot; kept: {times.tolist()}")
    return float(times[k]), result.snapshots[times[k]]


def inner_depth_average(result: Result, time: float | None = None) -> np.ndarray:
    """phi_i(x, t): phi averaged over the inner layer r_i < r < r_b (Fig. 1c).

    The average is weighted by the annular cell areas pi (r_{j+1}^2 - r_j^2), i.e. it is the
    tracer fraction of the whole inner-layer cross-section at each x.

    Parameters
    ----------
    result : Result
    time : float, optional
        A snapshot time (h); default the last snapshot (5 h in the paper scene).

    Returns
    -------
    ndarray, shape (n_x,)
        At the axial cell centres ``result.x`` (mm).
    """
    _, field = _snapshot(result, time)
    w = np.diff(result.r_faces[: result.grid.n_inner + 1] ** 2)
    return w @ field[: result.grid.n_inner] / w.sum()


def pulse_positions(x, profile, prominence: float = 0.05, walls: bool = True) -> np.ndarray:
    """Centres (mm) of the pulses of a sampled profile.

    A pulse is a local maximum whose prominence (its height above the higher of the two
    saddles that separate it from taller peaks) is at least ``prominence`` times the
    profile's range, so a low pulse beside tall ones still counts (the thin pulses near the
    centre of a thick-layer drum, Fig. 1c). Its centre is the centroid of the excess over
    half its prominence, on the run of samples around the peak above that level: a pulse
    symmetric about c on the samples gives c exactly. A flat profile has no pulses.

    Parameters
    ----------
    x : array_like, shape (n,)
        Sample positions (mm), increasing.
    profile : array_like, shape (n,)
    prominence : float
        Smallest prominence of a pulse as a fraction of the profile's range,
        0 < prominence < 1 (default 0.05).
    walls : bool
        Whether a maximum at either end counts as a pulse (default True: a pulse touching
        an end wall of the drum). A photograph's row ends are not walls: pass False.

    Returns
    -------
    ndarray
        Pulse centres (mm), increasing.
    """
    x = np.asarray(x, dtype=float)
    p = np.asarray(profile, dtype=float)
    if x.ndim != 1 or p.shape != x.shape:
        raise ValueError(f"x and profile must be 1-d of one length, got shapes {x.shape} "
                         f"and {p.shape}")
    prominence = require_number("prominence", prominence, 0, 1, lo_open=True, hi_open=True)
    lo, hi = float(p.min()), float(p.max())
    if not hi > lo:
        return np.empty(0)
    # pad with the minimum so that a pulse touching an end wall is a peak too
    off = 1 if walls else 0
    padded = np.r_[lo, p, lo] if walls else p
    peaks, props = find_peaks(padded, prominence=prominence * (hi - lo))
    centres = []
    for k, prom in zip(peaks, props["prominences"]):
        level = padded[k] - 0.5 * prom
        a = k
        while a > 0 and padded[a - 1] > level:
            a -= 1
        b = k
        while b < padded.size - 1 and padded[b + 1] > level:
            b += 1
        excess = padded[a:b + 1] - level
        centres.append(float(np.dot(x[a - off:b + 1 - off], excess) / excess.sum()))
    return np.array(centres)


def mean_spacing(positions) -> float:
    """Mean interval (mm) between consecutive pulse centres; nan for fewer than two."""
    positions = np.sort(np.asarray(positions, dtype=float))
    if positions.size < 2:
        return float("nan")
    return float((positions[-1] - positions[0]) / (positions.size - 1))


@observable("inner_spacing_ratio", "mean interval of the inner-layer pulses at the end over "
            "the initial one (Fig. 1c; <1: the pulses drew together)", needs="snapshots")
def inner_spacing_ratio(result: Result, time: float | None = None,
                        prominence: float = 0.05) -> float:
    """Mean pulse interval of the inner layer at ``time`` over that of the initial pulses.

    The paper's Fig. 1c: after 5 h the pulses of the bulk "remain nearly equal but narrower
    than the initial configuration" -- a ratio below 1. Pulses are found in
    :func:`inner_depth_average` by :func:`pulse_positions`; the initial interval is that of
    the scene's :class:`~mol_drum.model.params.Pulses` (L/(count + 1) by default), or of the
    snapshot at t = 0 when the initial field is a callable.

    Returns
    -------
    float
        Dimensionless; nan when fewer than two pulses are found (e.g. all washed out) or
        their number differs from the initial one (pulses merged).
    """
    now = pulse_positions(result.x, inner_depth_average(result, time), prominence)
    if isinstance(result.scene.initial, Pulses):
        start = result.scene.initial.centres_mm(result.scene.geometry.length)
    else:
        start = pulse_positions(result.x, inner_depth_average(result, 0.0), prominence)
    if now.size != start.size or now.size < 2:
        return float("nan")
    return mean_spacing(now) / mean_spacing(start)


def surface_contrast(result: Result) -> np.ndarray:
    """Standard deviation over x of phi at the wall, at every diagram row (Figs. 1b / 4a).

    The contrast of the spatio-temporal diagram: high while the pulse tracks are sharp, zero
    once the surface is uniform. Cells are equal in x, so the plain standard deviation is the
    length-weighted one.

    Returns
    -------
    ndarray, shape (n_t,)
        At ``result.diagram_times`` (h); dimensionless.
    """
    if result.diagram.size == 0:
        raise ValueError("this run kept no diagram (Observe(diagram_every=None))")
    return result.diagram.std(axis=1)


@observable("surface_contrast_end", "std over x of phi at the wall in the last diagram row "
            "(Fig. 1b)", needs="diagram")
def surface_contrast_end(result: Result) -> float:
    """The last value of :func:`surface_contrast` (dimensionless)."""
    return float(surface_contrast(result)[-1])


@observable("surface_mixing", "1 - surface contrast at the end / at t = 0: 0 unmixed, "
            "1 uniform", needs="diagram")
def surface_mixing(result: Result) -> float:
    """1 - contrast at the end over contrast at t = 0; nan when the start is uniform."""
    c = surface_contrast(result)
    return float(1 - c[-1] / c[0]) if c[0] > 0 else float("nan")


@observable("washout_half_time_h", "when the surface contrast first falls to half its start; "
            "nan if not within the run", unit="h", needs="diagram")
def washout_half_time(result: Result) -> float:
    """First time (h) at which :func:`surface_contrast` falls to half its value at t = 0.

    Linear interpolation between the two diagram rows that straddle half the initial
    contrast; nan when it never does within the run (or the initial contrast is zero).
    """
    c = surface_contrast(result)
    half = 0.5 * c[0]
    below = np.flatnonzero(c <= half)
    if c[0] == 0 or below.size == 0:
        return float("nan")
    k = int(below[0])
    t = result.diagram_times
    return float(t[k] - (t[k] - t[k - 1]) * (half - c[k]) / (c[k - 1] - c[k]))


@observable("uniform_time", "when the wall becomes uniform to 10 % for the rest of the run: "
            "max |phi - mean| <= 0.1 mean (Fig. 1b); nan if not within the run", unit="h",
            needs="diagram")
def uniform_time(result: Result, tol: float = 0.1) -> float:
    """The first time (h) after which the wall concentration stays within ``tol`` of its mean.

    The relative deviation of a diagram row is dev(t) = max_x |phi - mean| / mean, the mean
    over x of phi at the wall (cells are equal in x, so the plain mean is the length-weighted
    one). The result is the time after which dev <= tol in every later row: the last
    crossing, not the first, since dev need not fall monotonically (tracer of the inner
    layer welling up at the centre raises it again, Fig. 1b).

    What it assumes:

    * **the sampled diagram**: phi in the outermost cell row at the diagram times
      (``Observe.diagram_every``) on the run's grid. A departure between two rows is not
      seen, and the max over x is over cells, so a peak narrower than a cell is smeared (a
      finer grid can move the time; check it as for any observable). The crossing is
      interpolated linearly in dev between the last row above ``tol`` and the next one: its
      resolution is the row interval.
    * **"stays" means within the run**: a rise after the last row is unseen. When the last
      row is not uniform the result is nan (not within the run), and so it is when the wall
      holds no tracer (mean 0). When every row is uniform it is the first row's time.

    Parameters
    ----------
    result : Result
        A run with a diagram.
    tol : float
        Relative tolerance, 0 < tol (default 0.1, i.e. 10 %).

    Returns
    -------
    float
        Time (h), or nan (see above).
    """
    tol = require_number("tol", tol, 0.0, lo_open=True)
    if result.diagram.size == 0:
        raise ValueError("this run kept no diagram (Observe(diagram_every=None))")
    rows = np.asarray(result.diagram, dtype=float)
    t = np.asarray(result.diagram_times, dtype=float)
    mean = rows.mean(axis=1)
    if not np.all(mean > 0):
        return float("nan")
    dev = np.max(np.abs(rows - mean[:, None]), axis=1) / mean
    above = np.flatnonzero(dev > tol)
    if above.size == 0:
        return float(t[0])
    k = int(above[-1])
    if k == t.size - 1:
        return float("nan")
    return float(t[k] + (t[k + 1] - t[k]) * (dev[k] - tol) / (dev[k] - dev[k + 1]))


@observable("upwelling_share", "share of the wall's tracer above the upwelling zone "
            "v_r^i(r_b) > 0 at the end (Figs. 1b, 3a)", needs="diagram")
def upwelling_share(result: Result, time: float | None = None) -> float:
    """Share of the tracer at the wall that lies above the inner layer's upwelling zone.

    The zone is where the inner layer flows up into the surface layer, v_r^i(x, r_b) > 0
    (Eq. 6, Fig. 3a: the centre of the drum for the default flow); tracer there is what the
    diagram shows as blurred trajectories welling up from the subsurface (Fig. 1b). The
    share is int_zone phi dx / int phi dx over the diagram row at ``time``.

    Parameters
    ----------
    time : float, optional
        A diagram time (h), default the last row.

    Returns
    -------
    float
        In [0, 1]; nan when the row holds no tracer.
    """
    if result.diagram.size == 0:
        raise ValueError("this run kept no diagram (Observe(diagram_every=None))")
    t = result.diagram_times
    k = t.size - 1 if time is None else int(np.argmin(np.abs(t - float(time))))
    if time is not None and not np.isclose(t[k], float(time), rtol=0, atol=1e-9):
        raise ValueError(f"time = {time!r} h is not a diagram time; rows run from {t[0]} to "
                         f"{t[-1]} h every {t[1] - t[0] if t.size > 1 else 0} h")
    row = result.diagram[k]
    total = row.sum()
    if total == 0:
        return float("nan")
    rb = result.scene.geometry.r_boundary
    up = result.scene.velocity.vr(np.full_like(result.x, rb), result.x) > 0
    return float(row[up].sum() / total)


def _stat(key: str):
    def read(result: Result) -> float:
        return float(result.stats.get(key, float("nan")))
    return read


observable("wall_s", "wall time of the solve", unit="s", cost=True)(_stat("wall_s"))
observable("cpu_s", "CPU time of the solve on its worker: its cost without the machine's "
           "load", unit="s", cost=True)(_stat("cpu_s"))
observable("tracer_drift", "max |M(t) - M(0)| / M(0), the conservation check",
           cost=True)(lambda result: result.mass_drift)
observable("steps", "integrator steps", cost=True)(_stat("steps"))
