"""The paper's observations: the two vortices (Fig. 3b), the inner pulse spacing (Fig. 1c),
surface pulses moving outwards (Figs. 2a/2c), upwelling near the centre and the blurred
trajectories towards the centre (Fig. 1b)."""

from __future__ import annotations

import numpy as np
from scipy import integrate

from ....analysis import observables
from ....analysis.diagram import Diagram
from ....analysis.pulses import track_pulses
from ....model.scene import Scene
from ....run.companion import from_below_scene
from .context import Context, InnerPulses, Row, StreamFunction, SurfaceDiagram, fmt

__all__ = ["paper_vortices", "paper_inner_spacing", "paper_surface_outward",
           "paper_upwelling", "paper_blurred"]


def paper_vortices(ctx: Context) -> Row:
    """psi: one counter-clockwise vortex in the left half, one clockwise in the right half."""
    scene = Scene.paper()
    g = scene.geometry
    x = np.linspace(0, g.length, 691)
    r = np.linspace(g.r_inner, g.r_outer, 201)
    psi = scene.velocity.psi(r[:, None], x[None, :])
    inner = psi[1:-1, 1:-1]
    xi = x[1:-1]
    left, right = inner[:, xi < g.length / 2], inner[:, xi > g.length / 2]
    # Circulation (mm^2/h) around each half, counter-clockwise (x right, r up).
    circ = [_circulation(scene, 0.0, g.length / 2), _circulation(scene, g.length / 2, g.length)]
    ccw_left = float(np.mean(left > 0))
    cw_right = float(np.mean(right < 0))
    value = min(circ[0], -circ[1])
    ctx.figures.psi = StreamFunction(x, r, psi)
    return Row("paper-vortices", value, "> 0 and one sign of psi per half",
               bool(value > 0 and ccw_left == 1.0 and cw_right == 1.0),
               f"circulation left {circ[0]:+.4g}, right {circ[1]:+.4g} mm^2/h; psi > 0 on "
               f"{ccw_left:.0%} of the left half, < 0 on {cw_right:.0%} of the right half")


def _circulation(scene, x0, x1, n=2001):
    g = scene.geometry
    v = scene.velocity
    x = np.linspace(x0, x1, n)
    r = np.linspace(g.r_inner, g.r_outer, n)
    trap = integrate.trapezoid
    bottom = trap(v.vx(np.full_like(x, g.r_inner), x), x)
    top = trap(v.vx(np.full_like(x, g.r_outer), x), x)
    right = trap(v.vr(r, np.full_like(r, x1)), r)
    left = trap(v.vr(r, np.full_like(r, x0)), r)
    return float(bottom + right - top - left)


def paper_inner_spacing(ctx: Context) -> Row:
    """The seven pulses of the inner layer at 5 h are narrower-spaced than initially."""
    scene = Scene.paper()
    grid = ctx.settings.paper_grid
    res = ctx.mol(scene, grid)
    row = observables.inner_depth_average(res)
    found = observables.pulse_positions(res.x, row)
    L = scene.geometry.length
    initial = L / (scene.initial.count + 1)
    ratio = observables.inner_spacing_ratio(res)
    ctx.figures.inner_pulses = InnerPulses(res.x, row, found,
                                           np.asarray(scene.initial.centres_mm(L)))
    return Row("paper-inner-spacing", ratio, "< 1 with 7 pulses",
               bool(found.size == scene.initial.count and ratio < 1),
               f"{found.size} pulses in the inner-layer depth average at 5 h, at "
               f"{fmt(found, '.0f')} mm; mean spacing {ratio * initial:.1f} mm vs "
               f"{initial:.1f} initially ({grid}, upwind)")


def paper_surface_outward(ctx: Context) -> Row:
    """Surface pulse centres (Gaussian fits of the diagram) move towards the nearer end wall."""
    scene = Scene.paper()
    res = ctx.mol(scene, ctx.settings.paper_grid)
    L = scene.geometry.length
    centres = scene.initial.centres_mm(L)
    t_track = 0.25
    tracks = track_pulses(Diagram.from_result(res).window(t=(0.0, t_track)), centres=centres,
                          window_mm=L / 16, background=False)
    track = tracks.centre[-1]
    moved = track - centres
    off = np.abs(centres - L / 2) > 1.0
    outward = moved[off] * np.sign(centres[off] - L / 2)
    value = float(outward.min())
    return Row("paper-surface-outward", value, "> 0 mm for every off-centre pulse",
               bool(value > 0),
               f"displacement of the surface pulse centres over {t_track} h: "
               f"{fmt(moved, '+.1f')} mm (centre pulse {moved[~off][0]:+.2f} mm)")


def paper_upwelling(ctx: Context) -> Row:
    """Tracer starting in the inner layer reaches the surface where v_r(r_b) > 0: near the
    centre."""
    base = Scene.paper()
    rb = base.geometry.r_boundary
    scene = from_below_scene(base, exclude_centre=False)
    res = ctx.mol(scene, ctx.settings.paper_grid)
    peak = res.diagram.max(axis=1)
    first = int(np.argmax(peak > 0.01))
    frac = observables.upwelling_share(res, res.diagram_times[first])
    zone = res.x[base.velocity.vr(np.full_like(res.x, rb), res.x) > 0]
    return Row("paper-upwelling", frac, ">= 0.8", bool(peak[first] > 0.01 and frac >= 0.8),
               f"the tracer that starts below first shows at the surface at "
               f"t = {res.diagram_times[first] * 60:.1f} min, {frac:.0%} of it in the "
               f"upwelling zone x = {zone.min():.0f}-{zone.max():.0f} mm (v_r(r_b) > 0); "
               f"surface peak {peak.max():.3f} over 5 h")


def paper_blurred(ctx: Context) -> Row:
    """Blurred trajectories: tracer exuding from below moves towards the centre on the surface."""
    base = Scene.paper()
    L = base.geometry.length
    scene = from_below_scene(base, exclude_centre=True)
    res = ctx.mol(scene, ctx.settings.paper_grid)
    x, D, t = res.x, res.diagram, res.diagram_times
    i1, i5 = int(np.argmin(np.abs(t - 1.0))), len(t) - 1
    moves = []
    for half in (x < L / 2, x > L / 2):
        a = x[half][D[i1, half].argmax()]
        b = x[half][D[i5, half].argmax()]
        moves.append(abs(a - L / 2) - abs(b - L / 2))
    ctx.figures.from_below = SurfaceDiagram(x, t, D, L)
    value = float(min(moves))
    return Row("paper-blurred-trajectories", value, "> 0 mm towards the centre",
               bool(value > 0),
               f"surface maximum of tracer from off-centre inner pulses moves {moves[0]:.1f} "
               f"(left) and {moves[1]:.1f} mm (right) towards the centre from 1 h to 5 h; "
               f"peak {D.max():.3f} (faint)")
