"""Agreement of the method of lines with the independent baseline on the paper scene."""

from __future__ import annotations

import numpy as np

from ....analysis.metrics import relative_l2
from ....model.scene import Scene
from ....numerics.grid import Grid
from ....numerics.schemes import SCHEMES
from .context import AgreementCurves, Context, Row, RunPair, fmt, observed_orders

__all__ = ["agreement"]


def agreement(ctx: Context, scheme: str) -> Row:
    """MOL vs baseline on the paper scene: diagram and 5 h cross-section, shrinking at order ~1.

    The baseline is first-order upwind. Against MOL upwind (the same order and the same
    upwinding) both the surface diagram and the whole 5 h section must converge together.
    Against a higher-order scheme the section's difference is the baseline's own error in
    the non-diffusive inner layer, where the 5 mm pulses stay sharp and first-order upwind
    converges at a fractional rate, so only the diagram (the diffusive surface, what the
    paper compares) is judged there and the section is reported.
    """
    levels = ctx.settings.agreement_levels
    scene = Scene.paper()
    diag, xsec = [], []
    for m in levels:
        grid = Grid(69 * m, 9 * m, 2 * m)
        mol, fd = ctx.mol(scene, grid, scheme), ctx.fd(scene, grid)
        diag.append(relative_l2(fd.diagram, mol.diagram))
        xsec.append(relative_l2(fd.final, mol.final, grid.build(scene.geometry).volumes))
        if scheme == "upwind" and m == levels[-1]:
            ctx.figures.finest_upwind = RunPair(mol, fd)
    ctx.figures.agreement[scheme] = AgreementCurves(
        tuple(scene.geometry.length / (69 * m) for m in levels), tuple(diag), tuple(xsec))
    rd, rx = observed_orders(diag), observed_orders(xsec)
    like_for_like = SCHEMES[scheme].order == 1
    judged = [(diag, rd)] + ([(xsec, rx)] if like_for_like else [])
    value = float(min(r[-1] for _, r in judged))
    shrinking = all(bool(np.all(np.diff(e) < 0)) for e, _ in judged)
    threshold = "order >= 0.5, diagram and section" if like_for_like else \
        "order >= 0.5, diagram (section: info)"
    return Row(f"agreement[{scheme}]", value, threshold, shrinking and value >= 0.5,
               f"rel. L2 MOL-baseline on Grid(69m, 9m, 2m), m={list(levels)}: diagram "
               f"{fmt(diag)} (orders {fmt(rd, '.2f')}), 5 h section {fmt(xsec)} "
               f"(orders {fmt(rx, '.2f')})")
