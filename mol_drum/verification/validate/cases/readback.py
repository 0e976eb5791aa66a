"""Reading D back from the surface diagram by Gaussian fits, as the paper does (Fig. 2b).

:func:`fit_pulses` also tracks the surface pulses of :func:`paper_surface_outward
<mol_drum.verification.validate.cases.paper.paper_surface_outward>`; both move to the public
pulse tracker of :mod:`mol_drum.analysis` when it lands.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import curve_fit

from ....model.scene import Scene
from .context import NO_FLOW, Context, Readback, Row

__all__ = ["fit_pulses", "diffusion_readback", "READBACK_WINDOW_H", "READBACK_TOL"]

#: Sample times (h) whose rows are fitted: after the top-hat start has rounded off, before
#: neighbouring pulses overlap.
READBACK_WINDOW_H = (3 / 60, 26 / 60)
#: Allowed relative error of the D read back.
READBACK_TOL = 0.03


def _gauss(x, a, c, var):
    return a * np.exp(-(x - c) ** 2 / (2 * var))


def fit_pulses(x, row, centres, half_window):
    """Gaussian fit a exp(-(x - c)^2 / (2 var)) of each pulse of a diagram row.

    Parameters
    ----------
    x, row : ndarray, shape (n_x,)
        Positions (mm) and the diagram row.
    centres : sequence of float
        First guesses of the pulse centres (mm).
    half_window : float
        Each pulse is fitted on |x - guess| < half_window (mm).

    Returns
    -------
    ndarray, shape (n_pulses, 3)
        (a, c mm, var mm^2) per pulse.
    """
    out = []
    for c0 in centres:
        w = np.abs(x - c0) < half_window
        p, _ = curve_fit(_gauss, x[w], row[w], p0=(max(row[w].max(), 1e-6), c0, 10.0),
                         maxfev=5000)
        out.append(p)
    return np.array(out)


def diffusion_readback(ctx: Context) -> Row:
    """No flow: Gaussian fits of the surface diagram's pulses, slope of variance / 2 = D_x^s."""
    scene = Scene(flow=NO_FLOW, duration=0.5)
    res = ctx.mol(scene, ctx.settings.readback_grid)
    L = scene.geometry.length
    centres = scene.initial.centres_mm(L)
    t0, t1 = READBACK_WINDOW_H
    sel = np.where((res.diagram_times >= t0 - 1e-12) & (res.diagram_times <= t1 + 1e-12))[0]
    var = np.array([fit_pulses(res.x, res.diagram[i], centres, L / 16)[:, 2] for i in sel])
    slope, icpt = np.polyfit(res.diagram_times[sel], var.mean(axis=1), 1)
    D_fit = 0.5 * slope
    D = scene.diffusion.surface_axial
    err = abs(D_fit - D) / D
    ctx.figures.readback = Readback(res.diagram_times[sel], var, float(slope), float(icpt), D)
    return Row("diffusion-readback", err, f"<= {READBACK_TOL:g}", bool(err <= READBACK_TOL),
               f"D = slope/2 = {D_fit:.2f} mm^2/h from {len(sel)} rows "
               f"{t0 * 60:.0f}-{t1 * 60:.0f} min x {len(centres)} pulses, vs D_x^s = {D:g} "
               f"({ctx.settings.readback_grid}, no flow)")
