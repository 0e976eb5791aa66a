"""Pulse tracking, Eq. (3) from the tracks and D from the variances (the paper's analysis)."""

import re

import numpy as np
import pytest

from mol_drum import Grid, Scene, SurfaceFlow, solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.analysis.diffusivity import estimate_diffusivity, paper_estimates
from mol_drum.analysis.pulses import track_pulses
from mol_drum.analysis.surface_flow import eq3_basis, fit_velocity

L = 345.0
X = np.arange(345) + 0.5
T = np.arange(121) / 120          # 1 h at 30 s


def _gaussians(centres, var, amp=1.0, base=0.0):
    """Diagram of Gaussians: centres (n_t, n_p), var (n_t, n_p) or (n_t, 1)."""
    v = base + sum(amp * np.exp(-(X[None, :] - centres[:, p:p + 1]) ** 2
                                / (2 * var[:, min(p, var.shape[1] - 1)][:, None]))
                   for p in range(centres.shape[1]))
    return Diagram(X, T[:centres.shape[0]], v)


def test_static_diffusing_gaussians_give_D_exactly():
    D = 30.0
    c = np.tile([80.0, 172.5, 260.0], (T.size, 1))
    var = (4.0 + 2 * D * T)[:, None]
    tr = track_pulses(_gaussians(c, var, amp=0.6, base=0.15), window_mm=25)
    assert np.allclose(tr.centre, c, atol=1e-6)
    assert np.allclose(tr.variance, np.broadcast_to(var, c.shape), rtol=1e-6)
    assert np.allclose(tr.amplitude, 0.6, rtol=1e-6) and np.allclose(tr.background, 0.15)
    est = estimate_diffusivity(tr)
    assert est.naive == pytest.approx(D, rel=1e-6)
    assert np.allclose(est.naive_per_pulse, D, rtol=1e-6)
    assert est.corrected is None


def test_strain_correction_on_a_stretched_gaussian():
    """A pulse at the centre of v = A1 sin(2 pi x~): rate 2 D + 2 g var with g = 2 pi A1 / L."""
    D, A1 = 30.0, 20.0
    g = 2 * np.pi * A1 / L
    v0 = 4.0
    var = ((v0 + D / g) * np.exp(2 * g * T) - D / g)[:, None]
    tr = track_pulses(_gaussians(np.full((T.size, 1), L / 2), var), window_mm=25)
    est = estimate_diffusivity(tr, SurfaceFlow(A=(A1,), B=(0.0,)), window_h=(0.05, 1.0))
    assert est.naive > 1.1 * D                      # the naive estimate reads strain as D
    assert est.corrected == pytest.approx(D, rel=0.01)


def test_losses_are_reported():
    n = 120
    t = T[:n]
    c = np.column_stack([30 - 40 * t, 150 + 40 * t, 200 - 40 * t, np.full(n, 300.0)])
    amp = np.ones((n, 4))
    amp[:, 3] = np.exp(-20 * t)                    # fades
    v = sum(amp[:, p:p + 1] * np.exp(-(X[None, :] - c[:, p:p + 1]) ** 2 / 18)
            for p in range(4))
    v = v + 0.01 * np.random.default_rng(0).standard_normal(v.shape)
    tr = track_pulses(Diagram(X, t, v), centres=c[0], background=False)
    # 9 mm apart with s = 3 mm: resolved (> s_1 + s_2) but within merge_sd (s_1 + s_2)
    assert tr.reason == ("reached a wall", "overlapping", "overlapping", "faded")
    assert tr.noise == pytest.approx(0.01, rel=0.05)
    i = np.searchsorted(t, tr.lost_at)
    assert 8 - 0.4 < c[i[0], 0] < 8 and np.all(np.isnan(tr.centre[i[0]:, 0]))
    assert 8 < c[i[1], 2] - c[i[1], 1] < 11 and i[1] == i[2]       # merge_sd 1.5: 9 mm
    se_a = 0.01 * np.sqrt(1 / (np.sqrt(np.pi) * 3))   # amplitude's standard error
    assert amp[i[3], 3] < 5 * se_a * 1.3 and amp[i[3] - 3, 3] > 5 * se_a
    apart = c[:, 2] - c[:, 1] > 20                  # tails no longer overlap
    # Cramer-Rao sd of a centre: 0.01 noise, amplitude 1, s = 3 mm, 1 mm pixels: 0.018 mm
    assert np.max(np.abs(tr.centre[apart, 1:3] - c[apart, 1:3])) < 0.08


