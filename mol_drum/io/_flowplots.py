"""The flow figures of the paper (Figs. 2c, 3a, 3b), re-exported by :mod:`mol_drum.io.plot`
(see there for the style keywords ``ax``, ``cmap``, ``norm``, ``title``)."""

from __future__ import annotations

import numpy as np

from .figures import (
    FLOW_PARTS,
    R_STRETCH,
    add_colorbar,
    boundary_line,
    canvas,
    scene_label,
    set_stretch,
    set_title,
    split,
    stretched,
)

__all__ = ["velocity_profiles", "radial_velocity", "streamlines"]


def velocity_profiles(source, name: str | None = None, n_points: int = 701, *, data=None,
                      data_label: str = "measured", ax=None, title=None):
    """Fig. 2c: axial velocity in the surface and inner layers against x.

    Parameters
    ----------
    source : Result or Scene
    name : str, optional
        Scene name for the title (see :func:`scene_label`).
    n_points : int
        Evaluation points along x.
    data : (x, v) of array_like, optional
        Measured points to overlay: positions (mm) and velocities (mm/h), e.g. the pulse
        velocities the paper plots in Fig. 2c.
    data_label : str
        Legend entry of ``data``.
    ax, title
        See the module docstring.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..model.params import SurfaceFlow

    scene, _ = split(source)
    v = scene.velocity
    x = np.linspace(0.0, scene.geometry.length, n_points)
    fig, ax, own = canvas(ax, 3.6)
    ax.axhline(0.0, color="0.6", lw=0.8)
    note = " (illustrative coefficients)" if scene.flow == SurfaceFlow() else ""
    ax.plot(x, v.vx_surface(x), color="C3", lw=1.8, label=rf"surface layer $v_x^s${note}")
    ax.plot(x, v.vx_inner(x), color="C0", lw=1.8, ls="--",
            label=rf"inner layer $v_x^i = {v.inner_ratio:.3f}\, v_x^s$")
    if data is not None:
        xd, vd = _points(data)
        ax.plot(xd, vd, "o", color="k", mfc="none", ms=5, label=data_label)
    ax.set_xlim(0.0, scene.geometry.length)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"axial velocity $v_x$ (mm/h)")
    ax.legend(frameon=False, fontsize=8)
    set_title(fig, ax, own, title,
              f"Axial velocity profiles (Fig. 2c) · {scene_label(scene, name, FLOW_PARTS)}")
    return fig


def radial_velocity(source, name: str | None = None, n_points: int = 701, *, ax=None,
                    title=None):
    """Fig. 3a: radial velocity of the inner layer at the layer boundary, v_r^i(x, r_b).

    The upwelling zone v_r > 0, where tracer of the inner layer rises into the surface layer
    (near the centre for the paper's flow), is shaded.

    Parameters
    ----------
    source : Result or Scene
    name : str, optional
    n_points : int
    ax, title
        See the module docstring.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..model.velocity import velocity_profiles as profiles

    scene, _ = split(source)
    x = np.linspace(0.0, scene.geometry.length, n_points)
    vr = profiles(scene, x)["vr_inner_at_rb"]
    fig, ax, own = canvas(ax, 3.6)
    ax.axhline(0.0, color="0.6", lw=0.8)
    up = vr > 0
    if up.any():
        ax.fill_between(x, 0.0, vr, where=up, color="C1", alpha=0.3, lw=0, interpolate=True,
                        label=r"upwelling $v_r > 0$ (tracer rises)")
    ax.plot(x, vr, color="C2", lw=1.8, label=r"$v_r^i(x, r_b)$, $r_b$ = "
            f"{scene.geometry.r_boundary:g} mm")
    ax.set_xlim(0.0, scene.geometry.length)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"radial velocity $v_r^i(x, r_b)$ (mm/h)")
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    set_title(fig, ax, own, title, "Radial velocity at the layer boundary (Fig. 3a) · "
              + scene_label(scene, name, FLOW_PARTS))
    return fig


