"""Pulse tracking in a spatio-temporal diagram: the first step of the paper's analysis.

Every pulse gets, row by row, a local Gaussian fit

.. math:: f(x) = a \\exp\\left(-\\frac{(x - c)^2}{2 s^2}\\right) + b

in a window around its position in the previous row, which gives its centre c (mm), variance
s^2 (mm^2), amplitude a and background b (the unit of the values). The fits of one row are
done together, by a vectorised damped Gauss-Newton iteration started from the previous row.
A pulse is *lost* (and stays lost) when its fit fails, its amplitude fades below
``min_snr`` standard errors, it jumps more than ``max_jump_mm`` in one row, it comes within
``wall_mm`` of an end wall, or it merges with a neighbour (centres closer than ``merge_sd``
times the sum of their standard deviations); :class:`PulseTracks` says when and why.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import require_number
from .diagram import Diagram

__all__ = ["PulseTracks", "track_pulses", "fit_gaussians", "LOST_REASONS"]

#: Why a pulse stops being tracked: "merged" when two neighbours are no longer resolved
#: (centres closer than s_1 + s_2: no dip between two such Gaussians), "overlapping" when
#: they are resolved but their tails overlap too much to fit apart (closer than
#: merge_sd (s_1 + s_2)).
LOST_REASONS = ("fit failed", "faded", "jumped", "reached a wall", "merged", "overlapping")


@dataclass
class PulseTracks:
    """Per row and pulse: centre (mm), variance (mm^2), amplitude and background.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
        Row times (h).
    centre, variance, amplitude, background : ndarray, shape (n_t, n_p)
        NaN from the row where the pulse is lost on.
    lost_at : ndarray, shape (n_p,)
        Time (h) of the first row where the pulse was lost; NaN when tracked to the end.
    reason : tuple of str
        Why each pulse was lost ("" when it was not), one of :data:`LOST_REASONS`.
    x_left, length : float
        The diagram's left edge and width (mm): where Eq. (3)'s x~ = (x - x_left)/L - 1/2.
    noise : float
        The noise level used for ``min_snr`` (unit of the values).
    """

    t: np.ndarray
    centre: np.ndarray
    variance: np.ndarray
    amplitude: np.ndarray
    background: np.ndarray
    lost_at: np.ndarray
    reason: tuple
    x_left: float
    length: float
    noise: float

    @property
    def n_pulses(self) -> int:
        return self.centre.shape[1]

    @property
    def tracked(self) -> np.ndarray:
        """Bool (n_t, n_p): the pulse is tracked in that row."""
        return np.isfinite(self.centre)

    def summary(self) -> str:
        lines = [f"{self.n_pulses} pulses over {self.t.size} rows "
                 f"({self.t[0]:g}..{self.t[-1]:g} h)"]
        for p in range(self.n_pulses):
            c0 = self.centre[0, p]
            end = (f"lost at {self.lost_at[p]:.3g} h ({self._why(p)})"
                   if np.isfinite(self.lost_at[p]) else "tracked to the end")
            lines.append(f"  pulse {p}: starts at {c0:.2f} mm, {end}")
        return "\n".join(lines)

    def _why(self, p) -> str:
        """The loss reason of pulse p, with the distances for "merged" and "overlapping"."""
        why = self.reason[p]
        if why not in ("merged", "overlapping"):
            return why
        i = int(np.searchsorted(self.t, self.lost_at[p])) - 1
        if i < 0:
            return why
        c, sd = self.centre[i], np.sqrt(self.variance[i])
        others = [q for q in (p - 1, p + 1) if 0 <= q < c.size and np.isfinite(c[q])]
        if not others:
            return why
        q = min(others, key=lambda q: abs(c[q] - c[p]))
        text = (f"{why}: {abs(c[q] - c[p]):.1f} mm from pulse {q}, widths s "
                f"{sd[p]:.1f} and {sd[q]:.1f} mm")
        return text + (", too wide to fit apart" if why == "overlapping" else "")

    def to_csv(self, path) -> Path:
        """One line per tracked (row, pulse): time_h, pulse, centre_mm, variance_mm2,
        amplitude, background."""
        i, p = np.nonzero(self.tracked)
        rows = np.column_stack([self.t[i], p, self.centre[i, p], self.variance[i, p],
                                self.amplitude[i, p], self.background[i, p]])
        path = Path(path)
        lines = ["time_h,pulse,centre_mm,variance_mm2,amplitude,background"]
        lines += [f"{r[0]!r},{int(r[1])},{r[2]!r},{r[3]!r},{r[4]!r},{r[5]!r}"
                  for r in rows.tolist()]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return path


def track_pulses(diagram: Diagram, centres=None, *, window_mm: float = 20.0,
                 min_snr: float = 5.0, max_jump_mm: float = 5.0, wall_mm: float = 8.0,
                 merge_sd: float = 1.5, background: bool = True,
                 prominence: float = 0.2) -> PulseTracks:
    """Track the pulses of ``diagram`` from its first row on by local Gaussian fits.

    Parameters
    ----------
    diagram : Diagram
        Tracer bright (phi, or an intensity with ``invert`` applied when it is dark).
    centres : sequence of float, optional
        Starting positions (mm) in the first row; default: the peaks of the first row
        (smoothed over 2 pixels) with a prominence of at least ``prominence`` times its range,
        at least ``wall_mm`` from the walls.
    window_mm : float
        Half-width of the fit window (mm), widened to 3 standard deviations of a wider pulse.
    min_snr : float
        A pulse whose amplitude falls below ``min_snr`` standard errors of a Gaussian's
        amplitude, noise sqrt(dx / (sqrt(pi) s)) (noise: :meth:`Diagram.noise_sigma`), is
        lost ("faded").
    max_jump_mm, wall_mm, merge_sd : float
        The other losses: a jump of more than ``max_jump_mm`` in one row, a centre within
        ``wall_mm`` of an end wall, two centres closer than ``merge_sd`` (s_1 + s_2).
    background : bool
        Fit the constant b (default); False fits a exp(...) alone (b = 0), as for phi.
    prominence : float
        See ``centres``.

    Returns
    -------
    PulseTracks
    """
    if not isinstance(diagram, Diagram):
        raise ValueError(f"diagram must be a Diagram, got {type(diagram).__name__}")
    for name, v in (("window_mm", window_mm), ("max_jump_mm", max_jump_mm),
                    ("merge_sd", merge_sd), ("prominence", prominence)):
        require_number(name, v, 0, lo_open=True)
    for name, v in (("min_snr", min_snr), ("wall_mm", wall_mm)):
        require_number(name, v, 0)
    x, v, ok = diagram.x, diagram.values, diagram.valid
    edges = diagram.x_edges
    dx = diagram.length / x.size
    noise = diagram.noise_sigma() if diagram.shape[0] >= 3 or diagram.sigma is not None else 0.0
    if centres is None:
        c0 = _first_peaks(x, np.where(ok[0], v[0], np.nanmin(v[0])), prominence)
        c0 = c0[(c0 - edges[0] >= wall_mm) & (edges[-1] - c0 >= wall_mm)]
    else:
        c0 = np.atleast_1d(np.asarray(centres, dtype=float))
    if centres is None and c0.size == 0:
        raise ValueError("no pulse found in the first row: " + first_row_hint(diagram))
    if c0.ndim != 1 or c0.size == 0 or not np.all(np.isfinite(c0)):
        raise ValueError("centres must be a non-empty sequence of finite positions (mm)")
    n_t, n_p = diagram.shape[0], c0.size
    out = {k: np.full((n_t, n_p), np.nan) for k in ("c", "var", "a", "b")}
    lost_at = np.full(n_p, np.nan)
    reason = [""] * n_p
    alive = np.ones(n_p, bool)
    params = _start(x, v[0], c0, window_mm, background)
    prev_c = c0.copy()
    for i in range(n_t):
        if not alive.any():
            break
        limits = _neighbour_limits(prev_c, alive, edges)
        params, converged = fit_gaussians(x, v[i], ok[i], params, window_mm, background,
                                          limits=limits)
        a, c, var, b = params.T
        why = np.full(n_p, "", dtype=object)
        why[~(converged & np.isfinite(params).all(axis=1) & (var > 0))] = "fit failed"
        # standard error of a Gaussian's amplitude: noise / sqrt(sum of e^2 over pixels)
        se_a = noise * np.sqrt(dx / (np.sqrt(np.pi) * np.sqrt(np.abs(var))))
        why[(why == "") & (a <= min_snr * se_a)] = "faded"
        why[(why == "") & (np.abs(c - prev_c) > max_jump_mm)] = "jumped"
        why[(why == "") & ((c - edges[0] < wall_mm) | (edges[-1] - c < wall_mm))] = \
            "reached a wall"
        sd = np.sqrt(np.where(var > 0, var, np.nan))
        fine = alive & (why == "")
        gap, width = np.diff(c), sd[:-1] + sd[1:]
        close = fine[:-1] & fine[1:] & (gap < merge_sd * width)
        merged = close & (gap < width)
        why[np.r_[close, False] | np.r_[False, close]] = "overlapping"
        why[np.r_[merged, False] | np.r_[False, merged]] = "merged"
        newly = alive & (why != "")
        for p in np.nonzero(newly)[0]:
            lost_at[p] = diagram.t[i]
            reason[p] = why[p]
        alive &= ~newly
        for key, col in zip(("a", "c", "var", "b"), params.T):
            out[key][i, alive] = col[alive]
        prev_c = np.where(alive, c, prev_c)
        params[~alive] = np.nan
    return PulseTracks(t=diagram.t.copy(), centre=out["c"], variance=out["var"],
                       amplitude=out["a"], background=out["b"], lost_at=lost_at,
                       reason=tuple(reason), x_left=float(edges[0]),
                       length=float(edges[-1] - edges[0]), noise=float(noise))


def first_row_hint(diagram: Diagram) -> str:
    """What the first row of ``diagram`` suggests when no pulse can be found or tracked:
    a crop that holds the axes frame or a margin, or a dark tracer not inverted."""
    v, ok = diagram.values, diagram.valid
    if not ok[0].any():
        return "the first row is masked entirely (trim the masked rows)"
    lo, hi = float(np.min(v[ok])), float(np.max(v[ok]))
    span = hi - lo
    row = v[0][ok[0]]
    hints = []
    for name, col in (("first", 0), ("last", -1)):
        c = v[:, col][ok[:, col]]
        if c.size and span > 0 and (np.all(c <= lo + 0.05 * span)
                                    or np.all(c >= hi - 0.05 * span)):
            hints.append(f"the {name} column is uniform at the diagram's extreme: does the "
                         "crop include the axes frame?")
    if span > 0 and np.ptp(row) < 0.2 * span:
        hints.append(f"row 0 is nearly uniform (range {np.ptp(row):.3g} of the diagram's "
                     f"{span:.3g}): does the crop include the axes frame or a margin above "
                     "the diagram?")
    if span > 0 and np.mean(row > lo + 0.5 * span) > 0.6:
        hints.append("most of row 0 is bright, so the pulses are dark: is the tracer dark on "
                     "a light background? use invert=True (--invert)")
    return " ".join(hints) or ("check the crop and invert (the tracer must be bright), or "
                               "pass centres=")


def fit_gaussians(x, row, valid, params, window_mm, background=True, max_iter=100,
                  xtol=1e-7, limits=None):
    """Fit a exp(-(x - c)^2 / (2 var)) + b to every pulse of one row together.

    Parameters
    ----------
    x : ndarray (n_x,)
        Positions (mm).
    row, valid : ndarray (n_x,)
        Values and the bool mask of usable pixels.
    params : ndarray (n_p, 4)
        Starting (a, c, var, b); NaN rows are skipped. The window of pulse p is
        |x - c_p| < max(window_mm, 3 sqrt(var_p)) around its starting centre.
    background : bool
        Fit b; otherwise b stays at its starting value.
    limits : ndarray (n_p, 2), optional
        Each window is also cut to lo < x < hi (the midpoints to the neighbouring pulses, so
        that a neighbour's peak never enters a fit).

    Returns
    -------
    params : ndarray (n_p, 4)
        The fitted (a, c mm, var mm^2, b).
    converged : ndarray of bool (n_p,)
    """
    p = np.array(params, dtype=float)
    use = np.isfinite(p).all(axis=1)
    if not use.any():
        return p, use
    hw = np.maximum(window_mm, 3 * np.sqrt(np.abs(p[:, 2])))
    dx = np.median(np.diff(x)) if x.size > 1 else 1.0
    m = int(np.ceil(np.nanmax(np.where(use, hw, 0)) / dx)) + 1
    centre_idx = np.searchsorted(x, np.where(use, p[:, 1], x[0]))
    raw = centre_idx[:, None] + np.arange(-m, m + 1)[None, :]
    idx = np.clip(raw, 0, x.size - 1)
    xs, ys = x[idx], row[idx]
    w = ((raw == idx) & valid[idx] & (np.abs(xs - np.where(use, p[:, 1], 0)[:, None])
                                      < hw[:, None]) & use[:, None]).astype(float)
    if limits is not None:
        w *= (xs > limits[:, :1]) & (xs < limits[:, 1:])
    ys = np.where(w > 0, ys, 0.0)
    n_par = 4 if background else 3
    absent = ~use                             # NaN rows: lost before, nothing to fit
    use &= w.sum(axis=1) > n_par + 1          # enough pixels for the parameters
    lam = np.full(p.shape[0], 1e-3)
    converged = absent.copy()

    def model(q):
        e = np.exp(-(xs - q[:, 1:2]) ** 2 / (2 * q[:, 2:3]))
        return e, q[:, 0:1] * e + q[:, 3:4]

    with np.errstate(all="ignore"):
        e, f = model(p)
        cost = np.sum(w * (f - ys) ** 2, axis=1)
        for _ in range(max_iter):
            r = f - ys
            d = xs - p[:, 1:2]
            cols = [e, p[:, 0:1] * e * d / p[:, 2:3],
                    p[:, 0:1] * e * d**2 / (2 * p[:, 2:3] ** 2), np.ones_like(e)][:n_par]
            J = np.stack(cols, axis=-1) * np.sqrt(w)[..., None]
            N = np.einsum("pxk,pxl->pkl", J, J)
            g = np.einsum("pxk,px->pk", J, r * np.sqrt(w))
            diag = np.einsum("pkk->pk", N)
            A = N + np.eye(n_par) * (lam[:, None] * diag + 1e-12 * diag.max(axis=1,
                                                                     keepdims=True)
                                     + 1e-300)[:, :, None]
            A[~use] = np.eye(n_par)
            g[~use] = 0
            step = -np.linalg.solve(A, g[..., None])[..., 0]
            trial = p.copy()
            trial[:, :n_par] += step
            trial[:, 2] = np.where(trial[:, 2] > 0, trial[:, 2], 0.5 * p[:, 2])
            e_t, f_t = model(trial)
            cost_t = np.sum(w * (f_t - ys) ** 2, axis=1)
            better = use & np.isfinite(cost_t) & (cost_t <= cost)
            small = np.all(np.abs(step) <= xtol * (1 + np.abs(p[:, :n_par])), axis=1)
            flat = better & (cost - cost_t <= 1e-10 * (1 + cost))
            p[better] = trial[better]
            e[better], f[better], cost[better] = e_t[better], f_t[better], cost_t[better]
            lam = np.where(better, lam / 10, lam * 10)
            converged = converged | (use & (small | flat))
            if (converged | ~use).all():
                break
    return p, converged


def _neighbour_limits(c, alive, edges):
    """(n_p, 2): the midpoints between each pulse and its alive neighbours (or the walls)."""
    lim = np.column_stack([np.full(c.size, edges[0]), np.full(c.size, edges[-1])])
    idx = np.nonzero(alive)[0]
    mids = 0.5 * (c[idx[1:]] + c[idx[:-1]])
    lim[idx[1:], 0] = mids
    lim[idx[:-1], 1] = mids
    return lim


def _first_peaks(x, row, prominence):
    from scipy.ndimage import gaussian_filter1d

    from .observables import pulse_positions

    smooth = gaussian_filter1d(row, 2.0, mode="nearest")    # 2 pixels: noise peaks go
    return pulse_positions(x, smooth, prominence, walls=False)


def _start(x, row, centres, window_mm, background):
    """(a, c, var, b) starting guesses from the first row: moments in each window."""
    out = []
    base = float(np.nanmin(row)) if background else 0.0
    for c in centres:
        w = (np.abs(x - c) < window_mm) & np.isfinite(row)      # masked pixels are NaN
        y = np.clip(row[w] - base, 0, None)
        if y.sum() > 0:
            var = float(np.sum(y * (x[w] - c) ** 2) / y.sum())
            amp = float(y.max())
        else:
            var, amp = 10.0, 1e-6
        out.append((amp, c, max(var, 0.25), base))
    return np.array(out, dtype=float).reshape(len(centres), 4)
