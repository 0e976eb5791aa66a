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

The discretisation error is the second term: the finer-grid check moves the parameters by
delta (coarse optimum -> polished), and a systematic sd |delta| / 3 is added in quadrature
(the feasibility study measured the polish grid's own bias at 0.04-0.36 of that shift for
D, A_1 and the thickness).
"""

from __future__ import annotations

import numpy as np

__all__ = ["residual_correlation", "correlated_covariance", "grid_systematic",
           "CORRELATION_THRESHOLD", "MAX_LAG", "GRID_FRACTION"]

#: |rho| below this is treated as no correlation (white-noise estimates of rho scatter by
#: 1/sqrt(N), about 0.002 for a 5 h diagram, so 0.05 is far above the estimation noise).
CORRELATION_THRESHOLD = 0.05
#: The largest lag (pixels) included in either direction.
MAX_LAG = 30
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


def correlated_covariance(J: np.ndarray, blocks):
    """The sandwich covariance of the module docstring.

    Parameters
    ----------
    J : ndarray (N, p)
        Jacobian of the residual vector (noise units) at the optimum.
    blocks : list of (slice, valid, rho, s2)
        Per record: its rows of J, its valid-pixel mask (n_t, n_x) in the order of the
        flattened rows, its correlation kernel from :func:`residual_correlation`, and its
        residual variance s^2 (chi^2/dof of the record).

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
    for rows, valid, rho, s2 in blocks:
        Jb = J[rows]
        W += s2 * (Jb.T @ Jb)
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
