"""Data against model on one scale (issue 27 item 4): the fit's records in phi and their figure.

The conversion is checked against records made with a known camera (offset and gain
straight lines in x, a factor per row), so the expected phi is the run's own, not the code's;
the figure is checked on its artists (shared norm, symmetric residual scale, r_b line).
"""

from dataclasses import replace

import numpy as np
import pytest
from matplotlib.collections import QuadMesh

from mol_drum import CrossSection, Grid, Observe, Solver, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.observe import seen
from mol_drum.inverse import FitResult, FitSettings, Photometry, camera_diagram, fit
from mol_drum.inverse.data_model import in_phi
from mol_drum.plot import data_model
from mol_drum.verification.inverse_recovery import TRUTH

SCENE = TRUTH.replace(duration=1.0, observe=Observe(diagram_every=1 / 60, snapshots=(1.0,)))
BLUR = 1.5
#: The camera: offset(x) = 0.15 + 0.03 xi, gain(x) = 0.70 - 0.05 xi, xi = (2x - L) / L.
COEF = {"photometry.offset": 0.15, "photometry.offset_x1": 0.03,
        "photometry.gain": 0.70, "photometry.gain_x1": -0.05}


@pytest.fixture(scope="module")
def run():
    return solve(SCENE, Grid(115, 6, 4), scheme="vanleer")


@pytest.fixture(scope="module")
def flicker():
    """Row factors of sd 0.08, mean 1 (a strong flicker: 4x the noise-free contrast's 2 %)."""
    e = 1 + 0.08 * np.random.default_rng(2).standard_normal(31)
    return e / e.mean()


def _camera(x, length):
    xi = (2 * x - length) / length
    return (COEF["photometry.offset"] + COEF["photometry.offset_x1"] * xi,
            COEF["photometry.gain"] + COEF["photometry.gain_x1"] * xi)


def _known_camera_fit(run, e, noise=0.0, inverted=None):
    """A FitResult by hand whose camera is known exactly: data = e_t (o(x) + g(x) phi_seen)
    (+ noise), the model the same without noise; with ``inverted`` = c, a record read with
    invert whose flicker multiplies the raw light: data = c - e_t (c - o(x) - g(x) phi_seen)."""
    like = camera_diagram(run, pixel_mm=2.0, blur_mm=0.0, noise=0.0, every=2)
    phi = seen(run, like, blur_mm=BLUR).values
    o, g = _camera(like.x, SCENE.geometry.length)
    m = o + g * phi
    model = e[:, None] * m if inverted is None else inverted - e[:, None] * (inverted - m)
    data = model + noise * np.random.default_rng(5).standard_normal(model.shape)
    d = Diagram(like.x, like.t, data, kind="intensity", sigma=noise or None, inverted=inverted)
    settings = FitSettings(free=(), tie={}, bounds={}, start={},
                           photometry=Photometry(blur_mm=BLUR, illumination="linear",
                                                 exposure="row"),
                           grid=Grid(115, 6, 4), solver=Solver(scheme="vanleer"), polish=None)
    return FitResult(scene=SCENE, values=dict(COEF), stderr={}, covariance={},
                     correlation={}, chi2_dof=1.0, noise_sigma=noise or 1.0, data=d,
                     model=d.with_values(model), residuals=d.with_values(data - model),
                     n_solves=1, wall_s=0.0, settings=settings), phi


def test_the_data_in_phi_inverts_a_known_camera(run, flicker):
    res, phi = _known_camera_fit(run, flicker)
    out = in_phi(res, run=run)
    assert out.row_exposure == pytest.approx(flicker, rel=1e-12)
    assert np.allclose(out.data.values, phi, atol=1e-12)        # the row factors divided out
    assert np.allclose(out.model.values, phi, atol=1e-12)       # the model has no stripes
    assert np.nanmax(np.abs(out.residual.values)) < 1e-12
    # without run= the fitted scene is solved on the fit's grid (the truth's here)
    assert np.allclose(in_phi(res).data.values, phi, atol=1e-9)


def test_raw_light_flicker_of_an_inverted_record_is_divided_out_of_the_raw_light(run, flicker):
    """Photometry(flicker="raw") on a record read with invert: the factors multiply c - I, so
    the data panel is c - (c - I) / e_t; dividing I itself by e_t would leave stripes."""
    res, phi = _known_camera_fit(run, flicker, inverted=1.0)
    out = in_phi(res, run=run)
    assert out.row_exposure == pytest.approx(flicker, rel=1e-12)
    assert np.allclose(out.data.values, phi, atol=1e-12)
    signal = replace(res, settings=replace(res.settings, photometry=replace(
        res.settings.photometry, flicker="signal")))
    assert not np.allclose(in_phi(signal, run=run).data.values, phi, atol=1e-3)