def test_fit_velocity_recovers_eq3_from_exact_trajectories():
    """Pulses moving exactly with v_x^s of a known flow (RK4 trajectories)."""
    flow = SurfaceFlow(A=(20, 6, 3, 1.5), B=(1.0, -0.5, 0.2, 0.1))
    coef = np.r_[flow.A, flow.B]
    vel = lambda x: eq3_basis(x, L, 4, 4) @ coef  # noqa: E731
    c = [np.array([20 + 305 * k / 24 for k in range(25)])]
    dt = T[1]
    for _ in T[1:]:
        x = c[-1]
        k1 = vel(x); k2 = vel(x + dt / 2 * k1); k3 = vel(x + dt / 2 * k2); k4 = vel(x + dt * k3)  # noqa
        c.append(x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    c = np.array(c)
    tr = track_pulses(_gaussians(c, np.full((T.size, 1), 2.0)), centres=c[0], window_mm=4,
                      merge_sd=0.5, wall_mm=0)
    fitv = fit_velocity(tr)
    assert np.allclose(fitv.A, flow.A, atol=0.05) and np.allclose(fitv.B, flow.B, atol=0.05)
    assert np.all(fitv.stderr_A > 0) and fitv.flow.A == pytest.approx(tuple(fitv.A))


@pytest.fixture(scope="module")
def paper_run():
    return solve(Scene.paper(), Grid(345, 16, 12), scheme="vanleer")


@pytest.mark.slow
def test_paper_style_estimates_on_noise_free_phi(paper_run):
    """The study's figures on the model's own phi: A1 within 2 %, A2 within 6 %, naive D
    within 10 % (it is 7 % low), the strain-corrected D within 5 %."""
    est = paper_estimates(Diagram.from_result(paper_run))
    A = est.velocity.A
    assert A[0] == pytest.approx(20, rel=0.02) and A[1] == pytest.approx(6, rel=0.06)
    assert est.diffusivity.naive == pytest.approx(30, rel=0.10)
    assert est.diffusivity.naive < 30                    # strain does not make it 82
    assert est.diffusivity.corrected == pytest.approx(30, rel=0.05)
    assert est.flow == est.velocity.flow


@pytest.mark.slow
def test_symmetric_scene_gives_B_zero(paper_run):
    est = paper_estimates(Diagram.from_result(paper_run))
    assert np.max(np.abs(est.velocity.B)) < 1e-3
    # mirror images to the fits' convergence (the centre pulse's valley in c is flat late on)
    assert np.allclose(est.tracks.centre[:, ::-1], L - est.tracks.centre, atol=0.01,
                       equal_nan=True)
    assert est.tracks.reason == est.tracks.reason[::-1]


def test_bad_inputs():
    d = _gaussians(np.full((10, 1), 100.0), np.full((10, 1), 4.0))
    with pytest.raises(ValueError, match="window_mm"):
        track_pulses(d, window_mm=0)
    with pytest.raises(ValueError, match="diagram must be a Diagram"):
        track_pulses(np.zeros((3, 3)))
    tr = track_pulses(d)
    with pytest.raises(ValueError, match="velocity samples"):
        fit_velocity(tr)
    with pytest.raises(ValueError, match="n_A"):
        fit_velocity(tr, n_A=-1)
    with pytest.raises(ValueError, match=r"^window_h = \(0.5, 0.1\) is out of range: need "
                                         r"window_h\[0\] < window_h\[1\] \(h\)$"):
        estimate_diffusivity(tr, window_h=(0.5, 0.1))


def test_wide_pulses_35_mm_apart_are_not_called_merged():
    """usability-2 #14: pulses 35 mm apart with s = 12 mm were lost as "merged"."""
    n = 60
    t = T[:n]
    c = np.column_stack([146 + 15 * t, 194 - 15 * t])      # 48 mm apart, closing in
    s2 = (144 + 0 * t)[:, None]
    v = sum(np.exp(-(X[None, :] - c[:, p:p + 1]) ** 2 / (2 * s2)) for p in range(2))
    tr = track_pulses(Diagram(X, t, v), centres=c[0], background=False, window_mm=40)
    assert tr.reason == ("overlapping", "overlapping")
    assert re.search(r"overlapping: 3\d\.\d mm from pulse 1, widths s 1\d\.\d and 1\d\.\d mm, too "
                     "wide to fit apart", tr.summary())
    close = np.column_stack([170 - 0 * t, 180 + 0 * t])
    v = sum(np.exp(-(X[None, :] - close[:, p:p + 1]) ** 2 / (2 * 36)) for p in range(2))
    assert track_pulses(Diagram(X, t, v), centres=close[0], background=False).reason == \
        ("merged", "merged")


def _dark_pulses_on_white():
    c = np.tile([86.25, 172.5, 258.75], (T.size, 1))
    return 0.9 - 0.7 * _gaussians(c, np.full((T.size, 1), 9.0)).values


def test_messages_for_a_forgotten_invert_and_a_crop_with_the_frame():
    """usability-2 #13 and #4: misleading errors about velocity samples and centres."""
    dark = _dark_pulses_on_white()
    with pytest.raises(ValueError, match="no pulse could be tracked.*tracer bright.*--invert"):
        est = paper_estimates(Diagram(X, T, dark, kind="intensity"), inner=False,
                              background=True)
        raise AssertionError(f"tracked: {est.tracks.summary()}")
    framed = 1 - dark
    framed[0, :] = 0.0                       # the top spine (dark, so 0 after --invert)
    framed[:, 0] = 0.0
    with pytest.raises(ValueError, match="no pulse found in the first row: the first column "
                                         "is uniform.*axes frame.*row 0 is nearly uniform"):
        track_pulses(Diagram(X, T, framed, kind="intensity"))


def test_whole_paper_analysis_with_the_inner_layer_and_the_section(paper_run):
    """paper_estimates with a cross-section: inner velocities, both thickness routes, the
    inner pulses (truth: thickness 3.6 mm, v_x^i of Eq. 5, stripes moving with it)."""
    from mol_drum.analysis.cross_section import CrossSection
    from mol_drum.model.velocity import VelocityField

    scene = paper_run.scene
    est = paper_estimates(Diagram.from_result(paper_run), CrossSection.from_result(paper_run))
    vf = VelocityField(scene.geometry, scene.flow)
    assert est.inner.n_traces >= 2 and est.inner.v.size >= 20
    ratio = est.inner.v / vf.vx_inner(est.inner.x)
    assert 0.85 < np.median(ratio) < 1.05
    assert est.thickness_section.thickness == pytest.approx(3.6, abs=0.1)
    assert est.thickness_velocity.thickness == pytest.approx(3.6, abs=0.3)
    c = np.arange(1, 8) * L / 8
    for _ in range(5000):                  # Euler steps of 1 ms: the stripes move with v_x^i
        c = c + 1e-3 * vf.vx_inner(c)
    assert est.inner_pulses.x == pytest.approx(c, abs=0.5)
    text = est.summary()
    assert "cross-section" in text and "velocity ratio" in text and "strain-corrected" in text


def test_no_inner_trajectory_says_why():
    import dataclasses

    from mol_drum import Diffusion
    from mol_drum.analysis.inner import track_inner

    scene = dataclasses.replace(Scene.paper(), diffusion=Diffusion(surface_axial=400.0,
                                                                   surface_radial=400.0))
    d = Diagram.from_result(solve(scene, Grid(115, 6, 4)))
    d = d.with_values(d.values + 0.02 * np.random.default_rng(1).standard_normal(d.shape))
    inner = track_inner(d, track_pulses(d))
    assert inner.v.size == 0 and "high D" in inner.reason
