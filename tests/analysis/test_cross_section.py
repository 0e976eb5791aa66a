"""CrossSection from a photo, a run and CSV; the thickness and the inner pulses read from it."""

import warnings

import numpy as np
import pytest
from PIL import Image

from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.layers import estimate_thickness, inner_pulses
from mol_drum.model.params import Geometry

L, RI, RS = 345.0, 20.0, 40.0
PULSES = np.array([70.0, 120.0, 160.0, 172.5, 185.0, 225.0, 275.0])


def _section(n_x=690, n_r=112, thickness=3.6, tilt_mm=0.0):
    """phi on a photo lattice: stripes 5 mm wide below r_b(x), mixed 0.15 above."""
    x = (np.arange(n_x) + 0.5) * L / n_x
    r = RI + (np.arange(n_r) + 0.5) * (RS - RI) / n_r
    r_b = RS - thickness + tilt_mm * (x - L / 2) / L
    stripes = (np.abs(x[None, :] - PULSES[:, None]) < 2.5).any(axis=0).astype(float)
    phi = np.where(r[:, None] < r_b[None, :], stripes[None, :], 0.15)
    return x, r, phi


def _photo(path, phi, stretch=2.8, noise=0.02, seed=0):
    """Tracer dark on white, rows outer wall first, the r axis stretched, grain noise, JPEG."""
    n_r, n_x = phi.shape
    rows = int(round(n_x * (RS - RI) / L * stretch))
    idx = np.minimum(((np.arange(rows) + 0.5) / rows * n_r).astype(int), n_r - 1)
    img = 0.9 - 0.7 * phi[::-1][idx]
    img = img + noise * np.random.default_rng(seed).standard_normal(img.shape)
    a = np.round(255 * np.clip(img, 0, 1)).astype(np.uint8)
    Image.fromarray(np.stack([a] * 3, -1)).save(path, quality=92)
    return rows


def test_thickness_and_inner_pulses_from_a_stretched_jpeg_photo(tmp_path):
    x, r, phi = _section()
    rows = _photo(tmp_path / "cut.jpg", phi)
    cs = CrossSection.from_image(tmp_path / "cut.jpg", x_mm=(0, L), r_mm=(RS, RI), t_h=5.0,
                                 invert=True)
    assert cs.shape == (rows, 690) and cs.kind == "photo" and cs.t_h == 5.0
    assert np.all(np.diff(cs.r) > 0) and cs.r_edges[0] == pytest.approx(RI)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est = estimate_thickness(cs)
    assert est.thickness == pytest.approx(3.6, abs=0.1) and est.level
    assert 0 < est.stderr < 0.1
    assert est.window_mm == pytest.approx((172.5 - 51.75, 172.5 + 51.75))
    found = inner_pulses(cs, geometry=Geometry())
    assert found.x == pytest.approx(PULSES, abs=0.5)
    assert found.width == pytest.approx(np.full(7, 5.0), abs=1.0)


def test_a_tilted_boundary_is_reported_not_level():
    x, r, phi = _section(tilt_mm=4 * L / 103.5)           # 4 mm across the window
    cs = CrossSection(x, r, phi, t_h=5.0)
    with pytest.warns(UserWarning, match="not level"):
        est = estimate_thickness(cs)
    assert not est.level and abs(est.slope_mm) > 2


def test_no_boundary_says_what_it_saw():
    x, r, _ = _section()
    cs = CrossSection(x, r, np.full((r.size, x.size), 0.3), t_h=1.0)
    with pytest.raises(ValueError, match="no boundary between mixed and unmixed.*invert"):
        estimate_thickness(cs)


def test_csv_round_trip_is_exact_with_mask_and_faces(tmp_path):
    x, r, phi = _section(n_x=20, n_r=10)
    mask = np.ones(phi.shape, bool)
    mask[3, 4] = False
    faces = np.r_[RI, 0.5 * (r[1:] + r[:-1]) + 0.01, RS]
    cs = CrossSection(x, r, np.where(mask, phi + 1e-3 / 3, np.nan), t_h=4.5, kind="model",
                      sigma=0.02, valid=mask, r_faces=faces)
    back = CrossSection.from_csv(cs.to_csv(tmp_path / "cs.csv"))
    assert back == cs and back.r_edges[1] == faces[1]
    (tmp_path / "bad.csv").write_text("r_mm,1,2\n")
    with pytest.raises(ValueError, match="bad.csv: not a mol_drum cross-section"):
        CrossSection.from_csv(tmp_path / "bad.csv")


def test_from_result_and_bad_arguments():
    import dataclasses

    from mol_drum import Grid, Observe, Scene, solve

    scene = dataclasses.replace(Scene.paper(), duration=0.2,
                                observe=Observe(snapshots=(0.1, 0.2)))
    res = solve(scene, Grid(69, 4, 3))
    cs = CrossSection.from_result(res)
    assert cs.t_h == 0.2 and cs.kind == "model" and np.array_equal(cs.values, res.snapshots[0.2])
    assert np.array_equal(cs.r_edges, res.r_faces)
    assert CrossSection.from_result(res, t=0.1).t_h == 0.1
    with pytest.raises(ValueError, match="t = 0.15 h is not a kept snapshot"):
        CrossSection.from_result(res, t=0.15)
    x, r, phi = _section(n_x=20, n_r=10)
    with pytest.raises(ValueError, match=r"^kind must be one of 'photo', 'model'; got 'drawing'$"):
        CrossSection(x, r, phi, t_h=1.0, kind="drawing")
    with pytest.raises(ValueError, match="t_h"):
        CrossSection(x, r, phi, t_h=True)
    with pytest.raises(ValueError, match="values must have shape"):
        CrossSection(x, r, phi.T, t_h=1.0)


def test_a_transparent_part_of_the_photo_is_masked_not_read(tmp_path):
    x, r, phi = _section(n_x=345, n_r=56)
    grey = np.round(255 * (0.9 - 0.7 * phi[::-1])).astype(np.uint8)
    rgba = np.stack([grey, grey, grey, np.full_like(grey, 255)], -1)
    rgba[:, :40] = 0                                  # cut away: transparent black
    Image.fromarray(rgba).save(tmp_path / "cut.png")
    cs = CrossSection.from_image(tmp_path / "cut.png", x_mm=(0, L), r_mm=(RS, RI), t_h=5.0,
                                 invert=True)
    assert not cs.valid[:, :40].any() and cs.valid[:, 40:].all()
    assert inner_pulses(cs, geometry=Geometry()).x == pytest.approx(PULSES, abs=0.6)