def test_one_exposure_needs_no_solve(run, monkeypatch):
    res, phi = _known_camera_fit(run, np.ones(31))
    res = replace(res, settings=replace(res.settings, photometry=Photometry(
        blur_mm=BLUR, illumination="linear")))                 # FitResult is frozen

    def no_solve(*a, **k):
        raise AssertionError("in_phi solved with one exposure")

    monkeypatch.setattr("mol_drum.inverse.data_model.solve", no_solve)
    out = in_phi(res)
    assert np.allclose(out.data.values, phi, atol=1e-12)
    assert np.allclose(out.model.values, phi, atol=1e-12)


def test_a_fit_through_a_flickering_camera_converts_back_within_noise(run, flicker):
    """A real fit of noisy data: the data panel is the truth's phi within the noise, and its
    row means carry no flicker (they would scatter by about 0.08 phi without the division)."""
    like = camera_diagram(run, pixel_mm=2.0, blur_mm=BLUR, noise=0.01, seed=4, every=2)
    data = Diagram(like.x, like.t, like.values * flicker[:, None], kind="intensity",
                   sigma=0.01)
    res = fit(data, SCENE, free=("diffusion.surface_axial",), start="scene", polish=None,
              grid=Grid(58, 4, 3), photometry=Photometry(blur_mm=BLUR, exposure="row"))
    out = in_phi(res)
    truth = seen(run, like, blur_mm=BLUR).values
    diff = out.data.values - truth
    noise_phi = 0.01 / 0.70
    assert np.sqrt(np.mean(diff ** 2)) < 1.3 * noise_phi
    assert np.std(diff.mean(axis=1)) < 3 * noise_phi / np.sqrt(diff.shape[1])
    assert np.corrcoef(out.row_exposure, flicker)[0, 1] > 0.99
    stored = res.model.values / (0.15 + 0.70 * truth)          # the fit's model has stripes
    assert np.std(stored.mean(axis=1)) > 0.05
    # the flicker would move the model's row means by ~0.03 in phi; they follow the truth
    assert np.std((out.model.values - truth).mean(axis=1)) < 0.003


def _meshes(ax):
    """The images of a panel (none for a colour bar's axes)."""
    if ax.get_label() == "<colorbar>":
        return []
    return [c for c in ax.collections if isinstance(c, QuadMesh)]


def test_data_and_model_share_one_scale_and_the_residual_is_symmetric(run, flicker):
    res, _ = _known_camera_fit(run, flicker, noise=0.01)
    fig = res.figure(run=run)
    panels = [a for a in fig.get_axes() if _meshes(a)]
    assert len(panels) == 3
    d, m, r = (_meshes(a)[0] for a in panels)
    assert d.norm is m.norm                      # one norm: the same limits by construction
    assert (d.norm.vmin, d.norm.vmax) == (0.0, 1.0)
    assert r.norm.vmin == -r.norm.vmax and r.norm.vmax > 0
    assert r.norm.vmax == pytest.approx(4 * 0.01 / 0.70, rel=0.05)     # +-4 sd in phi
    bars = [a for a in fig.get_axes() if a.get_label() == "<colorbar>"]
    assert len(bars) == 2                        # one for data and model, one for the residual


def test_the_section_panels_mark_r_b_at_r_outer_minus_the_thickness(run):
    snap = CrossSection.from_result(run, t=1.0)
    noise = 0.02 * np.random.default_rng(1).standard_normal(snap.shape)
    cs = CrossSection(snap.x, snap.r, 0.1 + 0.8 * snap.values + noise, t_h=1.0, sigma=0.02)
    like = camera_diagram(run, pixel_mm=2.0, blur_mm=BLUR, noise=0.02, seed=3, every=2)
    res = fit(like, SCENE, free=("geometry.surface_thickness",), start="scene", polish=None,
              grid=Grid(58, 4, 3), photometry=Photometry(blur_mm=BLUR), cross_section=cs,
              basins=False)
    g = res.scene.geometry
    r_b = g.r_outer - g.surface_thickness
    out = in_phi(res)
    assert out.r_b == pytest.approx(r_b)
    truth = (cs.values - 0.1) / 0.8 - noise / 0.8
    assert np.sqrt(np.mean((out.section_data.values - truth) ** 2)) < 1.3 * 0.02 / 0.8
    fig = res.figure()
    sections = [a for a in fig.get_axes() if _meshes(a) and a.get_ylim()[0] < a.get_ylim()[1]]
    assert len(sections) == 3
    for a in sections:
        levels = {round(float(ln.get_ydata()[0]), 9) for ln in a.get_lines()}
        assert levels == {round(r_b, 9)}
    d, m = (_meshes(a)[0] for a in sections[:2])
    assert d.norm is m.norm


def test_data_model_refuses_records_that_do_not_match(run):
    like = Diagram.from_result(run)
    with pytest.raises(ValueError, match="model must be on the data's lattice"):
        data_model(like, like.window(t=(0, 0.5)))
    from matplotlib.figure import Figure

    with pytest.raises(ValueError, match="ax must be three Axes"):
        data_model(like, like, ax=Figure().subplots(1, 2))
