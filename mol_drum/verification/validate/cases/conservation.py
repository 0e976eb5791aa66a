"""Tracer conservation: the method of lines to round-off; the baseline's drift order.

The finite-volume operator conserves ``int phi 2 pi r dr dx`` exactly (``volumes @ A = 0``);
the baseline (the paper's advective form) does not, and its drift is judged by the order at
which it falls under refinement.
"""

from __future__ import annotations

import numpy as np

from ....model.params import Diffusion, Pulses, SurfaceFlow
from ....model.scene import Scene
from ....numerics.grid import Grid
from .context import Context, DriftCurve, Row, fmt, observed_orders

__all__ = ["conservation", "baseline_drift_order", "baseline_drift_stall", "random_scene",
           "CONSERVATION_BOUND"]

#: Bound on the relative tracer drift of the method of lines over 5 h.
CONSERVATION_BOUND = 1e-10


def random_scene(rng) -> Scene:
    """A random flow, diffusion and pulse train (as in the conservation tests)."""
    return Scene(flow=SurfaceFlow(A=rng.normal(0, 15, 4), B=rng.normal(0, 5, 4)),
                 diffusion=Diffusion(*rng.uniform(0, 60, 2), *rng.uniform(0, 5, 2),
                                     interface=str(rng.choice(["harmonic", "arithmetic"]))),
                 initial=Pulses(count=int(rng.integers(1, 9)), width=rng.uniform(2, 20),
                                edge=rng.uniform(0, 2)))


def conservation(ctx: Context, scheme: str) -> Row:
    """Relative tracer drift over 5 h, paper scene and random scenes (MOL, bound 1e-10)."""
    s = ctx.settings
    rng = np.random.default_rng(2024)
    runs = [("paper", Scene.paper(), s.conservation_grid)]
    for i in range(s.random_scenes):
        grid = Grid(int(rng.integers(20, 120)), int(rng.integers(1, 8)),
                    int(rng.integers(1, 8)))
        runs.append((f"random{i}", random_scene(rng), grid))
    drifts = []
    for label, scene, grid in runs:
        res = ctx.mol(scene, grid, scheme)
        drifts.append(res.mass_drift)
        if label == "paper":
            ctx.figures.drift[f"MOL {scheme}"] = DriftCurve.of(res)
    worst = float(np.max(drifts))
    return Row(f"conservation[{scheme}]", worst, f"<= {CONSERVATION_BOUND:g}",
               bool(worst <= CONSERVATION_BOUND),
               f"max |M(t)-M(0)|/M(0) over 5 h: paper {drifts[0]:.2e}, "
               f"{len(drifts) - 1} random scenes max {max(drifts[1:], default=0):.2e}")


def baseline_drift_order(ctx: Context) -> Row:
    """Order at which the baseline's drift (advective form, not conservative) falls under
    refinement on equal layer spacings, Grid(69m, 9m, 2m)."""
    levels = ctx.settings.agreement_levels
    drifts = []
    for m in levels:
        res = ctx.fd(Scene.paper(), Grid(69 * m, 9 * m, 2 * m))
        drifts.append(res.mass_drift)
        ctx.figures.drift[f"baseline 69x(9+2) x{m}"] = DriftCurve.of(res)
    rates = observed_orders(drifts)
    return Row("baseline-drift-order[equal-spacing]", float(rates[-1]),
               "order >= 0.5 (expected 1)",
               bool(np.all(np.diff(drifts) < 0) and rates[-1] >= 0.5),
               f"drift over 5 h on Grid(69m, 9m, 2m), m={list(levels)}: {fmt(drifts)}; "
               f"orders {fmt(rates, '.2f')} (not conservative, by design)")


def baseline_drift_stall(ctx: Context) -> Row:
    """Reported, not judged: with unequal layer spacings (the default grid's 4:3 shape) the
    baseline's drift stalls."""
    levels = ctx.settings.stall_levels
    drifts = [ctx.fd(Scene.paper(), Grid(69 * m, 4 * m, 3 * m)).mass_drift for m in levels]
    rates = observed_orders(drifts)
    return Row("baseline-drift-order[unequal-spacing]", float(rates[-1]),
               "info: the order of the drift", True,
               f"drift on Grid(69m, 4m, 3m) (h_i/h_s = 3.4), m={list(levels)}: {fmt(drifts)}; "
               f"orders {fmt(rates, '.2f')}: the advective form across r_b weights upwelling "
               "inflow by 2h_s/(h_i+h_s) (see mol_drum.verification.baseline)", info=True)
