"""The per-row exposure factors (``Photometry(exposure="row")``) when rows are masked.

The factors have mean 1 over the rows that hold pixels; a masked row has none, so it must
not count in that mean (it did: with half the rows masked the valid rows' factors averaged
2 and the fitted gain came out half the camera's, 0.41 for 0.82 in the trial of
``reviews/usability-3.md``).
"""

import numpy as np
import pytest

from mol_drum import Grid, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import Photometry, camera_diagram, fit
from mol_drum.verification.inverse_recovery import TRUTH


def test_row_factors_have_mean_one_over_the_rows_with_pixels():
    rng = np.random.default_rng(0)
    n_rows, n_x = 10, 50
    e_true = 1 + 0.05 * rng.standard_normal(6)
    e_true /= e_true.mean()                        # rows 0..5 hold pixels, 6..9 are masked
    rows = np.repeat(np.arange(6), n_x)
    m = 0.2 + rng.random(rows.size)
    d = e_true[rows] * m                           # noise-free: the factors are exact
    e = Photometry.row_exposure(m, d, np.ones_like(m), rows, n_rows)
    assert e[:6] == pytest.approx(e_true, rel=1e-12)
    assert np.all(np.isfinite(e))


def test_fitted_gain_is_the_cameras_with_masked_rows():
    run = solve(TRUTH.replace(duration=1.0), Grid(230, 8, 6), scheme="vanleer")
    data = camera_diagram(run, blur_mm=1.5, noise=0.02, seed=4)      # gain 0.70
    masked = np.zeros(data.shape, bool)
    masked[data.t > 0.5] = True
    data = Diagram(data.x, data.t, data.values, kind=data.kind, sigma=data.sigma, mask=masked)
    res = fit(data, TRUTH.replace(duration=1.0), free=("diffusion.surface_axial",),
              start="scene", polish=None, photometry=Photometry(blur_mm=1.5, exposure="row"))
    assert res.values["photometry.gain"] == pytest.approx(0.70, rel=0.02)
