"""A run computes and keeps only what its scene needs (issue 5, item 6)."""

import tracemalloc

import numpy as np
import pytest

from mol_drum import SCHEMES, Diffusion, Grid, Observe, Pulses, Scene, SurfaceFlow, solve
from mol_drum.numerics.integrators import cvode


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.slow
def test_half_domain_equals_whole_drum(scheme, grid_m):
    scene = Scene(duration=2.0, observe=Observe(diagram_every=0.05, snapshots=(1.0, 2.0)))
    assert scene.is_mirror_symmetric
    grid = grid_m
    kw = dict(scheme=scheme, rtol=1e-9, atol=1e-12)
    half = solve(scene, grid, **kw)
    whole = solve(scene, grid, symmetry=False, **kw)
    assert half.stats["n"] * 2 == whole.stats["n"] and half.stats["domain"].startswith("half")
    np.testing.assert_allclose(half.x, whole.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(half.diagram, whole.diagram, rtol=0, atol=1e-7)
    for t in whole.snapshots:
        np.testing.assert_allclose(half.snapshots[t], whole.snapshots[t], rtol=0, atol=1e-7)
    np.testing.assert_allclose(half.mass, whole.mass, rtol=1e-12)


def test_half_domain_only_when_symmetric():
    asym = Scene(flow=SurfaceFlow(A=(20, 6), B=(3,)), duration=0.5)
    assert solve(asym, Grid(46, 3, 2)).stats["domain"] == "whole"
    shifted = Scene(initial=Pulses(count=2, centres=(100.0, 200.0)), duration=0.5)
    assert solve(shifted, Grid(46, 3, 2)).stats["domain"] == "whole"
    assert solve(Scene(duration=0.5), Grid(45, 3, 2)).stats["domain"] == "whole"  # odd nx
    with pytest.raises(ValueError, match="symmetry"):
        solve(asym, Grid(46, 3, 2), symmetry=True)


def test_no_diffusion_scene_does_not_pay_for_the_preconditioner(grid_m):
    res = solve(Scene(diffusion=Diffusion(0, 0, 0, 0), duration=1.0), grid_m)
    assert res.stats["preconditioned"] is False and res.stats["npsetup"] == 0
    res = solve(Scene(duration=1.0), grid_m)
    assert res.stats["preconditioned"] is True and res.stats["npsetup"] > 0


def _peak_bytes(observe):
    scene = Scene(observe=observe, duration=5.0)
    tracemalloc.start()
    res = solve(scene, Grid(344, 2, 2), symmetry=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak, res


@pytest.mark.slow
def test_memory_grows_only_by_the_diagram_rows(monkeypatch):
    # Runs whose samples fit in cvode.BLOCK_BYTES (16 MiB) are integrated in one CVODE call
    # that returns every sampled state (bounded, tests/numerics/test_block_sampling.py);
    # above that bound the states are not kept: here the bound is set below this run's
    # 6.6 MB of states.
    monkeypatch.setattr(cvode, "BLOCK_BYTES", 2**20)
    few_peak, few = _peak_bytes(Observe(diagram_every=0.1))
    many_peak, many = _peak_bytes(Observe(diagram_every=1 / 120))
    extra_rows = many.diagram.shape[0] - few.diagram.shape[0]
    row_bytes = (many.diagram.shape[1] + 1) * 8          # one diagram row + one tracer value
    state_bytes = many.stats["n"] * 8
    assert extra_rows == 550
    # A solver that kept every sampled state would add extra_rows * state_bytes (4x more).
    assert many_peak - few_peak < 1.5 * extra_rows * row_bytes + 200_000
    assert extra_rows * state_bytes > 3 * extra_rows * row_bytes


def test_unrequested_observables_are_not_computed(monkeypatch):
    import mol_drum.run.observers as obs

    calls = {"row": 0, "field": 0, "mass": 0}
    for name, key in (("surface_row", "row"), ("cross_section", "field"),
                      ("total_tracer", "mass")):
        original = getattr(obs, name)

        def counted(*a, _f=original, _k=key):
            calls[_k] += 1
            return _f(*a)

        monkeypatch.setattr(obs, name, counted)
    solve(Scene(duration=1.0, observe=Observe(diagram_every=None, snapshots=(0.5,),
                                              mass=False)), Grid(20, 2, 2))
    assert calls == {"row": 0, "field": 1, "mass": 0}
