"""The surface diffusivity from the growth of pulse variances, naive and strain-corrected.

A Gaussian pulse diffusing with D in a surface flow of local strain rate v' = dv_x^s/dx
(1/h) widens as

.. math:: \\frac{d s^2}{dt} = 2 D + 2 v'(c)\\, s^2

The paper's estimate is the naive one, D = (1/2) ds^2/dt, which reads a stretching flow
(v' > 0, the centre of the drum) as extra diffusion and a compressing one as less. The
strain-corrected estimate subtracts 2 v' s^2 with v' from Eq. (3) (a fitted
:class:`~mol_drum.analysis.surface_flow.VelocityFit` or any
:class:`~mol_drum.model.params.SurfaceFlow`). Neither sees the exchange with the inner layer
(tracer welling up keeps the centre pulse narrow), which is why a model fit is needed for D.

Each pulse gives one estimate; the overall value is the median over pulses, with the
standard error of a median, 1.2533 sd / sqrt(n) (so the pulse-to-pulse scatter counts).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .._checks import require_interval
from ..model.params import SurfaceFlow
from .diagram import Diagram
from .pulses import PulseTracks, track_pulses
from .surface_flow import VelocityFit, _check_rows, eq3_basis, fit_velocity

__all__ = ["DiffusivityEstimate", "PaperEstimates", "estimate_diffusivity", "paper_estimates",
           "DEFAULT_WINDOW_H"]

#: Rows used for the variance growth (h): 3 to 30 min, after the initial top-hats have
#: rounded off and before neighbouring pulses merge (the feasibility study).
DEFAULT_WINDOW_H = (3 / 60, 0.5)


@dataclass
class DiffusivityEstimate:
    """D from the variance growth (mm^2/h): per pulse and overall, naive and corrected.

    Attributes
    ----------
    naive, naive_stderr : float
        Median over pulses of (1/2) ds^2/dt, and its standard error.
    naive_per_pulse, naive_per_pulse_stderr : ndarray (n_p,)
        Per pulse (NaN when it is tracked in fewer than 3 rows of the window).
    corrected, corrected_stderr : float or None
        Strain-corrected (None without a flow).
    corrected_per_pulse, corrected_per_pulse_stderr : ndarray (n_p,) or None
    window_h : (float, float)
    """

    naive: float
    naive_stderr: float
    naive_per_pulse: np.ndarray
    naive_per_pulse_stderr: np.ndarray
    corrected: float | None
    corrected_stderr: float | None
    corrected_per_pulse: np.ndarray | None
    corrected_per_pulse_stderr: np.ndarray | None
    window_h: tuple

    @property
    def value(self) -> float:
        """The best estimate: the strain-corrected one when there is a flow, else naive."""
        return self.naive if self.corrected is None else self.corrected

    def summary(self) -> str:
        per = ", ".join(f"{d:.1f}" for d in self.naive_per_pulse)
        out = [f"D naive (paper's method) {self.naive:.2f} ± {self.naive_stderr:.2f} mm^2/h "
               f"(per pulse {per})"]
        if self.corrected is not None:
            per = ", ".join(f"{d:.1f}" for d in self.corrected_per_pulse)
            out.append(f"D strain-corrected {self.corrected:.2f} ± {self.corrected_stderr:.2f}"
                       f" mm^2/h (per pulse {per})")
        return "\n".join(out)


@dataclass
class PaperEstimates:
    """The paper's whole analysis: the surface tracks, Eq. (3), D, the inner layer and the
    thickness by each route available.

    Attributes
    ----------
    tracks : PulseTracks
    velocity : VelocityFit
        Eq. (3) from the surface pulses (``velocity.gaps``: where it extrapolates).
    diffusivity : DiffusivityEstimate
        D naive and strain-corrected.
    inner : InnerTracks or None
        The blurred inner trajectories and their v_x^i samples (None when not asked for).
    thickness_velocity : VelocityThickness or None
        The thickness from the velocity ratio, Eq. (5) (None when there are no samples;
        ``reliable`` False, and no error bar, when it rests on fewer than two real
        trajectories).
    cross_section : CrossSection or None
    thickness_section : ThicknessEstimate or None
        The thickness from the cross-section's mixed/unmixed boundary.
    inner_pulses : InnerPulses or None
        The pulses standing in the cross-section's inner layer.
    notes : list of str
        Why a route gave nothing.
    """

    tracks: PulseTracks
    velocity: VelocityFit
    diffusivity: DiffusivityEstimate
    inner: object = None
    thickness_velocity: object = None
    cross_section: object = None
    thickness_section: object = None
    inner_pulses: object = None
    notes: list = field(default_factory=list)

    @property
    def flow(self) -> SurfaceFlow:
        return self.velocity.flow

    def summary(self) -> str:
        """The routes side by side: flow, D, inner velocities, thickness."""
        out = [self.tracks.summary(), self.velocity.summary(), self.diffusivity.summary()]
        if self.inner is not None:
            out.append(self.inner.summary())
        out.append("thickness (mm)    value    stderr   route")
        if self.thickness_section is not None:
            t = self.thickness_section
            out.append(f"  cross-section   {t.thickness:7.2f}  {t.stderr:7.2f}   boundary "
                       f"near the centre ({t.stripes_x.size} stripes)"
                       + ("" if t.level else ", NOT level"))
        if self.thickness_velocity is not None:
            t = self.thickness_velocity
            if t.reliable:
                out.append(f"  velocity ratio  {t.thickness:7.2f}  {t.stderr:7.2f}   Eq. (5), "
                           f"rho {t.rho:.3f} from {t.n_samples} inner samples of {t.n_real} "
                           "trajectories")
            else:
                out.append(f"  velocity ratio  unreliable        Eq. (5) on {t.n_real} real "
                           f"trajectory(ies) of {t.n_traces} (need 2; it reads "
                           f"{t.thickness:.2f}, not to be quoted)")
            out += [f"    warning: {w}" for w in t.warnings]
        if self.inner_pulses is not None:
            out.append(self.inner_pulses.summary())
        out += [f"  note: {n}" for n in self.notes]
        return "\n".join(out)


def estimate_diffusivity(tracks: PulseTracks, flow=None, *, window_h=DEFAULT_WINDOW_H,
                         window_rows: int = 13) -> DiffusivityEstimate:
    """D from the pulse variances of ``tracks`` in the rows ``window_h`` (h).

    Parameters
    ----------
    tracks : PulseTracks
    flow : SurfaceFlow or VelocityFit, optional
        For the strain correction; v' at each pulse from Eq. (3).
    window_h : (float, float)
        Rows with t0 <= t <= t1 (h) are used.
    window_rows : int
        The corrected estimate takes ds^2/dt from straight lines over blocks of this many
        rows and averages (1/2)(ds^2/dt - 2 v' s^2) over the blocks.

    Returns
    -------
    DiffusivityEstimate
    """
    _check_rows(window_rows)
    t0, t1 = require_interval("window_h", window_h, unit="h")
    if isinstance(flow, VelocityFit):
        flow = flow.flow
    if flow is not None and not isinstance(flow, SurfaceFlow):
        raise ValueError(f"flow must be a SurfaceFlow or VelocityFit, got {type(flow).__name__}")
    rows = (tracks.t >= t0 - 1e-12) & (tracks.t <= t1 + 1e-12)
    n_p = tracks.n_pulses
    naive, naive_se = np.full(n_p, np.nan), np.full(n_p, np.nan)
    corr, corr_se = np.full(n_p, np.nan), np.full(n_p, np.nan)
    for p in range(n_p):
        ok = rows & np.isfinite(tracks.variance[:, p])
        t, var, c = tracks.t[ok], tracks.variance[ok, p], tracks.centre[ok, p]
        if t.size >= 3:
            naive[p], naive_se[p] = _half_slope(t, var)
        if flow is None:
            continue
        dv = _slope_of_flow(flow, c, tracks)
        per_block = []
        for s in range(0, t.size - window_rows + 1, window_rows):
            b = slice(s, s + window_rows)
            rate = np.polyfit(t[b] - t[b].mean(), var[b], 1)[0]
            per_block.append(0.5 * (rate - 2 * np.mean(dv[b]) * np.mean(var[b])))
        if per_block:
            corr[p] = np.mean(per_block)
            corr_se[p] = np.std(per_block, ddof=1) / np.sqrt(len(per_block)) \
                if len(per_block) > 1 else np.nan
    value, se = _median(naive)
    c_value, c_se = _median(corr) if flow is not None else (None, None)
    return DiffusivityEstimate(naive=value, naive_stderr=se, naive_per_pulse=naive,
                               naive_per_pulse_stderr=naive_se, corrected=c_value,
                               corrected_stderr=c_se,
                               corrected_per_pulse=corr if flow is not None else None,
                               corrected_per_pulse_stderr=corr_se if flow is not None else None,
                               window_h=(t0, t1))


def paper_estimates(diagram: Diagram, cross_section=None, *, n_A: int = 4, n_B: int = 4,
                    window_h=DEFAULT_WINDOW_H, window_rows: int = 13, inner: bool = True,
                    geometry=None, **track_options) -> PaperEstimates:
    """The paper's whole analysis of ``diagram`` (and of ``cross_section`` when given).

    :func:`track_pulses`, :func:`fit_velocity` and :func:`estimate_diffusivity` with the
    fitted flow; then (``inner=True``) the blurred inner trajectories
    (:func:`~mol_drum.analysis.inner.track_inner`) and the thickness from their velocity
    ratio (:func:`~mol_drum.analysis.inner.thickness_from_velocities`, Eq. 5); with a
    cross-section, the thickness from its boundary
    (:func:`~mol_drum.analysis.layers.estimate_thickness`) and its inner pulses. A route
    that gives nothing adds a note saying why instead of failing the analysis.

    ``window_rows`` (rows per velocity sample and variance-rate block) goes to both; with
    noisy data longer blocks help: with 5 % noise a pulse centre scatters by ~0.4 mm per row
    (the Cramer-Rao bound), so a 13-row (6 min) velocity sample scatters by ~4 mm/h.
    ``geometry`` (a :class:`~mol_drum.model.params.Geometry`) gives r_i and r_s for Eq. (5)
    (default the paper's 20 and 40 mm); ``track_options`` go to
    :func:`~mol_drum.analysis.pulses.track_pulses`. A cross-section outside the drum (with
    ``geometry``) or the diagram's x range, or after its last row, is refused before any
    work (:func:`~mol_drum.analysis.consistency.check_section`).
    """
    from .consistency import check_section
    from .cross_section import CrossSection
    from .inner import thickness_from_velocities, track_inner
    from .layers import estimate_thickness, inner_pulses

    if cross_section is not None and not isinstance(cross_section, CrossSection):
        raise ValueError(f"cross_section must be a CrossSection or None, got "
                         f"{type(cross_section).__name__}")
    check_section(cross_section, diagram=diagram, geometry=geometry)   # before the work
    if not isinstance(inner, bool):
        raise ValueError(f"inner must be True or False, got {inner!r}")
    tracks = track_pulses(diagram, **track_options)
    velocity = fit_velocity(tracks, n_A=n_A, n_B=n_B, window_rows=window_rows)
    est = PaperEstimates(tracks, velocity,
                         estimate_diffusivity(tracks, velocity, window_h=window_h,
                                              window_rows=window_rows))
    radii = {} if geometry is None else {"r_inner": geometry.r_inner,
                                         "r_outer": geometry.r_outer}
    if inner:
        est.inner = track_inner(diagram, tracks)
        try:
            est.thickness_velocity = thickness_from_velocities(est.inner, velocity, **radii)
        except ValueError as exc:
            est.notes.append(f"no thickness from the velocity ratio: {exc}")
    if cross_section is not None:
        est.cross_section = cross_section
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                est.thickness_section = estimate_thickness(cross_section)
            est.inner_pulses = inner_pulses(cross_section, r_b=est.thickness_section.r_b,
                                            geometry=geometry, diagram=diagram)
            for w in caught:
                warnings.warn(str(w.message), stacklevel=2)
        except ValueError as exc:
            est.notes.append(f"no thickness from the cross-section: {exc}")
    return est


def _half_slope(t, y):
    """(slope / 2, its standard error) of a straight line through (t, y)."""
    tc = t - t.mean()
    slope, icpt = np.polyfit(tc, y, 1)
    res = y - (slope * tc + icpt)
    se = np.sqrt(res @ res / (t.size - 2) / (tc @ tc))
    return 0.5 * slope, 0.5 * se


def _slope_of_flow(flow, x, tracks):
    B = eq3_basis(x, tracks.length, len(flow.A), len(flow.B), tracks.x_left, derivative=True)
    return B @ np.r_[flow.A, flow.B]


def _median(values):
    v = values[np.isfinite(values)]
    if v.size == 0:
        return float("nan"), float("nan")
    se = 1.2533 * np.std(v, ddof=1) / np.sqrt(v.size) if v.size > 1 else float("nan")
    return float(np.median(v)), float(se)
