"""Small runs integrated in one CVODE call give what sample-by-sample stepping gives, bit for
bit."""

import numpy as np
import pytest

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.numerics.integrators import IntegrationError, cvode
from mol_drum.numerics.integrators.base import sample_block
from mol_drum.numerics.operator import assemble
from mol_drum.run.observers import total_tracer, total_tracers
from mol_drum.run.progress import NoProgress

SCENE = Scene(duration=1.5, observe=Observe(diagram_every=1 / 60, snapshots=(0.5, 1.5)))

CASES = [
    dict(scheme="kappa"),
    dict(scheme="rational3", rtol=1e-6, atol=1e-9),
    dict(scheme="vanleer", symmetry=False),
    dict(scheme="weno3", integrator="cvode-band"),
    dict(scheme="upwind", integrator="cvode-gmres"),
    dict(scheme="koren", integrator="cvode", jtimes="dq"),
]


def _both(monkeypatch, grid=None, scene=SCENE, **kw):
    grid = Grid(46, 4, 3) if grid is None else grid
    used = []
    original = cvode.CVODEIntegrator._advance_all

    def spy(self, state, times, y0):
        block = original(self, state, times, y0)
        used.append(block is not None)
        return block

    monkeypatch.setattr(cvode.CVODEIntegrator, "_advance_all", spy)
    block = solve(scene, grid, **kw)
    monkeypatch.setattr(cvode, "BLOCK_BYTES", 0)
    stepped = solve(scene, grid, **kw)
    assert used == [True, False]
    return block, stepped


@pytest.mark.parametrize("kw", CASES, ids=lambda kw: "-".join(map(str, kw.values())))
def test_one_call_equals_sample_by_sample(monkeypatch, kw):
    block, stepped = _both(monkeypatch, **kw)
    np.testing.assert_array_equal(block.diagram, stepped.diagram)
    np.testing.assert_array_equal(block.mass, stepped.mass)
    assert block.snapshots.keys() == stepped.snapshots.keys() == {0.5, 1.5}
    for t in block.snapshots:
        np.testing.assert_array_equal(block.snapshots[t], stepped.snapshots[t])
    for key in ("steps", "nfev", "njev", "rhs_calls", "njtimes", "npsolve", "npsetup"):
        assert block.stats.get(key) == stepped.stats.get(key), key


def test_step_count_when_samples_are_sparse(monkeypatch):
    # two samples only: every step but the last is seen between them
    scene = Scene(duration=2.0, observe=Observe(diagram_every=None, mass=False, snapshots=None))
    block, stepped = _both(monkeypatch, scene=scene, scheme="kappa")
    assert block.stats["steps"] == stepped.stats["steps"] > 10
    for t in block.snapshots:
        np.testing.assert_array_equal(block.snapshots[t], stepped.snapshots[t])


def test_the_budget_of_steps_holds_in_one_call():
    with pytest.raises(IntegrationError, match="max_steps = 20"):
        solve(SCENE, Grid(46, 4, 3), max_steps=20)


def test_a_non_finite_row_stops_the_block_at_its_time():
    times = np.array([0.0, 0.5, 1.0, 1.5])
    ys = np.ones((4, 3))
    ys[2, 1] = np.nan
    seen = []
    with pytest.raises(IntegrationError, match="non-finite") as info:
        sample_block(times, ys[0], ys, lambda t, y: seen.append(t), NoProgress(), "x")
    assert info.value.t_reached == 1.0 and seen == []


def test_block_sums_are_the_row_sums_bit_for_bit():
    rng = np.random.default_rng(3)
    for n in (860, 8192, 8193, 20000):
        ys = rng.random((7, n))
        v = rng.random(n) * 10
        expected = [total_tracer(v, y) for y in ys]
        assert total_tracers(v, ys).tolist() == expected, n


def test_matvec_is_the_sparse_product_bit_for_bit():
    scene = Scene()
    mesh = Grid(60, 5, 4).build(scene.geometry)
    for scheme in ("kappa", "rational3"):
        op = assemble(mesh, scene, scheme)
        v = np.random.default_rng(0).standard_normal(op.n)
        out = np.full(op.n, np.nan)
        op.matvec(v, out)
        np.testing.assert_array_equal(out, op.A @ v)
        op.rhs(v, out)
        expected = op.A @ v + (op.correction(v) if op.correction else 0.0)
        np.testing.assert_array_equal(out, expected)
