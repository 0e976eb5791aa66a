"""Error bars of a fit that hold for a camera's correlated pixels, with the grid's share.

The least-squares covariance s^2 (J^T J)^-1 assumes independent pixels. A photographed or
resampled diagram is not: neighbouring pixels share noise (a diagram read from a journal figure
had lag-1 correlations of 0.54 along t and 0.41 along x), and the error bars come out
about 2x too small. Here the residuals' own two-dimensional autocorrelation rho(a, b) is
measured (lags a rows, b columns, by FFT over the valid pixels) and the covariance is the
sandwich

    C = H^-1 (J^T S J) H^-1,   H = J^T J,   S = s^2 P,

with s^2 = chi^2/dof and P the stationary correlation of the residuals truncated at the
lags where rho has decayed (a heteroscedasticity-and-autocorrelation-consistent estimator in
two dimensions: the "effective number of independent pixels" per parameter). For white
noise P is the identity and C the usual s^2 H^-1, unchanged.

A camera diagram has one more error that the lags cannot hold: a *fixed pattern* common to
every row. The flat field is one noisy frame that divides every row, and a sensor's pixels
differ in gain, so each column's light carries its own factor 1 + eps_x for the whole
record. On an inverted record (I = c - R, :attr:`Diagram.inverted
<mol_drum.analysis.diagram.Diagram.inverted>` = c) that moves the data by R(t, x) eps_x, on
one read as is by I(t, x) eps_x: correlated along t over all rows, far beyond
:data:`MAX_LAG`. (On 8 camera-frame replicates with a flat field of 2 % grain per pixel,
``validation/camera_coverage.py``, the root-mean-square z of the fitted parameters was 1.10
without this term and 0.91 with it; the thickness's 1.46 and 0.96.)
:func:`column_pattern` measures it from the residuals: per column the least-squares
amplitude b_x of the light's shape along t, and the pattern's variance, the mean over the
columns of b_x^2 less its noise variance (so white noise adds nothing on average). The
covariance gains var(eps) sum_x g_x g_x^T, g_x = sum_t J(t, x) R(t, x) w(t, x), the
parameters' response to the pattern of one column; the lags' kernel P is measured on the
residuals with the pattern taken out.

The discretisation error is the second term: the finer-grid check moves the parameters by
delta (coarse optimum -> polished), and a systematic sd |delta| / 3 is added in quadrature
(the feasibility study measured the polish grid's own bias at 0.04-0.36 of that shift for
D, A_1 and the thickness).
"""

from __future__ import annotations

import numpy as np

__all__ = ["residual_correlation", "correlated_covariance", "column_pattern", "error_block",
           "grid_systematic", "CORRELATION_THRESHOLD", "MAX_LAG", "GRID_FRACTION",
           "PATTERN_MIN_ROWS", "PATTERN_SIGNIFICANCE"]

#: |rho| below this is treated as no correlation (white-noise estimates of rho scatter by
#: 1/sqrt(N), about 0.002 for a 5 h diagram, so 0.05 is far above the estimation noise).
CORRELATION_THRESHOLD = 0.05
#: The largest lag (pixels) included in either direction.
MAX_LAG = 30
#: A column needs this many valid rows for its fixed-pattern amplitude (a column seen in a
#: few rows cannot tell a pattern from noise).
PATTERN_MIN_ROWS = 10
#: A fixed pattern enters the error bars when its variance exceeds this many sd of what
#: noise alone gives (a white-noise record passes it about once in 700).
PATTERN_SIGNIFICANCE = 3.0
#: Share of the finer-grid shift kept as the polish grid's systematic sd.
GRID_FRACTION = 1.0 / 3.0


