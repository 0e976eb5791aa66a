"""The paper's figures as matplotlib Figures (mm, h), for notebooks and for ``run``.

Each function takes a :class:`~mol_drum.result.Result` (or, for the flow figures, a
:class:`~mol_drum.scene.Scene`) and returns a new :class:`matplotlib.figure.Figure`, built
without pyplot: no global state is touched, any backend (Agg included) can save it, and a
notebook shows it when it is the cell's value. matplotlib is imported only when a figure is
drawn, so ``import mol_drum`` stays light.

=====================  ==================================================================
function               figure
=====================  ==================================================================
velocity_profiles      Fig. 2c: v_x^s(x) and v_x^i(x)
radial_velocity        Fig. 3a: v_r^i(x, r = r_b)
streamlines            Fig. 3b: streamlines (contours of psi) over a heat map of |v|
diagram                Figs. 1b/4a: phi at the outer wall, x across, time downward
cross_section          Figs. 1c/4b: phi(r, x) at a snapshot (the end), r stretched 2.8x
tracer_drift           (M(t) - M(0)) / M(0) of the total tracer M
=====================  ==================================================================

Grey scales follow the camera: coloured particles (phi = 1) are dark.
"""

from __future__ import annotations

import numpy as np

from ..run.result import Result
from ..model.scene import Scene

__all__ = ["velocity_profiles", "radial_velocity", "streamlines", "diagram",
           "cross_section", "tracer_drift", "scene_label", "R_STRETCH"]

#: Vertical (r) stretch of the cross-section figures, as in the paper (Figs. 1c, 3b, 4b).
R_STRETCH = 2.8

_WIDTH_IN = 7.0     # figure width (inches) of every figure


def velocity_profiles(source, name: str | None = None, n_points: int = 701):
    """Fig. 2c: axial velocity in the surface and inner layers against x.

    Parameters
    ----------
    source : Result or Scene
    name : str, optional
        Scene name for the title (default :func:`scene_label`).
    n_points : int
        Evaluation points along x.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, _ = _split(source)
    v = scene.velocity
    x = np.linspace(0.0, scene.geometry.length, n_points)
    fig, ax = _figure(3.6)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(x, v.vx_surface(x), color="C3", lw=1.8, label=r"surface layer $v_x^s$")
    ax.plot(x, v.vx_inner(x), color="C0", lw=1.8, ls="--", label=r"inner layer $v_x^i$")
    ax.set_xlim(0.0, scene.geometry.length)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"axial velocity $v_x$ (mm/h)")
    ax.legend(frameon=False)
    _title(fig, "Axial velocity profiles (Fig. 2c)", scene, name,
           f"$v_x^i = {v.inner_ratio:.3f}\\, v_x^s$ (zero net axial flux)")
    return fig


def radial_velocity(source, name: str | None = None, n_points: int = 701):
    """Fig. 3a: radial velocity of the inner layer at the layer boundary, v_r^i(x, r_b).

    Parameters
    ----------
    source : Result or Scene
    name : str, optional
    n_points : int

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..model.velocity import velocity_profiles as profiles

    scene, _ = _split(source)
    x = np.linspace(0.0, scene.geometry.length, n_points)
    vr = profiles(scene, x)["vr_inner_at_rb"]
    fig, ax = _figure(3.6)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(x, vr, color="C2", lw=1.8)
    ax.set_xlim(0.0, scene.geometry.length)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"radial velocity $v_r^i(x, r_b)$ (mm/h)")
    _title(fig, "Radial velocity at the layer boundary (Fig. 3a)", scene, name,
           f"$r_b$ = {scene.geometry.r_boundary:g} mm; $v_r > 0$: outward, into the "
           "surface layer")
    return fig


