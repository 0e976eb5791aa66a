"""Physics and conservation of the method-of-lines solution."""

import numpy as np
import pytest

from mol_drum import SCHEMES, Diffusion, Grid, Observe, Pulses, Result, Scene, SurfaceFlow, solve
from mol_drum.verification.validate.cases.analytic import axial_scene


@pytest.mark.parametrize("seed", range(4))
def test_tracer_conserved_for_random_scenes_with_defaults(seed):
    rng = np.random.default_rng(100 + seed)
    scene = Scene(flow=SurfaceFlow(A=rng.normal(0, 15, 4), B=rng.normal(0, 5, 4)),
                  diffusion=Diffusion(*rng.uniform(0, 60, 2), *rng.uniform(0, 5, 2)),
                  initial=Pulses(count=int(rng.integers(1, 9)), width=rng.uniform(2, 20),
                                 edge=rng.uniform(0, 2)))
    grid = Grid(int(rng.integers(20, 120)), int(rng.integers(1, 8)), int(rng.integers(1, 8)))
    res = solve(scene, grid)
    assert res.mass.size == 601
    assert res.mass_drift <= 1e-10


def test_uniform_stays_uniform(tiny_grid):
    res = solve(Scene(initial=lambda r, x: 0.3 + 0 * r * x, duration=2.0), tiny_grid)
    assert np.max(np.abs(res.diagram - 0.3)) < 1e-9
    assert np.max(np.abs(res.final - 0.3)) < 1e-9


def test_pure_axial_diffusion_matches_cosine_decay():
    D, t = 40.0, 5.0
    scene = axial_scene(D, t)
    res = solve(scene, Grid(345, 2, 2), rtol=1e-8, atol=1e-11)
    exact = scene.initial.exact(res.x, D, t)
    # second order in dx: the discrete mode decays at (2/dx^2)(1 - cos(pi dx/L)) D
    assert np.max(np.abs(res.final - exact[None, :])) < 2e-5


def test_mirror_symmetry(grid_m):
    scene = Scene(flow=SurfaceFlow(A=(20, 6, 3, 1.5), B=(0,)), duration=2.0)
    assert scene.is_mirror_symmetric
    res = solve(scene, grid_m, rtol=1e-8, atol=1e-11)
    np.testing.assert_allclose(res.diagram, res.diagram[:, ::-1], atol=1e-7)
    np.testing.assert_allclose(res.final, res.final[:, ::-1], atol=1e-7)


def test_asymmetric_flow_breaks_mirror_symmetry(grid_m):
    """The symmetry test above can fail: with B != 0 the same check does."""
    scene = Scene(flow=SurfaceFlow(A=(20, 6, 3, 1.5), B=(5, 0, 0, 0)), duration=2.0)
    res = solve(scene, grid_m)
    assert np.max(np.abs(res.diagram - res.diagram[:, ::-1])) > 1e-2


def _self_convergence(scheme):
    """Volume-weighted L2 difference between successive refinements of a smooth problem."""
    scene = Scene(initial=lambda r, x: 0.5 + 0.4 * np.cos(np.pi * x / 345.0)
                  * np.cos(np.pi * (r - 20) / 20), diffusion=Diffusion(30, 30, 30, 30),
                  duration=1.0, observe=Observe(diagram_every=None))
    fields = []
    for k in range(4):
        grid = Grid(12 * 2**k, 4 * 2**k, 2 * 2**k)
        linear = SCHEMES[scheme].is_linear
        res = solve(scene, grid, scheme=scheme, integrator="expm" if linear else "cvode",
                    rtol=1e-10, atol=1e-12)
        fields.append((grid, res.final))
    errs = []
    for (g1, f1), (g2, f2) in zip(fields[:-1], fields[1:]):
        V2 = g2.build(scene.geometry).volumes
        V1 = g1.build(scene.geometry).volumes
        coarse = (f2 * V2).reshape(g1.n_r, 2, g1.nx, 2).sum((1, 3)) / V1
        errs.append(np.sqrt(np.sum((coarse - f1) ** 2 * V1) / V1.sum()))
    errs = np.array(errs)
    return np.log2(errs[:-1] / errs[1:])


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.slow
def test_refinement_order(scheme):
    order = SCHEMES[scheme].order
    rates = _self_convergence(scheme)
    assert rates[-1] > order - 0.15, rates
    assert rates[-1] < order + 0.5, rates


def test_keeps_only_what_observe_asks(tiny_grid):
    res = solve(Scene(duration=1.0, observe=Observe(diagram_every=None, snapshots=(0.5,),
                                                    mass=False)), tiny_grid)
    assert res.diagram.shape == (0, tiny_grid.nx)
    assert list(res.snapshots) == [0.5] and res.mass.size == 0


def test_result_fields(tiny_grid):
    res = solve(Scene.paper(), tiny_grid)
    assert isinstance(res, Result)
    assert res.diagram.shape == (601, 23) and res.diagram_times[-1] == pytest.approx(5.0)
    assert res.final.shape == (6, 23) and res.x.shape == (23,) and res.r.shape == (6,)
    for key in ("n", "bandwidth", "steps", "nfev", "njev", "wall_s"):
        assert key in res.stats
    assert res.stats["n"] == 138 and res.stats["bandwidth"] == (6, 6)
    assert "unknowns" in res.summary()


def test_upwind_is_bounded(tiny_grid):
    res = solve(Scene(initial=Pulses(edge=0.0)), tiny_grid)
    assert res.final.min() > -1e-6 and res.final.max() < 1 + 1e-6


def test_paper_scene_in_one_call_default_grid(paper_default_run):
    res = paper_default_run
    assert res.diagram.shape == (601, 600) and res.scheme == "rational3"
    assert res.mass_drift < 1e-10
