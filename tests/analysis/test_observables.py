"""The paper's observables against cases whose answer is known without the solver."""

import dataclasses

import numpy as np
import pytest

from mol_drum import Diffusion, Grid, Observe, Scene, SurfaceFlow, solve
from mol_drum.analysis import observables as ob


def _gauss(x, centres, sigma=3.0):
    return sum(np.exp(-0.5 * ((x - c) / sigma) ** 2) for c in centres)


def test_pulse_positions_of_constructed_profile():
    x = np.arange(0.5, 345.0, 1.0)            # cell centres of 1 mm cells
    centres = [40.0, 90.0, 140.0, 190.0]      # on cell faces: symmetric on the samples
    found = ob.pulse_positions(x, _gauss(x, centres))
    np.testing.assert_allclose(found, centres, rtol=0, atol=1e-9)
    assert ob.mean_spacing(found) == pytest.approx(50.0, abs=1e-9)


def test_pulse_positions_flat_and_single():
    x = np.linspace(0, 10, 11)
    assert ob.pulse_positions(x, np.ones(11)).size == 0
    assert np.isnan(ob.mean_spacing([3.0]))
    with pytest.raises(ValueError, match=r"^prominence = 1.5 is out of range: "
                                         r"need 0 < prominence < 1$"):
        ob.pulse_positions(x, x, prominence=1.5)


def test_low_pulses_between_tall_ones_are_found():
    """The thick-layer case of Fig. 1c: thin low pulses near the centre, tall ones outside;
    a threshold at half the global range would miss the low ones."""
    x = np.arange(0.5, 345.0, 1.0)
    centres = [40.0, 150.0, 170.0, 190.0, 300.0]
    heights = [1.0, 0.3, 0.3, 0.3, 1.0]
    profile = sum(h * np.exp(-0.5 * ((x - c) / 2.0) ** 2) for c, h in zip(centres, heights))
    np.testing.assert_allclose(ob.pulse_positions(x, profile), centres, rtol=0, atol=1e-9)
    edge = np.exp(-0.5 * ((x - 0.5) / 3.0) ** 2) + np.exp(-0.5 * ((x - 100.0) / 3.0) ** 2)
    assert ob.pulse_positions(x, edge).size == 2          # a pulse at the end wall counts


def _still_scene(**observe):
    """No flow, no diffusion: nothing moves, so every observable keeps its start value."""
    return Scene(flow=SurfaceFlow(A=(0.0,), B=(0.0,)),
                 diffusion=Diffusion(0.0, 0.0, 0.0, 0.0), duration=0.5,
                 observe=Observe(diagram_every=0.1, **observe))


def test_zero_flow_pulses_do_not_move():
    r = solve(_still_scene(), Grid(80, 3, 2))
    assert ob.inner_spacing_ratio(r) == pytest.approx(1.0, abs=1e-9)
    c = ob.surface_contrast(r)
    np.testing.assert_allclose(c, c[0], rtol=1e-9)
    assert np.isnan(ob.washout_half_time(r))


def test_inner_depth_average_is_area_weighted():
    r = solve(_still_scene(), Grid(80, 3, 2))
    field = np.zeros_like(r.final)
    field[0] = 1.0                             # only the innermost cell row holds tracer
    r.snapshots[max(r.snapshots)] = field
    g = r.scene.geometry
    faces = np.linspace(g.r_inner, g.r_boundary, 4)
    expected = (faces[1] ** 2 - faces[0] ** 2) / (faces[-1] ** 2 - faces[0] ** 2)
    np.testing.assert_allclose(ob.inner_depth_average(r), expected, rtol=1e-12)