def streamlines(source, name: str | None = None, n_lines: int = 8, n_x: int = 521,
                n_r: int = 241):
    """Fig. 3b: streamlines (contours of psi) over a heat map of the speed |v| (mm/h).

    The r axis is stretched :data:`R_STRETCH` times. Arrows show the sense of the flow.

    Parameters
    ----------
    source : Result or Scene
    name : str, optional
    n_lines : int
        Streamlines per vortex (equally spaced values of psi: equal volume flux between
        neighbouring lines).
    n_x, n_r : int
        Evaluation points along x and r.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, _ = _split(source)
    g, v = scene.geometry, scene.velocity
    x = np.linspace(0.0, g.length, n_x)
    r = np.unique(np.r_[np.linspace(g.r_inner, g.r_outer, n_r),
                        g.r_boundary * (1 - 1e-9), g.r_boundary * (1 + 1e-9)])
    R, X = np.meshgrid(r, x, indexing="ij")
    vx, vr = v.vx(R, X), v.vr(R, X)
    speed = np.hypot(vx, vr)
    psi = v.psi(R, X)
    fig, ax, cax = _stretched_figure(g)
    mesh = ax.pcolormesh(x, r, speed, cmap="viridis", shading="nearest", rasterized=True)
    bound = np.max(np.abs(psi))
    if bound > 0:
        levels = np.linspace(-bound, bound, 2 * n_lines + 1)[1:-1]
        levels = levels[np.abs(levels) > 1e-9 * bound]
        ax.contour(x, r, psi, levels=levels, colors="white", linewidths=0.7,
                   linestyles="solid")
        _arrows(ax, v, g)
    ax.axhline(g.r_boundary, color="white", lw=0.6, ls=":")
    _stretch(ax, g)
    fig.colorbar(mesh, cax=cax, label=r"speed $|v|$ (mm/h)")
    _title(fig, "Streamlines over the speed (Fig. 3b)", scene, name,
           rf"contours of $\psi$; $r$ stretched {R_STRETCH:g}$\times$; "
           rf"dotted: $r_b$ = {g.r_boundary:g} mm")
    return fig


def diagram(result: Result, name: str | None = None):
    """Figs. 1b/4a: the spatio-temporal diagram, phi at the outer wall over the whole run.

    x runs across, time downward; grey scale as the camera (coloured = dark).

    Parameters
    ----------
    result : Result
    name : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, result = _split(result, need_result="diagram")
    if not result.diagram.size:
        raise ValueError("this run kept no diagram (Observe(diagram_every=None))")
    t = result.diagram_times
    t_edges = np.r_[t[0], 0.5 * (t[1:] + t[:-1]), t[-1]] if t.size > 1 else np.r_[t, t + 1]
    fig, ax = _figure(5.6)
    img = ax.pcolormesh(result.x_faces, t_edges, result.diagram, cmap="gray_r", vmin=0.0,
                        vmax=1.0, shading="flat", rasterized=True)
    ax.set_ylim(t_edges[-1], t_edges[0])
    ax.set_xlim(0.0, scene.geometry.length)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"time $t$ (h)")
    fig.colorbar(img, ax=ax, label=r"tracer $\phi$ at the outer wall", pad=0.02)
    _title(fig, "Spatio-temporal diagram of the surface (Figs. 1b, 4a)", scene, name,
           _run_line(result))
    return fig


def cross_section(result: Result, name: str | None = None, t: float | None = None):
    """Figs. 1c/4b: phi(r, x) at snapshot time ``t`` (default the last), r stretched 2.8x.

    Parameters
    ----------
    result : Result
    name : str, optional
    t : float, optional
        A snapshot time (h) of ``result``; default the last.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, result = _split(result, need_result="cross_section")
    if not result.snapshots:
        raise ValueError("this run kept no snapshot (Observe(snapshots=()))")
    t = max(result.snapshots) if t is None else float(t)
    if t not in result.snapshots:
        raise ValueError(f"t = {t!r} h is not a snapshot time; kept: {sorted(result.snapshots)}")
    g = scene.geometry
    fig, ax, cax = _stretched_figure(g)
    img = ax.pcolormesh(result.x_faces, result.r_faces, result.snapshots[t], cmap="gray_r",
                        vmin=0.0, vmax=1.0, shading="flat", rasterized=True)
    ax.axhline(g.r_boundary, color="C1", lw=0.8, ls="--")
    _stretch(ax, g)
    fig.colorbar(img, cax=cax, label=r"tracer $\phi$")
    _title(fig, f"Cross-section at t = {t:g} h (Figs. 1c, 4b)", scene, name,
           rf"$r$ stretched {R_STRETCH:g}$\times$; dashed: $r_b$ = {g.r_boundary:g} mm; "
           + _run_line(result))
    return fig


def tracer_drift(result: Result, name: str | None = None):
    """Relative drift of the total tracer M(t) = int phi 2 pi r dr dx against time.

    Parameters
    ----------
    result : Result
    name : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, result = _split(result, need_result="tracer_drift")
    if not result.mass.size:
        raise ValueError("this run kept no tracer record (Observe(mass=False))")
    m0 = result.mass[0]
    drift = result.drift_curve if m0 != 0 else result.mass - m0
    fig, ax = _figure(3.6)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(result.mass_times, drift, color="C0", lw=0.8, marker="." if drift.size < 50
            else None)
    eps = np.finfo(float).eps
    ax.axhspan(-eps, eps, color="C2", alpha=0.15, lw=0, label="±1 machine epsilon")
    ax.set_xlim(result.mass_times[0], result.mass_times[-1] if result.mass_times.size > 1
                else result.mass_times[0] + 1)
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useMathText=True)
    ax.set_xlabel(r"time $t$ (h)")
    ax.set_ylabel(r"$(M(t) - M(0))\,/\,M(0)$" if m0 != 0 else r"$M(t) - M(0)$ (mm$^3$)")
    ax.legend(frameon=False, loc="upper left")
    _title(fig, "Total tracer drift", scene, name,
           f"M(0) = {m0:.6g} mm$^3$, max |drift| = {result.mass_drift:.2e}")
    return fig


