"""The sampling loop, written once in Integrator.integrate: a backend only steps."""

import numpy as np
import pytest

from mol_drum import IntegrationError, Observe, Scene, solve
from mol_drum.numerics.integrators.base import Integrator


class Frozen(Integrator):
    """A backend that never moves (phi stays phi_0), poisoned after ``bad_after`` samples."""

    name = "frozen"

    def __init__(self, bad_after=None):
        self.bad_after = bad_after

    def _start(self, op, times, y0, rtol, atol):
        return {"y": y0.copy(), "calls": []}

    def _advance(self, state, t):
        state["calls"].append(t)
        if self.bad_after is not None and len(state["calls"]) > self.bad_after:
            state["y"][0] = np.nan
        return state["y"]

    def _stats(self, state):
        return {"steps": len(state["calls"]), "nfev": 0, "njev": 0}


@pytest.fixture
def frozen(monkeypatch):
    """Frozen registered as "frozen", the way a backend is added."""
    from mol_drum.numerics.integrators import INTEGRATORS, IntegratorSpec

    monkeypatch.setitem(INTEGRATORS, "frozen", IntegratorSpec(Frozen))
    return "frozen"


def test_backend_with_only_start_advance_stats_fulfils_the_contract(tiny_grid, frozen):
    scene = Scene(duration=0.5, observe=Observe(diagram_every=0.1, snapshots=(0.25, 0.5)))
    res = solve(scene, tiny_grid, integrator=frozen)
    assert res.stats["steps"] == 6               # 0.1 ... 0.5 and the snapshot at 0.25
    np.testing.assert_array_equal(res.diagram, np.repeat(res.diagram[:1], 6, axis=0))
    assert sorted(res.snapshots) == [0.25, 0.5]


def test_non_finite_state_is_refused_with_the_time(tiny_grid, frozen):
    with pytest.raises(IntegrationError, match="frozen returned non-finite") as info:
        solve(Scene(duration=0.5), tiny_grid, integrator=frozen, bad_after=3)
    assert info.value.t_reached == pytest.approx(4 / 120)     # the 4th sample after t = 0


def test_a_backend_must_implement_the_three_steps():
    class Half(Integrator):
        def _start(self, op, times, y0, rtol, atol):
            return None

    with pytest.raises(TypeError, match="_advance"):
        Half()
