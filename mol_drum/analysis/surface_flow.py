"""The surface velocity from pulse tracks: Eq. (3) fitted by linear least squares.

Velocity samples are the slopes of straight-line fits of each pulse's centre c(t) over
consecutive blocks of ``window_rows`` rows (6 min at 30 s a row by default), placed at the
block's mean position. Blocks do not overlap, so the samples' errors are independent and the
standard errors of the coefficients (s^2 (X^T X)^-1, s^2 the residual variance) are honest
for them. The coefficients of

.. math:: v_x^s(x) = \\sum_{k=1}^{n_A} A_k \\sin(2k\\pi\\tilde x)
          + \\sum_{k=1}^{n_B} B_k \\cos((2k-1)\\pi\\tilde x), \\quad \\tilde x = x/L - 1/2

are those of a :class:`~mol_drum.model.params.SurfaceFlow`. A pulse peak is not a material
point (strain and exchange with the inner layer move it, the feasibility study measured
v_pulse / v_x^s = 0.985-1.007), and with seven pulses the higher harmonics are poorly
constrained between the pulses: A_3, A_4 can be 10-30 % off.

**Where the fit extrapolates** (:func:`sample_gaps`): a stretch of x with no velocity sample
wider than half the wavelength of a basis function (L/(2k) for sin(2k pi x~), L/(2k - 1) for
cos((2k - 1) pi x~)) holds a whole half-wave of it that no sample sees: there the curve is
an extrapolation (it overshot to -27 and +26 mm/h across two 58 mm gaps on one record). The end
walls count as samples (every term vanishes there). ``VelocityFit.gaps`` lists such
stretches with the coefficients they leave free, the summary warns, and
:func:`mol_drum.analysis.figures.velocities` draws the curve dashed there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_number
from ..model.params import SurfaceFlow
from .pulses import PulseTracks

__all__ = ["VelocityFit", "fit_velocity", "eq3_basis", "velocity_samples", "sample_gaps"]


@dataclass
class VelocityFit:
    """Eq. (3) fitted to pulse velocities.

    Attributes
    ----------
    A, B : ndarray
        Coefficients (mm/h).
    stderr_A, stderr_B : ndarray
        Their standard errors (mm/h).
    covariance : ndarray (n_A + n_B, n_A + n_B)
        Of (A, B) (mm^2/h^2).
    x, v : ndarray
        The velocity samples: positions (mm) and velocities (mm/h).
    residual_rms : float
        RMS of v - fit (mm/h).
    length : float
        L (mm).
    gaps : tuple of (float, float, tuple of str)
        The stretches (x0, x1) in mm with no velocity sample that are wider than the
        half-wavelength of some basis function, and those coefficients ("A_4", "B_4", 1-based
        as in the paper): where the fit extrapolates (:func:`sample_gaps`). Empty: none.
    """

    A: np.ndarray
    B: np.ndarray
    stderr_A: np.ndarray
    stderr_B: np.ndarray
    covariance: np.ndarray
    x: np.ndarray
    v: np.ndarray
    residual_rms: float
    length: float
    gaps: tuple = ()

    @property
    def extrapolated(self) -> bool:
        """True when some stretch without samples leaves a coefficient free (``gaps``)."""
        return bool(self.gaps)

    @property
    def flow(self) -> SurfaceFlow:
        """The fitted coefficients as a SurfaceFlow."""
        return SurfaceFlow(A=tuple(self.A), B=tuple(self.B) if self.B.size else (0.0,))

    def summary(self) -> str:
        fmt = lambda v, s: ", ".join(f"{a:.3f} ± {e:.3f}" for a, e in zip(v, s))  # noqa
        out = (f"Eq. (3) from {self.v.size} velocity samples (residual RMS "
               f"{self.residual_rms:.3g} mm/h):\n  A = {fmt(self.A, self.stderr_A)} mm/h\n"
               f"  B = {fmt(self.B, self.stderr_B)} mm/h")
        return out + "".join(f"\n  warning: {w}" for w in self.warnings)

    @property
    def warnings(self) -> list:
        """One line per stretch where the fit extrapolates (empty when it does not)."""
        return [f"Eq. (3) extrapolates across x = {a:.0f}..{b:.0f} mm ({b - a:.0f} mm without "
                f"a velocity sample, more than the half-wavelength of {', '.join(free)}): "
                "the curve and these coefficients are not measured there"
                for a, b, free in self.gaps]


def eq3_basis(x, length: float, n_A: int, n_B: int, x_left: float = 0.0,
              derivative: bool = False) -> np.ndarray:
    """The basis functions of Eq. (3) (or their x-derivatives, 1/mm) at ``x`` (mm).

    Returns
    -------
    ndarray (x.size, n_A + n_B)
        sin(2k pi x~) for k = 1..n_A, then cos((2k-1) pi x~) for k = 1..n_B.
    """
    xt = (np.asarray(x, dtype=float) - x_left) / length - 0.5
    cols = []
    for k in range(1, n_A + 1):
        w = 2 * k * np.pi
        cols.append(w / length * np.cos(w * xt) if derivative else np.sin(w * xt))
    for k in range(1, n_B + 1):
        w = (2 * k - 1) * np.pi
        cols.append(-w / length * np.sin(w * xt) if derivative else np.cos(w * xt))
    return np.column_stack(cols) if cols else np.empty((xt.size, 0))


def velocity_samples(tracks: PulseTracks, window_rows: int = 13):
    """(x mm, v mm/h) from straight-line fits of c(t) over non-overlapping blocks of rows
    in which the pulse is tracked throughout."""
    _check_rows(window_rows)
    xs, vs = [], []
    n_t = tracks.t.size
    for p in range(tracks.n_pulses):
        c = tracks.centre[:, p]
        for s in range(0, n_t - window_rows + 1, window_rows):
            cc, tt = c[s:s + window_rows], tracks.t[s:s + window_rows]
            if not np.all(np.isfinite(cc)):
                continue
            slope = np.polyfit(tt - tt.mean(), cc, 1)[0]
            xs.append(cc.mean())
            vs.append(slope)
    return np.array(xs), np.array(vs)


def fit_velocity(tracks: PulseTracks, n_A: int = 4, n_B: int = 4,
                 window_rows: int = 13) -> VelocityFit:
    """Fit Eq. (3) to the pulse velocities of ``tracks``.

    Parameters
    ----------
    tracks : PulseTracks
    n_A, n_B : int
        Numbers of sine and cosine terms (>= 0, n_A + n_B >= 1).
    window_rows : int
        Rows per velocity sample (>= 3).

    Returns
    -------
    VelocityFit

    Raises
    ------
    ValueError
        Bad counts, or fewer samples than coefficients.
    """
    for name, n in (("n_A", n_A), ("n_B", n_B)):
        require_number(name, n, 0, integer=True)
    if n_A + n_B < 1:
        raise ValueError("n_A + n_B must be >= 1")
    x, v = velocity_samples(tracks, window_rows)
    n = n_A + n_B
    if v.size <= n:
        lost = [f"pulse {p} {tracks.reason[p]} at {tracks.lost_at[p]:.3g} h"
                for p in range(tracks.n_pulses) if tracks.reason[p]]
        hint = ("; no pulse could be tracked for a velocity sample: is the tracer bright "
                "(a dark tracer needs invert=True, --invert) and the crop right?"
                if v.size == 0 else "")
        raise ValueError(f"only {v.size} velocity samples for {n} coefficients: track longer "
                         "or use fewer harmonics (n_A, n_B)"
                         + (f" (lost: {', '.join(lost[:7])})" if lost else "") + hint)
    X = eq3_basis(x, tracks.length, n_A, n_B, tracks.x_left)
    coef, *_ = np.linalg.lstsq(X, v, rcond=None)
    res = v - X @ coef
    s2 = float(res @ res) / (v.size - n)
    cov = s2 * np.linalg.pinv(X.T @ X)
    se = np.sqrt(np.diag(cov))
    return VelocityFit(A=coef[:n_A], B=coef[n_A:], stderr_A=se[:n_A], stderr_B=se[n_A:],
                       covariance=cov, x=x, v=v, residual_rms=float(np.sqrt(np.mean(res**2))),
                       length=tracks.length,
                       gaps=sample_gaps(x, tracks.length, n_A, n_B, tracks.x_left))


def sample_gaps(x, length: float, n_A: int, n_B: int, x_left: float = 0.0) -> tuple:
    """The stretches without a velocity sample where Eq. (3) extrapolates.

    Parameters
    ----------
    x : array_like
        Sample positions (mm).
    length : float
        L (mm); the end walls x_left and x_left + L count as samples (v = 0 there).
    n_A, n_B : int
        The fitted numbers of sine and cosine terms.
    x_left : float
        The left wall (mm).

    Returns
    -------
    tuple of (float, float, tuple of str)
        Each stretch (x0, x1) between neighbouring samples (or a wall) that is wider than
        the half-wavelength of a basis function, L/(2k) for A_k and L/(2k - 1) for B_k, with
        the names of those coefficients, in order of x.
    """
    half = [(f"A_{k}", length / (2 * k)) for k in range(1, n_A + 1)]
    half += [(f"B_{k}", length / (2 * k - 1)) for k in range(1, n_B + 1)]
    pts = np.unique(np.r_[x_left, np.asarray(x, dtype=float), x_left + length])
    out = []
    for a, b in zip(pts[:-1], pts[1:]):
        free = tuple(name for name, h in half if b - a > h)
        if free:
            out.append((float(a), float(b), free))
    return tuple(out)


def _check_rows(window_rows):
    require_number("window_rows", window_rows, 3, integer=True)
