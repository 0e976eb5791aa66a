"""What the cut cross-section says: the surface layer's thickness and the inner pulses (Fig. 1c).

The paper reads the layer boundary r_b from the photograph: "near the center of the cylinder,
there is a clear horizontal boundary between the mixed and unmixed domains" (the tracer in the
surface layer is mixed by the avalanches; in the inner layer the pulses stand as vertical
stripes). :func:`estimate_thickness` reads it the same way, column by column:

* **window**: columns with |x - x_c| <= ``half_window_mm`` (default 15 % of the section's
  length, 52 mm of 345) around the section's centre x_c, where the inner layer wells up
  (v_r^i(r_b) > 0 for a flow from the centre towards the walls, Eq. 6), so the boundary is
  the upper edge of unmixed inner material and not blurred by surface tracer carried down;
* **levels**: in each column, the mixed level is the median over the top 5 % of the depth
  (the surface layer must be thicker than that, 1 mm of a 20 mm gap) and the unmixed level
  the median over 25-60 % of the depth from the inner wall (inside the inner layer);
* **criterion**: in each column, the first pixel row from the outer wall down that is nearer
  the unmixed level than the mixed one, refined as the equivalent sharp step of the 2 rows on
  either side (their unmixed fractions (v - mixed)/(unmixed - mixed), clipped to 0..1, times
  their heights: exact for a step cut by a pixel and for symmetric blur); only
  columns whose two levels differ by at least a quarter of the largest difference and four
  noise sd count (the stripes of the inner pulses and the gaps between them);
* **error**: adjacent counted columns form one stripe (at least ``min_stripe_mm`` wide); the
  thickness is the median over stripes of their median column, its standard error that of a
  median, 1.2533 sd / sqrt(n) (stripes, not columns, are the independent samples:
  neighbouring columns share blur and JPEG blocks);
* **level**: a straight line r_b(x) through the stripes (Theil-Sen, the median of the
  pairwise slopes); when it changes by more than
  ``level_mm`` across the window, or the stripes scatter (1.4826 MAD) by more, the boundary
  is reported as not level (a warning, and ``level`` False).

:func:`inner_pulses` finds the pulses standing in the inner layer: the profile along x of the
inner layer (rows from the inner wall + 10 % of the depth up to 0.5 mm below the boundary) and
its peaks, each placed at the centroid of its part above half its height.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .._checks import require_number
from .consistency import check_section
from .cross_section import CrossSection

__all__ = ["ThicknessEstimate", "InnerPulses", "estimate_thickness", "inner_pulses"]


@dataclass
class ThicknessEstimate:
    """The surface layer's thickness read from a cross-section's mixed/unmixed boundary.

    Attributes
    ----------
    thickness, stderr : float
        r_s - r_b and its standard error (mm); r_s is the section's outer edge.
    r_b : float
        The boundary radius (mm).
    stripes_x, stripes_r_b : ndarray
        Centre (mm) and median boundary (mm) of each stripe of counted columns.
    window_mm : (float, float)
        The columns used (mm).
    n_columns : int
    level : bool
        False when the boundary is not level across the window (see the module docstring).
    slope_mm : float
        Change of r_b across the window from the straight-line fit (mm).
    warnings : list of str
    """

    thickness: float
    stderr: float
    r_b: float
    stripes_x: np.ndarray
    stripes_r_b: np.ndarray
    window_mm: tuple
    n_columns: int
    level: bool
    slope_mm: float
    warnings: list = field(default_factory=list)

    def summary(self) -> str:
        out = (f"thickness from the cross-section boundary {self.thickness:.2f} ± "
               f"{self.stderr:.2f} mm (r_b {self.r_b:.2f} mm; {self.stripes_x.size} stripes, "
               f"{self.n_columns} columns in x = {self.window_mm[0]:.0f}.."
               f"{self.window_mm[1]:.0f} mm)")
        return "\n".join([out, *(f"  warning: {w}" for w in self.warnings)])


@dataclass
class InnerPulses:
    """Pulses standing in the inner layer of a cross-section.

    Attributes
    ----------
    x : ndarray
        Centres (mm), increasing.
    width : ndarray
        Full widths at half height (mm).
    height : ndarray
        Peak height above the profile's baseline (unit of the values).
    rows_r : (float, float)
        The radii (mm) averaged into the profile.
    """

    x: np.ndarray
    width: np.ndarray
    height: np.ndarray
    rows_r: tuple

    @property
    def spacing(self) -> np.ndarray:
        """Distances between neighbouring pulses (mm)."""
        return np.diff(self.x)

    def summary(self) -> str:
        pos = ", ".join(f"{v:.1f}" for v in self.x)
        return (f"{self.x.size} inner pulses at {pos} mm (mean spacing "
                f"{np.mean(self.spacing) if self.x.size > 1 else float('nan'):.1f} mm)")


def estimate_thickness(cross_section: CrossSection, *, half_window_mm=None,
                       level_mm: float = 0.5, min_stripe_mm: float = 1.0) -> ThicknessEstimate:
    """The surface-layer thickness from the mixed/unmixed boundary near the centre.

    Parameters
    ----------
    cross_section : CrossSection
        Tracer bright (a photo read with ``invert`` when the tracer is dark).
    half_window_mm : float, optional
        Half-width of the window around the section's centre (mm); default 15 % of its length.
    level_mm : float
        The boundary counts as level while its straight-line change across the window and
        the stripes' scatter (1.4826 MAD) stay below this (mm).
    min_stripe_mm : float
        Stripes narrower than this (mm) are left out (noise crossing the contrast threshold).

    Returns
    -------
    ThicknessEstimate

    Raises
    ------
    ValueError
        No column in the window shows a boundary (the message says what the levels were).
    """
    cs = _check(cross_section)
    length = cs.x_edges[-1] - cs.x_edges[0]
    half = 0.15 * length if half_window_mm is None else require_number(
        "half_window_mm", half_window_mm, 0.0, lo_open=True, unit="mm")
    level_mm = require_number("level_mm", level_mm, 0.0, lo_open=True, unit="mm")
    centre = 0.5 * (cs.x_edges[0] + cs.x_edges[-1])
    cols = np.flatnonzero(np.abs(cs.x - centre) <= half)
    r_lo, r_hi = cs.r_edges[0], cs.r_edges[-1]
    depth = r_hi - r_lo
    v = np.where(cs.valid, cs.values, np.nan)[:, cols]
    top = cs.r >= r_hi - max(0.05 * depth, 1.5 * (cs.r[-1] - cs.r[-2]))
    inner = (cs.r >= r_lo + 0.25 * depth) & (cs.r <= r_lo + 0.6 * depth)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mixed = np.nanmedian(v[top], axis=0)
        unmixed = np.nanmedian(v[inner], axis=0)
    contrast = unmixed - mixed
    noise = cs.noise_sigma()
    big = np.nanmax(np.abs(contrast)) if np.isfinite(contrast).any() else 0.0
    use = np.abs(contrast) >= max(0.25 * big, 4 * (noise if np.isfinite(noise) else 0.0))
    use &= np.isfinite(contrast) & (big > 0)
    r_b = np.full(cols.size, np.nan)
    for k in np.flatnonzero(use):
        r_b[k] = _crossing(cs.r_edges, v[:, k], mixed[k], unmixed[k])
    ok = np.isfinite(r_b)
    if not ok.any():
        raise ValueError(f"no boundary between mixed and unmixed tracer found in x = "
                         f"{centre - half:.0f}..{centre + half:.0f} mm: the largest contrast "
                         f"between the top rows and the inner rows is {big:.3g} (noise "
                         f"{noise:.3g}); " + _upside_down(cs, half_window_mm, level_mm,
                                                          min_stripe_mm))
    dx = float(np.median(np.diff(cs.x)))
    xs, rs = _stripes(cs.x[cols], r_b, ok, min_columns=max(1, int(np.ceil(min_stripe_mm / dx))))
    if xs.size == 0:
        xs, rs = _stripes(cs.x[cols], r_b, ok, min_columns=1)
    thickness = r_hi - rs
    value = float(np.median(thickness))
    notes = []
    if xs.size >= 2:
        se = float(1.2533 * np.std(thickness, ddof=1) / np.sqrt(xs.size))
    else:
        se = float(np.nanstd(r_b[ok], ddof=1) / np.sqrt(ok.sum())) if ok.sum() > 1 else np.nan
        notes.append("one stripe only: the error is the scatter of its columns, an "
                     "underestimate (neighbouring columns are correlated)")
    if xs.size >= 3:                     # Theil-Sen: one odd stripe does not tilt it
        from scipy.stats import theilslopes
        slope = float(theilslopes(rs, xs)[0] * 2 * half)
    else:
        slope = 0.0
    scatter = float(1.4826 * np.median(np.abs(rs - np.median(rs)))) if xs.size >= 2 else 0.0
    level = abs(slope) <= level_mm and scatter <= level_mm
    if not level:
        notes.append(f"the boundary is not level: r_b changes by {slope:+.2f} mm across the "
                     f"window and its stripes scatter by {scatter:.2f} mm (level_mm {level_mm:g}); "
                     "the thickness may vary along x")
    for n in notes:
        warnings.warn(n, stacklevel=2)
    return ThicknessEstimate(thickness=value, stderr=se, r_b=r_hi - value, stripes_x=xs,
                             stripes_r_b=rs, window_mm=(centre - half, centre + half),
                             n_columns=int(ok.sum()), level=level, slope_mm=slope,
                             warnings=notes)


def _upside_down(cs, *options) -> str:
    """The advice when no boundary shows: r_mm reversed if the section read the other way up
    shows one, else what else to check (the flipped section is a "model" one: not flipped
    again)."""
    if cs.kind == "photo":
        flipped = CrossSection(cs.x, cs.r, cs.values[::-1], t_h=cs.t_h, kind="model",
                               sigma=cs.sigma, valid=cs.valid[::-1])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                other = estimate_thickness(flipped, half_window_mm=options[0],
                                           level_mm=options[1], min_stripe_mm=options[2])
        except ValueError:
            other = None
        if other is not None:
            top, bottom = cs.r_edges[-1], cs.r_edges[0]
            return (f"r_mm looks reversed: read the other way up (r_mm = ({top:g}, "
                    f"{bottom:g}), the outer wall at the top of the photo) the section shows "
                    f"a boundary {other.thickness:.2f} mm below the outer wall")
    return ("is the tracer bright (invert=), the crop right, and r_mm the radii of the "
            "photo's top and bottom edges (the outer wall at the top)?")


def inner_pulses(cross_section: CrossSection, *, r_b=None, prominence: float = 0.2,
                 min_separation_mm: float = 10.0, geometry=None,
                 diagram=None) -> InnerPulses:
    """The positions (mm) of the pulses standing in the inner layer.

    Parameters
    ----------
    cross_section : CrossSection
        Tracer bright.
    r_b : float, optional
        The layer boundary (mm); default from :func:`estimate_thickness`.
    prominence : float
        A peak of the inner profile must stand this fraction of the profile's range above
        its surroundings.
    min_separation_mm : float
        Peaks closer than this are one pulse.
    geometry : Geometry, optional
    diagram : Diagram, optional
        The drum and the record the section goes with: a section outside the drum or after
        the record is refused (:func:`mol_drum.analysis.consistency.check_section`). With
        neither, only x < 0 can be refused, and a warning says what to pass.

    Returns
    -------
    InnerPulses

    Warns
    -----
    UserWarning
        Without ``geometry`` and ``diagram``: the section cannot be checked against the
        drum, so its pulses may lie outside it.
    """
    cs = _check(cross_section)
    check_section(cs, diagram=diagram, geometry=geometry)
    if geometry is None and diagram is None:
        warnings.warn(f"inner_pulses: the section (x = {cs.x_edges[0]:g}..{cs.x_edges[-1]:g} "
                      f"mm, r = {cs.r_edges[0]:g}..{cs.r_edges[-1]:g} mm) is not checked "
                      "against the drum; pass geometry= (its length and radii) and diagram= "
                      "(the record) to refuse one outside the drum or after the record",
                      stacklevel=2)
    from scipy.ndimage import gaussian_filter1d
    from scipy.signal import find_peaks

    prominence = require_number("prominence", prominence, 0.0, 1.0, lo_open=True)
    min_sep = require_number("min_separation_mm", min_separation_mm, 0.0, unit="mm")
    if r_b is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r_b = estimate_thickness(cs).r_b
    r_b = require_number("r_b", r_b, cs.r_edges[0], cs.r_edges[-1], unit="mm")
    depth = cs.r_edges[-1] - cs.r_edges[0]
    lo, hi = cs.r_edges[0] + 0.1 * depth, r_b - 0.5
    rows = (cs.r >= lo) & (cs.r <= hi)
    if not rows.any():
        raise ValueError(f"the inner layer below r_b = {r_b:.2f} mm holds no pixel row")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        profile = np.nanmean(np.where(cs.valid, cs.values, np.nan)[rows], axis=0)
    good = np.isfinite(profile)
    profile = np.interp(cs.x, cs.x[good], profile[good])
    dx = float(np.median(np.diff(cs.x)))
    smooth = gaussian_filter1d(profile, max(1.0, 0.5 / dx), mode="nearest")
    span = float(np.ptp(smooth))
    if span <= 0:
        return InnerPulses(np.empty(0), np.empty(0), np.empty(0), (lo, hi))
    peaks, props = find_peaks(smooth, prominence=prominence * span,
                              distance=max(1, int(min_sep / dx)))
    xs, widths, heights = [], [], []
    for p, lb, rb in zip(peaks, props["left_bases"], props["right_bases"]):
        base = max(smooth[lb], smooth[rb])
        half = base + 0.5 * (smooth[p] - base)
        a = p
        while a > lb and smooth[a - 1] >= half:
            a -= 1
        b = p
        while b < rb and smooth[b + 1] >= half:
            b += 1
        w = profile[a:b + 1] - half
        w = np.clip(w, 0, None)
        c = float(np.sum(w * cs.x[a:b + 1]) / np.sum(w)) if w.sum() > 0 else float(cs.x[p])
        xs.append(c)
        widths.append((b - a + 1) * dx)
        heights.append(float(smooth[p] - base))
    return InnerPulses(np.array(xs), np.array(widths), np.array(heights), (lo, hi))


def _check(cs):
    if not isinstance(cs, CrossSection):
        raise ValueError(f"cross_section must be a CrossSection, got {type(cs).__name__}")
    if cs.shape[0] < 8 or cs.shape[1] < 3:
        raise ValueError(f"cross_section must have at least 8 rows and 3 columns, got "
                         f"{cs.shape}")
    return cs


def _crossing(r_edges, profile, mixed, unmixed, reach=2):
    """The boundary radius in one column (r ascending): the first row from the top on the
    unmixed side of the mid level, then the equivalent sharp step of the rows within
    ``reach`` of it: r_edges[i - reach] + sum of (fraction unmixed) x (row height)."""
    f = np.clip((profile - mixed) / (unmixed - mixed), 0.0, 1.0)
    n = profile.size
    for i in range(n - 1, -1, -1):
        if np.isfinite(f[i]) and f[i] >= 0.5:
            lo, hi = max(i - reach, 0), min(i + reach + 1, n)
            part = f[lo:hi]
            if not np.all(np.isfinite(part)):
                return np.nan
            return float(r_edges[lo] + np.sum(part * np.diff(r_edges[lo:hi + 1])))
    return np.nan


def _stripes(x, r_b, ok, min_columns=1):
    """(centre mm, median r_b mm) of each run of at least ``min_columns`` adjacent counted
    columns."""
    xs, rs = [], []
    idx = np.flatnonzero(ok)
    for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
        if run.size >= min_columns:
            xs.append(float(np.mean(x[run])))
            rs.append(float(np.median(r_b[run])))
    return np.array(xs), np.array(rs)
