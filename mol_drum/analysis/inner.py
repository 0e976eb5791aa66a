"""The inner layer seen from the surface: the blurred counter-trajectories of Fig. 1b (Fig. 2c).

Tracer of the pulses standing in the inner layer wells up into the surface layer and shows in
the diagram as faint, blurred trajectories moving towards the centre, against the surface
flow; the paper tracked them to measure the inner velocity v_x^i non-invasively, and they end
where the cross-section shows the inner pulses. :func:`track_inner` finds them as the paper's
figure shows them, from the end of the record backwards:

* candidates are the peaks of the last rows (averaged over ``end_rows``) that are not a
  surface pulse: farther than ``clear_mm`` from every surface track's last position and from
  the walls;
* each is followed back in time as a maximum of the profile's negative curvature (a faint
  bump on the flank of a bright pulse keeps one) until it fades into the noise or meets a
  surface pulse;
* its velocity samples are straight-line slopes over blocks of ``window_rows`` rows
  (:func:`~mol_drum.analysis.surface_flow.velocity_samples`), the inner velocity v_x^i at the
  block's mean position: a trace is the tracer that has just welled up, displaced from its
  inner pulse by a nearly constant offset, so its speed is the pulse's.

:func:`thickness_from_velocities` turns the samples into a thickness through Eq. (5):
v_x^i = -rho v_x^s with rho = (r_s^2 - r_b^2)/(r_b^2 - r_i^2), rho by least squares against
the fitted surface flow, so r_b = sqrt((r_s^2 + rho r_i^2) / (1 + rho)).

**Which trajectories are real** (``InnerTracks.real``): the follower stops at
``min_snr`` noise sd, so noise bumps near the end give short fragments that hover at that
level (on one camera record, 5 of 7 "trajectories" were such, and the samples of one scattered from
-8 to +15 mm/h). A trajectory counts when it is *long*, at least ``min_samples`` (2) velocity
samples, i.e. two blocks of ``window_rows`` rows (25 min at 30 s a row), and has
*contrast*: the median of its curvature over the rows it is followed is at least
``min_contrast`` (6) noise sd, 1.5 times the follower's default stopping level (in a
synthetic 4 h record with that camera's noise the two real traces sat at 7.2 and 7.3,
a fragment at 5.4). The ratio is fitted to the real
trajectories' samples; on fewer than two of them it is reported as unreliable (no error bar:
one trajectory cannot show the scatter between them), and a sample where Eq. (3)
extrapolates (``VelocityFit.gaps``) is named in a
warning, since it is compared with a v_x^s no sample measured.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._checks import require_number
from .diagram import Diagram
from .pulses import PulseTracks
from .surface_flow import VelocityFit, eq3_basis, velocity_samples

__all__ = ["InnerTracks", "VelocityThickness", "track_inner", "thickness_from_velocities"]


@dataclass
class InnerTracks:
    """The blurred inner trajectories and the v_x^i samples they give.

    Attributes
    ----------
    tracks : PulseTracks or None
        Forward in time; NaN before a trace is seen.
    x, v : ndarray
        Velocity samples: positions (mm) and v_x^i (mm/h).
    reason : str
        Why no trajectory could be followed ("" when some were).
    trace : ndarray of int, optional
        For each sample, the trajectory (column of ``tracks``) it comes from (without it no
        trajectory counts as real: ``real()`` counts each one's samples).
    """

    tracks: PulseTracks | None
    x: np.ndarray
    v: np.ndarray
    reason: str = ""
    trace: np.ndarray | None = None

    def real(self, min_samples: int = 2, min_contrast: float = 6.0) -> np.ndarray:
        """Bool per trajectory: long (at least ``min_samples`` velocity samples) and with
        contrast (median curvature over its rows at least ``min_contrast`` noise sd); see
        the module docstring."""
        min_samples = require_number("min_samples", min_samples, 1, integer=True)
        min_contrast = require_number("min_contrast", min_contrast, 0.0)
        if self.tracks is None:
            return np.zeros(0, bool)
        trace = self.trace if self.trace is not None else np.full(self.v.size, -1)
        n = np.bincount(trace[trace >= 0], minlength=self.n_traces)
        h = self.tracks.amplitude
        with np.errstate(all="ignore"):
            contrast = np.array([np.median(h[np.isfinite(h[:, p]), p]) / self.tracks.noise
                                 if np.isfinite(h[:, p]).any() else 0.0
                                 for p in range(self.n_traces)])
        return (n >= min_samples) & ~(contrast < min_contrast)

    @property
    def n_traces(self) -> int:
        return 0 if self.tracks is None else self.tracks.n_pulses

    def summary(self) -> str:
        if self.tracks is None or self.v.size == 0:
            return f"inner trajectories: none followed: {self.reason}"
        ends = ", ".join(f"{c:.1f}" for c in self.end_positions)
        return (f"inner trajectories: {self.n_traces} followed back from {ends} mm, "
                f"{self.v.size} v_x^i samples ({np.min(self.v):+.2f}..{np.max(self.v):+.2f}"
                " mm/h)")

    @property
    def end_positions(self) -> np.ndarray:
        """Last tracked position of each trace (mm): where the cross-section's inner pulses
        show at the surface."""
        if self.tracks is None:
            return np.empty(0)
        c = self.tracks.centre
        return np.array([c[np.flatnonzero(np.isfinite(c[:, p]))[-1], p]
                         for p in range(c.shape[1])])


@dataclass
class VelocityThickness:
    """The thickness from Eq. (5): rho = -v_x^i / v_x^s and r_b from it.

    Attributes
    ----------
    rho, rho_stderr : float
    thickness, stderr : float
        r_s - r_b (mm) and its standard error (propagated from rho); the stderr is NaN when
        the estimate is not ``reliable``.
    r_b : float
    n_samples : int
    warnings : list of str
    n_traces, n_real : int
        Trajectories followed, and those that are real (``InnerTracks.real``).
    reliable : bool
        False when it rests on fewer than two real trajectories: quote no error bar.
    """

    rho: float
    rho_stderr: float
    thickness: float
    stderr: float
    r_b: float
    n_samples: int
    warnings: list = field(default_factory=list)
    n_traces: int = 0
    n_real: int = 0
    reliable: bool = True

    def summary(self) -> str:
        if not self.reliable:
            return (f"thickness from the velocity ratio (Eq. 5): unreliable, it rests on "
                    f"{self.n_real} real trajectory(ies) of {self.n_traces} (need 2); "
                    f"{self.thickness:.2f} mm, not to be quoted")
        return (f"thickness from the velocity ratio (Eq. 5) {self.thickness:.2f} ± "
                f"{self.stderr:.2f} mm (rho = -v_x^i/v_x^s = {self.rho:.3f} ± "
                f"{self.rho_stderr:.3f}, {self.n_samples} samples from {self.n_real} "
                "trajectories)")


def track_inner(diagram: Diagram, surface: PulseTracks, *, end_rows: int = 10,
                clear_mm: float = 12.0, smooth_mm: float = 3.0, smooth_rows: float = 2.0,
                min_snr: float = 4.0, window_rows: int = 25,
                prominence: float = 0.1) -> InnerTracks:
    """Follow the blurred inner trajectories of ``diagram`` back from its last rows.

    A trace is a faint, wide bump, often on the flank of a brighter surface pulse, so it is
    followed as a maximum of the profile's negative curvature -d^2 I/dx^2 (the values smoothed
    by Gaussians of ``smooth_mm`` along x and ``smooth_rows`` along t), which a linear
    background does not move: from the end, row by row backwards, the nearest maximum within
    one pixel plus 3 mm of the previous position (parabolic sub-pixel refinement). A trace
    ends (going back) when its curvature falls below ``min_snr`` times the curvature's noise,
    or when it comes within ``clear_mm`` of a surface pulse.

    Parameters
    ----------
    diagram : Diagram
        Tracer bright.
    surface : PulseTracks
        The surface pulses' tracks of the same diagram.
    end_rows : int
        Rows averaged at the end to find the candidates.
    clear_mm : float
        Candidates and traces stay at least this far from every surface pulse (its last
        position for a lost one) and from the walls (mm).
    smooth_mm, smooth_rows : float
        The smoothing (mm, rows).
    min_snr : float
    window_rows : int
        Rows per velocity sample.
    prominence : float
        A candidate's curvature is at least this fraction of the largest at the end.

    Returns
    -------
    InnerTracks
        With ``reason`` saying why when no trajectory can be followed.
    """
    if not isinstance(diagram, Diagram) or not isinstance(surface, PulseTracks):
        raise ValueError("track_inner needs a Diagram and its surface PulseTracks")
    if surface.t.shape != diagram.t.shape or not np.allclose(surface.t, diagram.t):
        raise ValueError("surface must be the PulseTracks of this diagram (the same rows)")
    end_rows = require_number("end_rows", end_rows, 1, integer=True)
    clear_mm = require_number("clear_mm", clear_mm, 0.0, unit="mm")
    smooth_mm = require_number("smooth_mm", smooth_mm, 0.0, lo_open=True, unit="mm")
    smooth_rows = require_number("smooth_rows", smooth_rows, 0.0)
    min_snr = require_number("min_snr", min_snr, 0.0)
    from scipy.ndimage import gaussian_filter
    from scipy.signal import find_peaks

    n_t, n_x = diagram.shape
    if n_t < 2 * window_rows:
        return InnerTracks(None, np.empty(0), np.empty(0),
                           f"the record has {n_t} rows, fewer than two velocity samples "
                           f"({2 * window_rows} rows)")
    x, edges = diagram.x, diagram.x_edges
    dx = diagram.length / n_x
    sx = smooth_mm / dx
    values = diagram.values
    if diagram.mask is not None:
        values = np.where(diagram.mask, np.nanmean(values[~diagram.mask]), values)
    curv = -gaussian_filter(values, (smooth_rows, sx), order=(0, 2), mode="nearest") / dx**2
    probe = np.random.default_rng(0).standard_normal((max(64, 8 * int(smooth_rows + 1)),
                                                      max(64, int(12 * sx))))
    gain = float(np.std(gaussian_filter(probe, (smooth_rows, sx), order=(0, 2))[8:-8, 8:-8]))
    noise = diagram.noise_sigma() * gain / dx**2
    surf = _surface_positions(surface, n_t)
    end = curv[-end_rows:].mean(axis=0)
    peaks, _ = find_peaks(end, height=max(prominence * end.max(initial=0),
                                          min_snr * noise / np.sqrt(end_rows)))
    cand = [k for k in peaks if min(x[k] - edges[0], edges[-1] - x[k]) > clear_mm
            and _clear(x[k], surf[-1], clear_mm)]
    if not cand:
        return InnerTracks(None, np.empty(0), np.empty(0),
                           f"no faint peak apart from the surface pulses in the last {end_rows}"
                           " rows: a high D washes the welled-up tracer out, or the record is "
                           "too short for it to reach the surface")
    centre, height, lost, why = _follow(curv, x, dx, diagram.t, cand, surf, min_snr * noise,
                                        clear_mm)
    seen = np.isfinite(centre).any(axis=0)          # a candidate that faded at once is none
    centre, height, lost = centre[:, seen], height[:, seen], lost[seen]
    why = [w for w, k in zip(why, seen) if k]
    if not seen.any():
        return InnerTracks(None, np.empty(0), np.empty(0),
                           "the faint peaks at the end are below the noise (too faint or too "
                           "blurred to follow: a high D, strong noise)")
    tracks = PulseTracks(t=diagram.t.copy(), centre=centre, variance=np.full_like(centre, np.nan),
                         amplitude=height, background=np.zeros_like(centre), lost_at=lost,
                         reason=tuple(why), x_left=float(edges[0]), length=diagram.length,
                         noise=float(noise))
    xs, vs, which = _samples(tracks, window_rows)
    if vs.size == 0:
        return InnerTracks(tracks, xs, vs, "the faint peaks at the end fade within "
                           f"{window_rows} rows going back (too faint or too blurred to "
                           "follow: a high D, strong noise)", trace=which)
    return InnerTracks(tracks, xs, vs, trace=which)


def _follow(curv, x, dx, t, cand, surf, floor, clear_mm):
    """Follow each candidate column of ``cand`` back from the last row of ``curv`` (the
    smoothed negative curvature, (n_t, n_x), on columns ``x`` of width ``dx``, mm) as the
    nearest curvature maximum within one pixel plus 3 mm, refined to sub-pixel by a
    parabola, until it falls below ``floor`` or comes within ``clear_mm`` of a surface
    pulse (``surf``, (n_t, n_p) positions, mm; rows at times ``t``, h).

    Returns
    -------
    centre, height : ndarray (n_t, len(cand))
        Positions (mm) and curvatures, NaN where the trace is not seen.
    lost : ndarray
        The time (h) each trace was lost at going back, NaN when followed to row 0.
    why : list of str
        "faded", "met a surface pulse" or "" for each.
    """
    n_t, n_x = curv.shape
    reach = int(np.ceil(3.0 / dx)) + 1
    centre = np.full((n_t, len(cand)), np.nan)
    height = np.full((n_t, len(cand)), np.nan)
    lost = np.full(len(cand), np.nan)
    why = [""] * len(cand)
    for p, k in enumerate(cand):
        pos = float(x[k])
        for i in range(n_t - 1, -1, -1):
            j = int(np.clip(np.searchsorted(x, pos), 0, n_x - 1))
            lo, hi = max(j - reach, 1), min(j + reach, n_x - 2)
            m = lo + int(np.argmax(curv[i, lo:hi + 1]))
            c = curv[i, m]
            if m in (lo, hi) or c < floor:
                why[p] = "faded"
                break
            a, b = curv[i, m - 1], curv[i, m + 1]
            pos = float(x[m] + 0.5 * dx * (a - b) / (a - 2 * c + b))
            if not _clear(pos, surf[i], clear_mm):
                why[p] = "met a surface pulse"
                break
            centre[i, p], height[i, p] = pos, c
        lost[p] = t[i] if why[p] else np.nan
    return centre, height, lost, why


def _surface_positions(surface, n_t):
    """(n_t, n_p) surface pulse positions, a lost pulse held at its last position."""
    c = surface.centre[:n_t].copy()
    for p in range(c.shape[1]):
        ok = np.flatnonzero(np.isfinite(c[:, p]))
        if ok.size:
            c[ok[-1] + 1:, p] = c[ok[-1], p]
    return c


def _clear(pos, surface_row, clear_mm):
    s = surface_row[np.isfinite(surface_row)]
    return s.size == 0 or np.min(np.abs(s - pos)) > clear_mm


def _samples(tracks, window_rows):
    """velocity_samples over blocks aligned at the end of the record (where traces are):
    (x, v, the trajectory of each sample)."""
    off = tracks.t.size % window_rows
    xs, vs, which = [], [], []
    for p in range(tracks.n_pulses):
        one = slice(p, p + 1)
        cut = PulseTracks(t=tracks.t[off:], centre=tracks.centre[off:, one],
                          variance=tracks.variance[off:, one],
                          amplitude=tracks.amplitude[off:, one],
                          background=tracks.background[off:, one],
                          lost_at=tracks.lost_at[one], reason=tracks.reason[one],
                          x_left=tracks.x_left, length=tracks.length, noise=tracks.noise)
        x, v = velocity_samples(cut, window_rows)
        xs.append(x)
        vs.append(v)
        which.append(np.full(x.size, p))
    return np.concatenate(xs), np.concatenate(vs), np.concatenate(which).astype(int)


def thickness_from_velocities(inner: InnerTracks, surface: VelocityFit, *,
                              r_inner: float = 20.0, r_outer: float = 40.0,
                              min_speed: float = 1.0, min_samples: int = 2,
                              min_contrast: float = 6.0) -> VelocityThickness:
    """The surface-layer thickness from the inner velocity samples and Eq. (5).

    rho is fitted to the samples of the real trajectories (``InnerTracks.real``; all
    samples when none is real); on fewer than two real ones the result is not ``reliable``
    and has no standard error (see the module docstring).

    Parameters
    ----------
    inner : InnerTracks
    surface : VelocityFit
        The Eq. (3) fit of the surface pulses: v_x^s at the samples' positions.
    r_inner, r_outer : float
        r_i and r_s (mm).
    min_speed : float
        Samples where |v_x^s| < min_speed (mm/h) are left out (the ratio is undefined at the
        centre).
    min_samples, min_contrast : float
        What makes a trajectory real: at least ``min_samples`` velocity samples (>= 1) and
        a median curvature of at least ``min_contrast`` noise sd (>= 0).

    Returns
    -------
    VelocityThickness

    Raises
    ------
    ValueError
        No usable sample (the message says why).
    """
    r_i = require_number("r_inner", r_inner, 0.0, lo_open=True, unit="mm")
    r_s = require_number("r_outer", r_outer, r_i, lo_open=True, unit="mm")
    if inner.v.size == 0:
        raise ValueError(f"no inner velocity samples: {inner.reason}")
    real = inner.real(min_samples, min_contrast)
    trace = inner.trace if inner.trace is not None else np.full(inner.v.size, -1)
    keep = np.isin(trace, np.flatnonzero(real)) if real.any() else np.ones(trace.size, bool)
    vs = eq3_basis(inner.x, surface.length, surface.A.size, surface.B.size,
                   inner.tracks.x_left) @ np.r_[surface.A, surface.B]
    use = keep & (np.abs(vs) >= min_speed)
    if use.sum() < 2:
        raise ValueError(f"only {int(use.sum())} inner sample(s) where |v_x^s| >= {min_speed}"
                         " mm/h: the ratio needs at least 2")
    a, b = vs[use], inner.v[use]
    rho = float(-(a @ b) / (a @ a))
    res = b + rho * a
    rho_se = float(np.sqrt(res @ res / (a.size - 1) / (a @ a)))
    if not rho > 0:
        raise ValueError(f"the inner samples move with the surface flow (rho = {rho:.3g}): "
                         "they are not inner trajectories")
    r_b = float(np.sqrt((r_s**2 + rho * r_i**2) / (1 + rho)))
    dr = abs((r_i**2 - r_s**2) / (1 + rho) ** 2 / (2 * r_b)) * rho_se
    n_real, reliable = int(real.sum()), int(real.sum()) >= 2
    notes = []
    if not reliable:
        notes.append(f"the velocity-ratio thickness rests on {n_real} real inner trajectory"
                     f"(ies) of {inner.n_traces} (real: at least {min_samples} velocity "
                     f"samples and a median contrast of {min_contrast:g} noise sd): it is "
                     "unreliable and has no error bar")
    gap = np.zeros(use.sum(), bool)
    for x0, x1, _ in surface.gaps:
        gap |= (inner.x[use] > x0) & (inner.x[use] < x1)
    if gap.any():
        notes.append(f"{int(gap.sum())} of the {int(use.sum())} inner samples lie where Eq. "
                     "(3) extrapolates (no surface sample there): their v_x^s is not measured")
    return VelocityThickness(rho=rho, rho_stderr=rho_se if reliable else float("nan"),
                             thickness=r_s - r_b, stderr=dr if reliable else float("nan"),
                             r_b=r_b, n_samples=int(a.size), warnings=notes,
                             n_traces=inner.n_traces, n_real=n_real, reliable=reliable)
