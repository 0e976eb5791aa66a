"""The explicit finite-difference baseline (issue 3): stability, exactness on simple fields,
analytic decay, the Result it returns."""

import numpy as np
import pytest

from mol_drum import Diffusion, Grid, Observe, Pulses, Result, Scene, SurfaceFlow
from mol_drum.verification import baseline
from mol_drum.verification.baseline import _Stepper, stability_limits, stencil
from mol_drum.verification.validate.cases.analytic import axial_scene, radial_scene

NO_FLOW = SurfaceFlow(A=(0,), B=(0,))
L = 345.0


def test_stability_limits_match_hand_formulas():
    D, grid = 40.0, Grid(30, 2, 2)
    scene = Scene(flow=NO_FLOW, diffusion=Diffusion(D, 0, D, 0))
    lim = stability_limits(stencil(grid.build(scene.geometry), scene))
    dx = L / 30
    assert lim["diffusive"] == pytest.approx(dx**2 / (2 * D), rel=1e-12)
    assert lim["cfl"] == np.inf and lim["combined"] == lim["diffusive"]

    flow = Scene(diffusion=Diffusion(0, 0, 0, 0))
    mesh = grid.build(flow.geometry)
    lim = stability_limits(stencil(mesh, flow))
    r, x = mesh.r_centres[None, :], mesh.x_centres[:, None]
    vx, vr = flow.velocity.vx(r, x), flow.velocity.vr(r, x)
    hr = np.diff(mesh.r_centres)
    # Interior nodes only (the wall nodes lose their through-wall coefficient).
    rate = np.abs(vx[1:-1, 1:-1]) / dx + np.where(vr[1:-1, 1:-1] > 0,
                                                  vr[1:-1, 1:-1] / hr[None, :-1],
                                                  -vr[1:-1, 1:-1] / hr[None, 1:])
    assert lim["cfl"] <= 1 / rate.max() * (1 + 1e-12)
    assert lim["diffusive"] == np.inf and lim["combined"] == lim["cfl"]


def test_combined_limit_is_below_both_and_is_sharp(grid_m):
    scene = Scene.paper()
    mesh = grid_m.build(scene.geometry)
    coef = stencil(mesh, scene)
    lim = stability_limits(coef)
    assert lim["combined"] <= min(lim["cfl"], lim["diffusive"])
    # A checkerboard is the most unstable mode: within the limit it cannot grow, above it does.
    k, j = np.meshgrid(np.arange(mesh.n_x), np.arange(mesh.n_r), indexing="ij")
    checker = np.where((k + j) % 2 == 0, 1.0, -1.0)
    for factor, grows in ((1.0, False), (1.5, True)):
        phi = checker.copy()
        step = _Stepper(coef)
        for _ in range(200):
            step.step(phi, factor * lim["combined"])
        assert (np.abs(phi).max() > 10) == grows, factor


def test_dt_above_limit_raises_with_the_limit(grid_m):
    scene = Scene(duration=0.1, observe=Observe(diagram_every=0.05))
    grid = grid_m
    res = baseline.solve(scene, grid)
    limit = res.stats["dt_limit_h"]["combined"]
    assert res.stats["dt_h"] == pytest.approx(0.9 * limit)
    baseline.solve(scene, grid, dt=limit)                 # at the limit: allowed
    with pytest.raises(ValueError, match=f"stability limit {limit:.6g} h"):
        baseline.solve(scene, grid, dt=1.01 * limit)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="dt"):
            baseline.solve(scene, grid, dt=bad)
    with pytest.raises(ValueError, match="safety"):
        baseline.solve(scene, grid, safety=1.5)


def test_too_many_steps_raise_before_running(grid_m):
    with pytest.raises(ValueError, match="max_steps = 100"):
        baseline.solve(Scene.paper(), grid_m, max_steps=100)


def test_uniform_stays_uniform_with_flow_and_diffusion(grid_m):
    scene = Scene(initial=lambda r, x: 0.3 + 0 * r * x, duration=1.0,
                  diffusion=Diffusion(30, 30, 5, 5, interface="arithmetic"),
                  flow=SurfaceFlow(A=(20, 6), B=(4, 1)))
    res = baseline.solve(scene, grid_m)
    assert np.max(np.abs(res.diagram - 0.3)) < 1e-14
    assert np.max(np.abs(res.final - 0.3)) < 1e-14


def _axial_error(nx, D=40.0, t=5.0):
    scene = axial_scene(D, t)
    res = baseline.solve(scene, Grid(nx, 1, 1))
    return np.max(np.abs(res.final - scene.initial.exact(res.x, D, t)[None, :]))


