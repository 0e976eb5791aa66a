"""Error bars for correlated pixels, the robust start and the residual diagnostics, on
problems with a known answer (no solves)."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from mol_drum.analysis.surface_flow import VelocityFit, eq3_basis
from mol_drum.inverse.diagnose import residual_structure
from mol_drum.inverse.start import plausible_velocity
from mol_drum.inverse.uncertainty import (
    column_pattern,
    correlated_covariance,
    error_block,
    residual_correlation,
)


def _linear_problem(n_t=160, n_x=120):
    tt, xx = np.meshgrid(np.linspace(0, 1, n_t), np.linspace(0, 1, n_x), indexing="ij")
    J = np.column_stack([np.ones(tt.size), (tt * xx).ravel(), np.sin(3 * xx).ravel()])
    return J, np.ones((n_t, n_x), bool)


def _replicates(J, valid, smooth, n=40, seed=0):
    """Fitted values and reported sds of a linear model over noise draws."""
    rng = np.random.default_rng(seed)
    est, sds, naive = [], [], []
    for _ in range(n):
        e = rng.standard_normal(valid.shape)
        if smooth:
            e = gaussian_filter(e, smooth)
            e /= e.std()
        theta, *_ = np.linalg.lstsq(J, e.ravel(), rcond=None)
        r = e.ravel() - J @ theta
        s2 = r @ r / (r.size - J.shape[1])
        rho, _, _ = residual_correlation(r.reshape(valid.shape), valid)
        cov, _ = correlated_covariance(J, [(slice(None), valid, rho, s2)])
        est.append(theta)
        sds.append(np.sqrt(np.diag(cov)))
        naive.append(np.sqrt(np.diag(np.linalg.inv(J.T @ J) * s2)))
    return np.array(est), np.array(sds), np.array(naive)


def test_correlated_pixels_get_error_bars_that_match_the_scatter():
    """Noise smoothed over ~1 pixel (lag-1 correlation 0.77): the replicates' scatter is
    3-4x the independent-pixel sd; the corrected sd matches it (40 draws: the ratio's own
    sd is about 0.11)."""
    J, valid = _linear_problem()
    est, sds, naive = _replicates(J, valid, smooth=1.0)
    ratio = est.std(axis=0) / sds.mean(axis=0)
    assert np.all((ratio > 0.75) & (ratio < 1.3)), ratio
    assert np.all(est.std(axis=0) / naive.mean(axis=0) > 2.5)


def test_white_noise_keeps_the_usual_error_bars():
    J, valid = _linear_problem()
    est, sds, naive = _replicates(J, valid, smooth=0, n=5)
    assert np.allclose(sds, naive, rtol=1e-9)


def test_residual_correlation_measures_lags():
    rng = np.random.default_rng(3)
    e = gaussian_filter(rng.standard_normal((300, 200)), (0.0, 1.0))  # along x only
    rho, prof_t, prof_x = residual_correlation(e, np.ones(e.shape, bool))
    # a Gaussian kernel of sd 1 pixel: rho(1) = exp(-1/4) = 0.78
    assert prof_x[1] == pytest.approx(np.exp(-0.25), abs=0.03)
    assert abs(prof_t[1]) < 0.03
    assert rho.shape[0] == 1 and rho.shape[1] >= 5


def test_residual_structure_names_trend_flicker_and_correlation():
    rng = np.random.default_rng(4)
    n_t, n_x = 200, 150
    white = rng.standard_normal((n_t, n_x))
    s = residual_structure(white, np.ones(white.shape, bool))
    assert abs(s["column_trend_z"]) < 4 and 0.6 < s["row_flicker"] < 1.5
    trend = white + np.linspace(-0.5, 0.5, n_x)[None, :]
    assert residual_structure(trend, np.ones(white.shape, bool))["column_trend"] == \
        pytest.approx(1.0, abs=0.05)
    flicker = white + 0.5 * rng.standard_normal((n_t, 1))
    assert residual_structure(flicker, np.ones(white.shape, bool))["row_flicker"] > 10


def _velocity(x, v, L=345.0):
    return VelocityFit(A=np.zeros(4), B=np.zeros(4), stderr_A=np.zeros(4),
                       stderr_B=np.zeros(4), covariance=np.zeros((8, 8)), x=x, v=v,
                       residual_rms=0.0, length=L)


def test_start_velocities_resist_bad_tracks():
    """A few wild velocity samples make the least-squares Eq. (3) fit absurd (|v| far above
    any track's speed); the start refits them with an outlier-resistant loss."""
    rng = np.random.default_rng(5)
    L, A = 345.0, np.array([20.0, 6.0, 3.0, 1.5])
    x = rng.uniform(20, 325, 300)
    v = eq3_basis(x, L, 4, 0) @ A + 0.5 * rng.standard_normal(x.size)
    bad = rng.choice(x.size, 12, replace=False)
    v[bad] = rng.choice([-1, 1], 12) * 400.0
    X = eq3_basis(x, L, 4, 4)
    ls = np.linalg.lstsq(X, v, rcond=None)[0]
    vel = _velocity(x, v)
    vel = VelocityFit(A=ls[:4], B=ls[4:], stderr_A=vel.stderr_A, stderr_B=vel.stderr_B,
                      covariance=vel.covariance, x=x, v=v, residual_rms=0.0, length=L)
    coef, how = plausible_velocity(vel, 4, 4)
    assert "outlier-resistant" in how
    assert np.max(np.abs(coef[:4] - A)) < 0.8 and np.max(np.abs(coef[4:])) < 0.8
    assert np.max(np.abs(ls[:4] - A)) > 3          # the least-squares start was far off


def test_start_from_structureless_samples_stays_small_and_too_few_are_refused():
    rng = np.random.default_rng(6)
    x = rng.uniform(20, 325, 100)
    v = rng.standard_normal(100)
    vel = VelocityFit(A=np.full(4, 300.0), B=np.full(4, -300.0), stderr_A=np.zeros(4),
                      stderr_B=np.zeros(4), covariance=np.zeros((8, 8)), x=x, v=v,
                      residual_rms=0.0, length=345.0)
    coef, how = plausible_velocity(vel, 4, 4)
    assert coef is not None and np.max(np.abs(eq3_basis(np.linspace(0, 345, 50), 345.0, 4, 4)
                                              @ coef)) < 5
    # samples without a consistent field at all and an absurd fit: the robust fit of pure
    # noise is small, so it is kept; a sample set that is itself absurd is refused
    wild = VelocityFit(A=np.full(4, 300.0), B=np.full(4, -300.0), stderr_A=np.zeros(4),
                       stderr_B=np.zeros(4), covariance=np.zeros((8, 8)), x=x[:5],
                       v=v[:5], residual_rms=0.0, length=345.0)
    coef, how = plausible_velocity(wild, 4, 4)
    assert coef is None and "too few" in how


# ---------------------------------------------------------------- a fixed pattern along t
def _pattern_replicates(pattern_sd, n=150, seed=5):
    """A linear model whose data carry, besides white noise, a factor 1 + eps_x per column
    for every row (a noisy flat field): fitted values, and the sds with and without the
    fixed-pattern term (:func:`error_block`)."""
    J, valid = _linear_problem(n_t=120, n_x=80)
    light = (0.4 + 0.6 * np.abs(np.sin(np.add.outer(np.linspace(0, 3, 120),
                                                    np.linspace(0, 5, 80)))))
    rng = np.random.default_rng(seed)
    est, with_term, without, found = [], [], [], []
    for _ in range(n):
        eps = pattern_sd * rng.standard_normal(valid.shape[1])
        e = rng.standard_normal(valid.shape) + light * eps[None, :]
        theta, *_ = np.linalg.lstsq(J, e.ravel(), rcond=None)
        r = (J @ theta - e.ravel()).reshape(valid.shape)
        dof = r.size - J.shape[1]
        block, info = error_block(slice(None), valid, r, dof, shape=light)
        with_term.append(np.sqrt(np.diag(correlated_covariance(J, [block])[0])))
        rho = residual_correlation(r, valid)[0]
        old = correlated_covariance(J, [(slice(None), valid, rho, float(np.sum(r ** 2)) / dof)])
        without.append(np.sqrt(np.diag(old[0])))
        est.append(theta)
        found.append(info["pattern_sd"])
    return np.array(est), np.array(with_term), np.array(without), np.array(found)


def test_a_fixed_pattern_along_t_enters_the_error_bars():
    """eps_x of sd 0.3 noise sd on every row of 120: the scatter of the column-smooth
    parameters is several times the lags' sd; with the term the sd matches it (150 draws:
    the ratio's own sd is about 0.06) and the pattern's sd is found to 10 %."""
    est, with_term, without, found = _pattern_replicates(0.3)
    ratio = est.std(axis=0) / with_term.mean(axis=0)
    assert np.all((ratio > 0.8) & (ratio < 1.2)), ratio
    assert np.max(est.std(axis=0) / without.mean(axis=0)) > 2.0
    assert np.median(found) == pytest.approx(0.3, rel=0.1)


def test_white_noise_finds_no_fixed_pattern():
    rng = np.random.default_rng(11)
    valid = np.ones((200, 150), bool)
    found = [column_pattern(rng.standard_normal(valid.shape), valid,
                            0.3 + 0.7 * rng.random(valid.shape))[1] for _ in range(60)]
    assert not np.any(found)


def test_the_pattern_is_measured_against_the_noise_along_t():
    """Noise correlated along t (lag-1 0.6) scatters the column amplitudes more than white
    noise would: taken as a pattern it would widen the error bars of a record that has
    none. The kernel measured along t takes it out."""
    rng = np.random.default_rng(2)
    valid = np.ones((300, 120), bool)
    hits = 0
    for _ in range(30):
        e = gaussian_filter(rng.standard_normal(valid.shape), (1.0, 0.0))
        hits += column_pattern(e / e.std(), valid, np.ones(valid.shape))[1] > 0
    assert hits <= 1