def scene_label(scene: Scene, name: str | None = None) -> str:
    """The name used in titles: ``name`` if given, else "paper" for Scene.paper()."""
    if name:
        return name
    return "paper" if scene == Scene.paper() else "custom"


def _split(source, need_result: str | None = None):
    if isinstance(source, Result):
        return source.scene, source
    if isinstance(source, Scene):
        if need_result:
            raise ValueError(f"{need_result} needs a Result (a solved run), got a Scene")
        return source, None
    raise ValueError(f"expected a Result or a Scene, got {type(source).__name__}")


def _figure(height_in: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(_WIDTH_IN, height_in), layout="constrained")
    return fig, fig.add_subplot()


def _stretched_figure(g):
    """Figure, axes and colour-bar axes for an (x, r) panel with r stretched R_STRETCH
    times, laid out by hand so that the figure fits the panel (margins in inches)."""
    from matplotlib.figure import Figure

    left, right, bottom, top, bar, gap = 0.75, 1.0, 0.55, 0.54, 0.13, 0.12
    width = _WIDTH_IN - left - right
    height = width * R_STRETCH * (g.r_outer - g.r_inner) / g.length
    height = min(max(height, 0.6), 6.0)     # set_aspect narrows the panel beyond these
    fig_h = height + bottom + top
    fig = Figure(figsize=(_WIDTH_IN, fig_h))
    ax = fig.add_axes((left / _WIDTH_IN, bottom / fig_h, width / _WIDTH_IN, height / fig_h))
    cax = fig.add_axes(((left + width + gap) / _WIDTH_IN, bottom / fig_h, bar / _WIDTH_IN,
                        height / fig_h))
    return fig, ax, cax


def _stretch(ax, g):
    ax.set_xlim(0.0, g.length)
    ax.set_ylim(g.r_inner, g.r_outer)
    ax.set_aspect(R_STRETCH, anchor="W")
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"radius $r$ (mm)")


def _arrows(ax, v, g):
    """Unit arrows (in the stretched picture) showing the sense of the flow."""
    x = g.length * np.array([0.06, 0.25, 0.44, 0.56, 0.75, 0.94])
    r = np.array([g.r_inner + 0.5 * (g.r_boundary - g.r_inner),
                  0.5 * (g.r_boundary + g.r_outer)])
    R, X = np.meshgrid(r, x, indexing="ij")
    u, w = v.vx(R, X), R_STRETCH * v.vr(R, X)
    norm = np.hypot(u, w)
    keep = norm > 1e-12 * max(norm.max(), 1e-300)
    ax.quiver(X[keep], R[keep], (u / np.where(keep, norm, 1))[keep],
              (w / np.where(keep, norm, 1))[keep], angles="uv", color="white",
              pivot="middle", scale=40, width=0.004, headwidth=4, headlength=4)


def _title(fig, what: str, scene: Scene, name: str | None, detail: str = ""):
    text = f"{what} · scene “{scene_label(scene, name)}”"
    if fig.get_layout_engine() is None:          # laid out by hand: pin to the top edge
        fig.suptitle(text, fontsize=11, y=1 - 0.08 / fig.get_figheight(), va="top")
    else:
        fig.suptitle(text, fontsize=11)
    if detail:
        fig.axes[0].set_title(detail, fontsize=8.5, color="0.3")


def _run_line(result: Result) -> str:
    g = result.grid
    return (f"grid {g.nx}×({g.n_inner}+{g.n_surface}), {result.scheme} advection, "
            f"rtol {result.rtol:g}")