def test_pure_axial_diffusion_matches_cosine_mode_at_second_order():
    errors = np.array([_axial_error(nx) for nx in (23, 46, 92)])
    rates = np.log2(errors[:-1] / errors[1:])
    assert errors[-1] < 2e-6
    assert np.all(rates > 1.85), rates


def test_radial_diffusion_with_the_1_over_r_term_matches_bessel_mode():
    """Decay rate of the first no-flux radial mode of the annulus, D k^2: fails without 1/r."""
    D, t = 30.0, 1.0
    scene = radial_scene(D, t)
    mode = scene.initial
    assert 0.1 < mode.k < 0.2          # the root for r_i = 20, r_s = 40 mm
    res = baseline.solve(scene, Grid(1, 32, 8))
    assert np.max(np.abs(res.final[:, 0] - mode.exact(res.r, D, t))) < 2e-4


def test_bounded_and_mirror_symmetric_for_sharp_pulses():
    scene = Scene(initial=Pulses(edge=0.0), duration=1.0, observe=Observe(diagram_every=0.1))
    assert scene.is_mirror_symmetric
    res = baseline.solve(scene, Grid(92, 4, 3))
    assert res.diagram.min() >= 0.0 and res.diagram.max() <= 1.0
    assert res.final.min() >= 0.0 and res.final.max() <= 1.0
    np.testing.assert_allclose(res.diagram, res.diagram[:, ::-1], atol=1e-12)
    np.testing.assert_allclose(res.final, res.final[:, ::-1], atol=1e-12)


def test_result_fields_and_stats(grid_m):
    scene = Scene(duration=0.5, observe=Observe(diagram_every=1 / 120, snapshots=(0.25, 0.5)))
    grid = grid_m
    res = baseline.solve(scene, grid)
    assert isinstance(res, Result)
    mesh = grid.build(scene.geometry)
    np.testing.assert_array_equal(res.x, mesh.x_centres)
    np.testing.assert_array_equal(res.r, mesh.r_centres)
    np.testing.assert_array_equal(res.diagram_times, scene.observe.diagram_times(0.5))
    assert res.diagram.shape == (61, 46) and not np.isnan(res.diagram).any()
    assert sorted(res.snapshots) == [0.25, 0.5] and res.final.shape == (7, 46)
    assert res.mass.shape == (61,)
    s = res.stats
    for key in ("n", "dt_h", "dt_limit_h", "steps", "wall_s", "mass_drift", "nfev"):
        assert key in s, key
    assert set(s["dt_limit_h"]) == {"cfl", "diffusive", "combined"}
    # Every sample interval of 30 s takes ceil(interval / dt) steps, the last one shortened.
    assert s["steps"] == 60 * int(np.ceil((1 / 120) / s["dt_h"]))
    assert s["mass_drift"] == res.mass_drift and s["n"] == 322
    # The advective form is not conservative: the drift is reported, and it is not round-off.
    assert 1e-8 < res.mass_drift < 0.2


def test_mass_drift_is_first_order_on_equal_layer_spacing():
    """Honest drift: on radial nodes equally spaced in both layers (9:2 cells, 1.82 vs 1.80 mm)
    it falls at first order with refinement; it is not round-off."""
    scene = Scene(initial=lambda r, x: 0.5 + 0.4 * np.cos(2 * np.pi * x / L)
                  * np.cos(np.pi * (r - 20) / 20), duration=1.0,
                  observe=Observe(diagram_every=0.1))
    drifts = np.array([baseline.solve(scene, Grid(46 * m, 9 * m, 2 * m)).mass_drift
                       for m in (1, 2, 4)])
    assert np.all(drifts > 1e-5)
    rates = np.log2(drifts[:-1] / drifts[1:])
    assert rates[-1] > 0.8, (drifts, rates)


def test_mass_drift_does_not_vanish_when_layer_spacings_differ():
    """The advective form across r_b weights the inflow into the surface layer by
    2 h_s / (h_i + h_s): with h_i / h_s fixed at 2.28 the drift stalls instead of shrinking
    (documented in the module; the validation suite uses equal spacings)."""
    scene = Scene(initial=lambda r, x: 0.5 + 0.4 * np.cos(2 * np.pi * x / L)
                  * np.cos(np.pi * (r - 20) / 20), duration=1.0,
                  observe=Observe(diagram_every=0.1))
    drifts = [baseline.solve(scene, Grid(23 * m, 2 * m, m)).mass_drift for m in (4, 8)]
    assert drifts[1] > 0.9 * drifts[0]
