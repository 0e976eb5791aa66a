"""The paper's analysis says when it extrapolates (issue 27 item 5).

Eq. (3) across gaps without velocity samples, the velocity-ratio thickness on too few real
inner trajectories, and the figures that show both (Figs. 2a-c). The "trial" scene is the
usability trial's drum (five 6 mm pulses at L/6, 4 h): its pulses are lost at ~2 h, leaving
no surface sample between ~115 and ~230 mm apart from the centre pulse.
"""

import numpy as np
import pytest

from mol_drum import Diffusion, Geometry, Grid, Observe, Scene, SurfaceFlow, solve
from mol_drum.analysis import figures
from mol_drum.analysis.cli import estimates_dict
from mol_drum.analysis.diffusivity import paper_estimates
from mol_drum.analysis.inner import InnerTracks, thickness_from_velocities
from mol_drum.analysis.pulses import PulseTracks
from mol_drum.analysis.surface_flow import VelocityFit, eq3_basis, sample_gaps
from mol_drum.inverse import camera_diagram
from mol_drum.model.params import Pulses

L = 345.0


def test_sample_gaps_against_the_half_wavelengths():
    """Half-wavelengths for n_A = n_B = 4: A_k L/(2k) = 172.5, 86.25, 57.5, 43.1 mm; B_k
    L/(2k - 1) = 345, 115, 69, 49.3 mm; the walls count as samples."""
    dense = lambda a, b: np.linspace(a, b, 21)  # noqa: E731
    x = np.r_[np.linspace(30, 114, 17), 172.5, np.linspace(231, 315, 17)]
    gaps = sample_gaps(x, L, 4, 4)
    assert [(a, b) for a, b, _ in gaps] == [(114.0, 172.5), (172.5, 231.0)]
    assert gaps[0][2] == ("A_3", "A_4", "B_4")                   # 58.5 mm > 57.5, 49.3, 43.1
    narrow = np.r_[dense(30, 130), 174.0, dense(215, 315)]      # gaps of 44 and 41 mm
    assert sample_gaps(narrow, L, 4, 4) == ((130.0, 174.0, ("A_4",)),)
    assert sample_gaps(x, L, 2, 2) == ()                         # A_2 86 mm, B_2 115 mm
    walls = sample_gaps(dense(50, 295), L, 4, 4)                 # 50 mm from each wall
    assert [(a, b, f) for a, b, f in walls] == [(0.0, 50.0, ("A_4", "B_4")),
                                                 (295.0, 345.0, ("A_4", "B_4"))]


@pytest.fixture(scope="module")
def trial():
    scene = Scene(flow=SurfaceFlow(A=(24.0, 4.0, 3.0, 1.5), B=(-0.6, 0.4, 0.0, 0.31)),
                  diffusion=Diffusion(51.3, 51.3, 0.0, 0.0),
                  geometry=Geometry(surface_thickness=3.9), initial=Pulses(count=5, width=6.0),
                  duration=4.0, observe=Observe(diagram_every=1 / 120))
    run = solve(scene, Grid(230, 8, 6), scheme="vanleer")
    d = camera_diagram(run, blur_mm=0.8, offset=0.1, gain=0.82, noise=0.0073, seed=3)
    return d, paper_estimates(d, background=True)


def test_paper_estimates_flags_the_gaps_of_the_trial(trial):
    _, est = trial
    gaps = est.velocity.gaps
    assert est.velocity.extrapolated and len(gaps) == 2
    (a0, b0, f0), (a1, b1, f1) = gaps
    assert 105 < a0 < 120 and b0 == pytest.approx(172.5, abs=1.5) and "A_4" in f0
    assert a1 == pytest.approx(172.5, abs=1.5) and 225 < b1 < 240 and "A_4" in f1
    text = est.summary()
    assert text.count("Eq. (3) extrapolates across") == 2
    info = estimates_dict(est)["surface_flow"]["extrapolated_mm"]
    assert [g["x_mm"] for g in info] == [[a0, b0], [a1, b1]] and info[0]["free"] == list(f0)


def test_velocity_ratio_on_one_real_trajectory_is_unreliable(trial):
    """On the coarse trial record one trajectory is long and bright enough, the other is a
    fragment: the thickness is reported as unreliable, with no error bar."""
    _, est = trial
    t = est.thickness_velocity
    assert est.inner.n_traces >= 2 and est.inner.real().sum() == 1
    assert not t.reliable and t.n_real == 1 and np.isnan(t.stderr)
    line = next(ln for ln in est.summary().splitlines() if "velocity ratio" in ln)
    assert "unreliable" in line and "±" not in line
    info = estimates_dict(est)["thickness_mm"]["velocity_ratio"]
    assert info["reliable"] is False and info["stderr"] is None
    assert info["n_real_trajectories"] == 1 and any("unreliable" in w for w in info["warnings"])


def _fit(A=(20.0, 6.0), B=(0.0,)):
    z = np.zeros(len(A) + len(B))
    return VelocityFit(A=np.array(A), B=np.array(B), stderr_A=z[:len(A)], stderr_B=z[len(A):],
                       covariance=np.zeros((z.size, z.size)), x=np.linspace(20, 325, 50),
                       v=np.zeros(50), residual_rms=0.0, length=L)


