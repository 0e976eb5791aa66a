"""Reading D back from the surface diagram by Gaussian fits, as the paper does (Fig. 2b).

The fits and the variance slope are the public ones of :mod:`mol_drum.analysis`
(:func:`~mol_drum.analysis.pulses.track_pulses`,
:func:`~mol_drum.analysis.diffusivity.estimate_diffusivity`): the check is their first user.
"""

from __future__ import annotations

import numpy as np

from ....analysis.diagram import Diagram
from ....analysis.diffusivity import estimate_diffusivity
from ....analysis.pulses import track_pulses
from ....model.scene import Scene
from .context import NO_FLOW, Context, Readback, Row

__all__ = ["diffusion_readback", "READBACK_WINDOW_H", "READBACK_TOL"]

#: Sample times (h) whose rows are fitted: after the top-hat start has rounded off, before
#: neighbouring pulses overlap.
READBACK_WINDOW_H = (3 / 60, 26 / 60)
#: Allowed relative error of the D read back.
READBACK_TOL = 0.03


def diffusion_readback(ctx: Context) -> Row:
    """No flow: Gaussian fits of the surface diagram's pulses, slope of variance / 2 = D_x^s."""
    scene = Scene(flow=NO_FLOW, duration=0.5)
    res = ctx.mol(scene, ctx.settings.readback_grid)
    L = scene.geometry.length
    centres = scene.initial.centres_mm(L)
    tracks = track_pulses(Diagram.from_result(res), centres=centres, window_mm=L / 16,
                          background=False)
    estimate = estimate_diffusivity(tracks, window_h=READBACK_WINDOW_H)
    D_fit = estimate.naive
    D = scene.diffusion.surface_axial
    err = abs(D_fit - D) / D
    t0, t1 = READBACK_WINDOW_H
    sel = (tracks.t >= t0 - 1e-12) & (tracks.t <= t1 + 1e-12)
    var = tracks.variance[sel]
    slope, icpt = np.polyfit(tracks.t[sel], var.mean(axis=1), 1)
    ctx.figures.readback = Readback(tracks.t[sel], var, float(slope), float(icpt), D)
    return Row("diffusion-readback", err, f"<= {READBACK_TOL:g}", bool(err <= READBACK_TOL),
               f"D = slope/2 = {D_fit:.2f} (standard error {estimate.naive_stderr:.1g}) "
               "mm^2/h from "
               f"{int(sel.sum())} rows {t0 * 60:.0f}-{t1 * 60:.0f} min x {len(centres)} "
               f"pulses, vs D_x^s = {D:g} ({ctx.settings.readback_grid}, no flow)")