def residual_correlation(res: np.ndarray, valid: np.ndarray, max_lag: int = MAX_LAG):
    """Autocorrelation of a residual image over its valid pixels.

    Parameters
    ----------
    res : ndarray (n_t, n_x)
        Residuals (noise units); invalid pixels are ignored.
    valid : bool ndarray (n_t, n_x)
    max_lag : int

    Returns
    -------
    rho : ndarray (2 K_t + 1, 2 K_x + 1)
        rho[K_t + a, K_x + b] = corr(r[i, j], r[i + a, j + b]), truncated at the lags K_t
        (rows) and K_x (columns) after which the one-dimensional profiles fall below
        :data:`CORRELATION_THRESHOLD` (0 for white noise).
    profile_t, profile_x : ndarray
        rho along t (b = 0) and along x (a = 0) for lags 0..max_lag.
    """
    r = np.where(valid, res, 0.0)
    m = valid.astype(float)
    n_t, n_x = r.shape
    shape = (2 * n_t, 2 * n_x)
    fr, fm = np.fft.rfft2(r, shape), np.fft.rfft2(m, shape)
    cov = np.fft.irfft2(fr * np.conj(fr), shape)
    cnt = np.fft.irfft2(fm * np.conj(fm), shape)
    kt, kx = min(max_lag, n_t - 1), min(max_lag, n_x - 1)
    idx_t = np.r_[np.arange(-kt, 0) % shape[0], np.arange(kt + 1)]
    idx_x = np.r_[np.arange(-kx, 0) % shape[1], np.arange(kx + 1)]
    c = cov[np.ix_(idx_t, idx_x)]
    n = np.round(cnt[np.ix_(idx_t, idx_x)])
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(n > 0, c / np.maximum(n, 1), 0.0)
    rho = c / c[kt, kx] if c[kt, kx] > 0 else np.zeros_like(c)
    prof_t, prof_x = rho[kt:, kx], rho[kt, kx:]
    lt, lx = _extent(prof_t), _extent(prof_x)
    return rho[kt - lt:kt + lt + 1, kx - lx:kx + lx + 1], prof_t, prof_x


def _extent(profile) -> int:
    """Lags to keep: up to the first below the threshold, plus one (0 for white noise)."""
    below = np.nonzero(profile[1:] < CORRELATION_THRESHOLD)[0]
    k = int(below[0]) if below.size else profile.size - 1
    return 0 if k == 0 else min(k + 1, profile.size - 1)