def test_washout_half_time_interpolates():
    r = solve(_still_scene(), Grid(80, 3, 2))
    # contrast falling linearly from 1 at t = 0 to 0 at t = 0.5 h: half at 0.25 h
    t = r.diagram_times
    rows = np.outer(1 - t / 0.5, np.tile([1.0, -1.0], r.x.size // 2))
    r2 = dataclasses.replace(r, diagram=rows)
    assert ob.washout_half_time(r2) == pytest.approx(0.25, abs=1e-12)


def test_upwelling_share_of_uniform_row_is_the_zone_length():
    # v_x^s = A1 sin(2 pi x~): v_r^i(r_b) > 0 where cos(2 pi x~) > 0, the middle half
    scene = Scene(flow=SurfaceFlow(A=(20.0,), B=(0.0,)), duration=0.5,
                  observe=Observe(diagram_every=0.1))
    r = solve(scene, Grid(80, 3, 2))
    r2 = dataclasses.replace(r, diagram=np.ones_like(r.diagram))
    assert ob.upwelling_share(r2) == pytest.approx(0.5, abs=1e-12)
    assert ob.upwelling_share(r2, time=0.2) == pytest.approx(0.5, abs=1e-12)
    # tracer only over the middle half (the upwelling zone) or only outside it
    middle = np.abs(r.x / r.scene.geometry.length - 0.5) < 0.25
    r3 = dataclasses.replace(r, diagram=np.tile(middle.astype(float), (r.diagram.shape[0], 1)))
    assert ob.upwelling_share(r3) == 1.0
    r4 = dataclasses.replace(r, diagram=1.0 - r3.diagram)
    assert ob.upwelling_share(r4) == 0.0
    with pytest.raises(ValueError, match="diagram time"):
        ob.upwelling_share(r2, time=0.25)


def test_convection_narrows_the_inner_pulses():
    # the paper's Fig. 1c: after 5 h the bulk's pulses are closer than at the start
    r = solve(Scene(), Grid(172, 6, 4))
    ratio = ob.inner_spacing_ratio(r)
    assert 0.5 < ratio < 0.97


# ---------------------------------------------------------------- uniform_time
def _rows(t, dev, n_x=40):
    """A constructed diagram whose rows have mean 1 and max |phi - mean| = dev(t)."""
    shape = np.tile([1.0, -1.0], n_x // 2)
    return type("R", (), {"diagram": 1.0 + np.outer(dev, shape), "diagram_times": t})()


def test_uniform_time_of_a_cosine_diffusing_alone_is_the_analytic_one():
    """No flow, one D everywhere, phi0 = (1 + a cos(pi x / L)) / 2 uniform in r: the mode decays
    as exp(-k t), so max |phi - mean| / mean = a cos(pi dx / 2L) exp(-k t) at the cell
    centres and the wall is uniform to tol at ln(a cos(pi dx / 2L) / tol) / k. k is the
    finite-volume Laplacian's eigenvalue D (2/dx)^2 sin^2(pi dx / 2L) (k = D pi^2 / L^2 to
    1e-4 on 100 cells)."""
    from mol_drum import Geometry

    L, D, a, n = 100.0, 100.0, 0.5, 100
    scene = Scene(geometry=Geometry(length=L), flow=SurfaceFlow(A=(0.0,), B=(0.0,)),
                  diffusion=Diffusion(D, D, D, D), duration=40.0,
                  initial=lambda r, x: 0.5 * (1.0 + a * np.cos(np.pi * x / L)) + 0 * r,
                  observe=Observe(diagram_every=0.05, snapshots=()))
    r = solve(scene, Grid(n, 3, 2), rtol=1e-9, atol=1e-12)
    dx = L / n
    k = D * (2 / dx) ** 2 * np.sin(np.pi * dx / (2 * L)) ** 2
    for tol in (0.1, 0.02):
        expected = np.log(a * np.cos(np.pi * dx / (2 * L)) / tol) / k
        assert ob.uniform_time(r, tol) == pytest.approx(expected, rel=1e-5)
    assert ob.OBSERVABLES["uniform_time"].fn(r) == ob.uniform_time(r, 0.1)
    assert np.isnan(ob.uniform_time(r, 0.001))          # 63 h: not within the 40 h run


def test_uniform_time_is_the_last_crossing_interpolated():
    """dev falls below tol, rises again (the welling-up bump of the trial), then falls for
    good: the answer is the last crossing, linearly interpolated between its two rows."""
    t = np.arange(11) * 0.5
    dev = np.array([0.5, 0.3, 0.08, 0.06, 0.12, 0.2, 0.14, 0.09, 0.05, 0.03, 0.02])
    # last row above 0.1 is t = 3.0 (0.14), next 0.09: 3.0 + 0.5 * 0.04 / 0.05 = 3.4 h
    assert ob.uniform_time(_rows(t, dev), 0.1) == pytest.approx(3.4, abs=1e-12)
    assert ob.uniform_time(_rows(t, dev), 0.6) == 0.0           # uniform from the start
    dev[-1] = 0.11
    assert np.isnan(ob.uniform_time(_rows(t, dev), 0.1))        # not uniform at the end
    empty = _rows(t, dev)
    empty.diagram = np.zeros_like(empty.diagram)
    assert np.isnan(ob.uniform_time(empty, 0.1))                # no tracer at the wall
    with pytest.raises(ValueError, match="tol"):
        ob.uniform_time(_rows(t, dev), 0.0)