def streamlines(source, name: str | None = None, n_lines: int = 8, n_x: int = 521,
                n_r: int = 241, *, ax=None, cmap: str = "viridis", norm=None, title=None):
    """Fig. 3b: streamlines (contours of psi) over a heat map of the speed |v| (mm/h).

    The r axis is stretched :data:`R_STRETCH` times. Arrows show the sense of the flow and
    each vortex is labelled with its sense as seen in the figure (x to the right, r up):
    where the surface flows towards x = 0 (v_x^s < 0) the vortex turns counter-clockwise.

    Parameters
    ----------
    source : Result or Scene
    name : str, optional
    n_lines : int
        Streamlines per vortex (equally spaced values of psi: equal volume flux between
        neighbouring lines).
    n_x, n_r : int
        Evaluation points along x and r.
    ax, cmap, norm, title
        See the module docstring; ``norm`` applies to the speed (default linear).

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, _ = split(source)
    g, v = scene.geometry, scene.velocity
    x = np.linspace(0.0, g.length, n_x)
    r = np.unique(np.r_[np.linspace(g.r_inner, g.r_outer, n_r),
                        g.r_boundary * (1 - 1e-9), g.r_boundary * (1 + 1e-9)])
    R, X = np.meshgrid(r, x, indexing="ij")
    speed = np.hypot(v.vx(R, X), v.vr(R, X))
    psi = v.psi(R, X)
    fig, (ax,), cax, own = stretched(g, ax)
    mesh = ax.pcolormesh(x, r, speed, cmap=cmap, norm=norm, shading="nearest",
                         rasterized=True)
    bound = np.max(np.abs(psi))
    if bound > 0:
        levels = np.linspace(-bound, bound, 2 * n_lines + 1)[1:-1]
        levels = levels[np.abs(levels) > 1e-9 * bound]
        ax.contour(x, r, psi, levels=levels, colors="white", linewidths=0.7,
                   linestyles="solid")
        _arrows(ax, v, g)
        _vortex_labels(ax, v, g)
    boundary_line(ax, g.r_boundary)
    set_stretch(ax, g)
    add_colorbar(fig, mesh, cax, ax, r"speed $|v|$ (mm/h)")
    set_title(fig, ax, own, title,
              f"Streamlines over the speed (Fig. 3b) · {scene_label(scene, name, FLOW_PARTS)}")
    return fig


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


def _vortex_labels(ax, v, g, n: int = 2001, min_share: float = 0.08):
    """Label each vortex (an x-interval where v_x^s keeps its sign) with its sense."""
    import matplotlib.patheffects as pe

    x = np.linspace(0.0, g.length, n)
    vs = v.vx_surface(x)
    sign = np.sign(np.where(np.abs(vs) > 1e-9 * np.abs(vs).max(), vs, 0.0))
    cuts = np.flatnonzero(np.diff(sign) != 0) + 1
    for seg in np.split(np.arange(n), cuts):
        if sign[seg[0]] == 0 or seg.size < min_share * n:
            continue
        xc = 0.5 * (x[seg[0]] + x[seg[-1]])
        text = "counter-clockwise ↺" if sign[seg[0]] < 0 else "↻ clockwise"
        ax.text(xc, g.r_inner + 0.2 * (g.r_boundary - g.r_inner), text, color="white",
                ha="center", va="center", fontsize=9, zorder=4,
                path_effects=[pe.withStroke(linewidth=2, foreground="black")])


def _points(data):
    try:
        xd, vd = (np.asarray(a, dtype=float).ravel() for a in data)
    except (TypeError, ValueError):
        raise ValueError("data must be a pair (x, v) of equal-length arrays (mm, mm/h)") \
            from None
    if xd.shape != vd.shape:
        raise ValueError(f"data must be a pair (x, v) of equal-length arrays, got lengths "
                         f"{xd.size} and {vd.size}")
    return xd, vd