def column_pattern(res: np.ndarray, valid: np.ndarray, shape: np.ndarray):
    """The fixed pattern of a diagram's residuals, common to every row (module docstring).

    Parameters
    ----------
    res : ndarray (n_t, n_x)
        Residuals (noise units); invalid pixels are ignored.
    valid : bool ndarray (n_t, n_x)
    shape : ndarray (n_t, n_x)
        The residual of a unit pattern (eps_x = 1) in noise units: w R, the weight times the
        light the pattern multiplies.

    Returns
    -------
    b : ndarray (n_x,)
        Each column's amplitude (relative to the light; 0 for a column with fewer than
        :data:`PATTERN_MIN_ROWS` valid rows).
    var : float
        The pattern's variance (eps^2): the mean over the columns of b_x^2 less the noise
        variance of b_x, which the residuals' autocorrelation along t (measured with the
        pattern taken out, :func:`residual_correlation`) sets; 0 unless it exceeds
        :data:`PATTERN_SIGNIFICANCE` times the scatter noise alone gives it (white noise
        keeps the least-squares error bars).
    clean : ndarray (n_t, n_x)
        The residuals with each column's pattern taken out (0 at invalid pixels).
    """
    r = np.where(valid, res, 0.0)
    s = np.where(valid, shape, 0.0)
    ss = np.einsum("tx,tx->x", s, s)
    use = (valid.sum(axis=0) >= PATTERN_MIN_ROWS) & (ss > 0)
    if not use.any():
        return np.zeros(r.shape[1]), 0.0, r
    b = np.where(use, np.einsum("tx,tx->x", r, s) / np.where(use, ss, 1.0), 0.0)
    clean = r - s * b[None, :]
    s2 = float(np.sum(clean ** 2)) / max(int(valid.sum()) - int(use.sum()), 1)
    kernel = residual_correlation(clean, valid)[0]
    kernel_t = kernel[kernel.shape[0] // 2:, kernel.shape[1] // 2]
    noise = ss.copy()                   # sum_t,t' s_t s_t' rho(t - t'), column by column
    for a, rho in enumerate(kernel_t[1:], start=1):
        noise += 2 * rho * np.einsum("tx,tx->x", s[a:], s[:-a])
    v = (s2 * noise / np.where(use, ss, 1.0) ** 2)[use]
    var = float(np.mean(b[use] ** 2 - v))
    # without a pattern, mean(b^2 - v) scatters about 0 with sd sqrt(2 sum v^2) / n
    noise_sd = float(np.sqrt(2 * np.sum(v ** 2))) / v.size
    return b, (var if var > PATTERN_SIGNIFICANCE * noise_sd else 0.0), clean


def error_block(rows: slice, valid: np.ndarray, res_img: np.ndarray, dof: float,
                shape: np.ndarray | None = None):
    """One record's entry of :func:`correlated_covariance` from its residual image.

    Parameters
    ----------
    rows : slice
        The record's rows of the Jacobian.
    valid : bool ndarray (2-D)
    res_img : ndarray
        Residuals (noise units) in the record's layout.
    dof : float
        The record's degrees of freedom.
    shape : ndarray, optional
        A diagram's unit pattern (:func:`column_pattern`); None (a cross-section): no
        fixed pattern.

    Returns
    -------
    block : tuple
        (rows, valid, rho, s2, pattern): the kernel and s^2 = chi^2/dof of the residuals with
        the pattern taken out, and pattern = (shape, var) or None.
    info : dict
        ``rho`` (the kernel), ``profile_t``, ``profile_x`` (:func:`residual_correlation`),
        ``pattern_sd`` (sqrt(var); 0 without a pattern), ``s2``.
    """
    clean, pattern, var = np.where(valid, res_img, 0.0), None, 0.0
    if shape is not None:
        _, var, cleaned = column_pattern(res_img, valid, shape)
        if var > 0:                     # the columns' amplitudes cost a degree of freedom each
            n_cols = int((valid.sum(axis=0) >= PATTERN_MIN_ROWS).sum())
            clean, dof = cleaned, max(dof - n_cols, 1.0)
            pattern = (np.where(valid, shape, 0.0), var)
    rho, prof_t, prof_x = residual_correlation(clean, valid)
    s2 = float(np.sum(clean ** 2)) / max(dof, 1.0)
    return (rows, valid, rho, s2, pattern), {"rho": rho, "profile_t": prof_t,
                                              "profile_x": prof_x, "s2": s2,
                                              "pattern_sd": float(np.sqrt(var))}


def correlated_covariance(J: np.ndarray, blocks):
    """The sandwich covariance of the module docstring.

    Parameters
    ----------
    J : ndarray (N, p)
        Jacobian of the residual vector (noise units) at the optimum.
    blocks : list of (slice, valid, rho, s2) or (slice, valid, rho, s2, pattern)
        Per record: its rows of J, its valid-pixel mask (n_t, n_x) in the order of the
        flattened rows, its correlation kernel from :func:`residual_correlation`, its
        residual variance s^2 (chi^2/dof of the record), and optionally its fixed pattern
        (shape image, variance) from :func:`error_block` (None: none).

    Returns
    -------
    cov : ndarray (p, p)
    inflation : ndarray (p,)
        Variance ratio to the independent-pixel covariance, per parameter (1: white).
    """
    from scipy.signal import fftconvolve

    H_inv = np.linalg.pinv(J.T @ J)
    M = np.zeros_like(H_inv)
    W = np.zeros_like(H_inv)
    for rows, valid, rho, s2, *more in blocks:
        Jb = J[rows]
        W += s2 * (Jb.T @ Jb)
        pattern = more[0] if more else None
        if pattern is not None:             # var(eps) sum_x g_x g_x^T
            shape, var = pattern
            img = np.zeros((valid.size, Jb.shape[1]))
            img[valid.ravel()] = Jb
            g = np.einsum("txp,tx->xp", img.reshape(valid.shape + (Jb.shape[1],)), shape)
            M += var * (g.T @ g)
        if rho.size == 1:
            M += s2 * (Jb.T @ Jb)
            continue
        img = np.zeros((valid.size, Jb.shape[1]))
        img[valid.ravel()] = Jb
        img = img.reshape(valid.shape + (Jb.shape[1],))
        PJ = fftconvolve(img, rho[:, :, None], mode="same", axes=(0, 1))
        M += s2 * (Jb.T @ PJ.reshape(-1, Jb.shape[1])[valid.ravel()])
    M = 0.5 * (M + M.T)
    w, V = np.linalg.eigh(M)
    M = (V * np.clip(w, 0, None)) @ V.T          # a truncated kernel can dip below 0
    white = H_inv @ W @ H_inv
    cov = H_inv @ M @ H_inv
    with np.errstate(invalid="ignore", divide="ignore"):
        inflation = np.where(np.diag(white) > 0, np.diag(cov) / np.diag(white), 1.0)
    return cov, inflation


def grid_systematic(shift: np.ndarray) -> np.ndarray:
    """Systematic sd of the polish grid's own bias from the finer-grid shift."""
    return GRID_FRACTION * np.abs(np.asarray(shift, float))