def _inner(traces):
    """InnerTracks from (x positions of its samples, v, rows followed, contrast in noise sd)
    per trajectory; the curvature noise is 0.5."""
    n_t, noise = 200, 0.5
    centre = np.full((n_t, len(traces)), np.nan)
    height = np.full_like(centre, np.nan)
    xs, vs, which = [], [], []
    for p, (x, v, rows, contrast) in enumerate(traces):
        centre[n_t - rows:, p] = np.linspace(x[0], x[-1], rows)
        height[n_t - rows:, p] = contrast * noise
        xs.append(x)
        vs.append(v)
        which.append(np.full(len(x), p))
    tracks = PulseTracks(t=np.arange(n_t) / 120, centre=centre, variance=np.full_like(centre,
                         np.nan), amplitude=height, background=np.zeros_like(centre),
                         lost_at=np.full(len(traces), np.nan), reason=("",) * len(traces),
                         x_left=0.0, length=L, noise=noise)
    return InnerTracks(tracks, np.concatenate(xs), np.concatenate(vs),
                       trace=np.concatenate(which))


def test_real_trajectories_are_long_and_have_contrast():
    """rho = 0.3 on the real trajectories; a faint one (median contrast 5 < 6 noise sd) and a
    short one (one sample) carry wrong velocities and must not count or enter rho."""
    fit = _fit()
    vs = lambda x: eq3_basis(np.asarray(x), L, 2, 1) @ np.r_[fit.A, fit.B]  # noqa: E731
    good = lambda x: (np.asarray(x), -0.3 * vs(x), 150, 9.0)  # noqa: E731
    faint = (np.array([60.0, 70.0, 80.0]), np.array([40.0, 40.0, 40.0]), 150, 5.0)
    short = (np.array([300.0]), np.array([-40.0]), 30, 20.0)
    one = _inner([good([130.0, 135.0, 140.0]), faint, short])
    assert one.real().tolist() == [True, False, False]
    t1 = thickness_from_velocities(one, fit)
    assert not t1.reliable and t1.n_real == 1 and t1.n_traces == 3 and np.isnan(t1.stderr)
    assert t1.rho == pytest.approx(0.3, rel=1e-12)            # the faint, short ones left out
    two = _inner([good([130.0, 135.0, 140.0]), faint, short, good([205.0, 210.0])])
    t2 = thickness_from_velocities(two, fit)
    assert t2.reliable and t2.n_real == 2 and t2.rho == pytest.approx(0.3, rel=1e-12)
    rb = np.sqrt((40.0**2 + 0.3 * 20.0**2) / 1.3)
    assert t2.thickness == pytest.approx(40.0 - rb, rel=1e-12) and np.isfinite(t2.stderr)
    assert one.real(min_contrast=4.0).tolist() == [True, True, False]
    assert one.real(min_samples=1).tolist() == [True, False, True]
    with pytest.raises(ValueError, match="min_samples"):
        one.real(min_samples=0)


def test_fig2c_draws_eq3_dashed_where_it_extrapolates(trial):
    _, est = trial
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.subplots()
    figures.velocities(est.velocity, est.inner, est.thickness_velocity, ax=ax)
    (a0, b0, _), (a1, b1, _) = est.velocity.gaps
    dashed = next(ln for ln in ax.lines if "extrapolated" in ln.get_label())
    xd = dashed.get_xdata()[np.isfinite(dashed.get_ydata())]
    assert dashed.get_linestyle() == "--" and xd.min() == pytest.approx(a0)
    assert xd.max() == pytest.approx(b1)
    solid = next(ln for ln in ax.lines if ln.get_label() == "Eq. (3) fit")
    xs = np.asarray(solid.get_xdata())[np.isfinite(solid.get_ydata())]
    assert not np.any((xs > a0 + 1e-9) & (xs < b0 - 1e-9))
    eq5 = next(ln for ln in ax.lines if "Eq. (5)" in ln.get_label())
    assert "unreliable" in eq5.get_label()


def test_fig2b_keeps_each_pulse_and_shows_the_d_line(trial):
    _, est = trial
    f2 = figures.variances(est.tracks, est.diffusivity)
    main, zoom = f2.axes[:2]
    mean = next(ln for ln in main.lines if ln.get_label().startswith("mean"))
    first_loss = np.nanmin(est.tracks.lost_at) * 60
    assert mean.get_xdata().max() < first_loss                 # stops at the first loss
    assert np.max(np.abs(np.diff(mean.get_ydata()))) < 40      # no jump (was ~100 mm^2)
    per_pulse = [ln for ln in main.lines if ln.get_label().startswith("pulse")]
    assert len(per_pulse) == est.tracks.n_pulses
    centre = per_pulse[2].get_ydata()
    assert np.isfinite(centre[-1])                             # the pulse that stays is kept
    t0, t1 = est.diffusivity.window_h
    line = [ln for ln in zoom.lines if ln.get_gid() == "naive D"]
    assert line and line[0].get_xdata().min() == pytest.approx(t0 * 60, abs=0.6)
    assert zoom.get_xlim()[1] == pytest.approx(1.5 * t1 * 60)  # the window fills the zoom


def test_fig2a_draws_the_fits_over_the_data(trial):
    d, est = trial
    f3 = figures.pulse_profiles(d, est.tracks, 1)
    data = [ln for ln in f3.axes[0].lines if ln.get_marker() == "o"]
    fits = [ln for ln in f3.axes[0].lines if ln.get_marker() != "o"]
    assert len(data) == 4 and len(fits) == 4
    assert all(ln.get_linestyle() == "None" for ln in data)
    assert min(f.get_zorder() for f in fits) > max(p.get_zorder() for p in data)
