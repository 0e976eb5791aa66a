"""The paper's analysis figures drawn from data (Figs. 2a, 2b, 2c; Fig. 1c beside 4b).

They compose like :mod:`mol_drum.io.plot`: each takes ``ax=`` (draw into that Axes and return
its Figure), ``title=`` (None: the default, False: none, a string) and returns a
:class:`matplotlib.figure.Figure` built without pyplot. The images (:func:`diagram_tracks`,
:func:`sections`) return the mappable too, ``(fig, mappable)``, for a shared colour bar.
"""

from __future__ import annotations

import numpy as np

from ..io.figures import R_STRETCH, boundary_line, canvas, set_title, time_edges
from .surface_flow import eq3_basis

__all__ = ["pulse_profiles", "variances", "velocities", "diagram_tracks", "sections"]


def pulse_profiles(diagram, tracks, pulse: int = 1, times_min=(3, 11, 19, 26), *, ax=None,
                   title=None):
    """Fig. 2a: one pulse's intensity at chosen times (min), with its Gaussian fits (dashed).

    ``pulse`` counts from the left (the paper shows the second, 1); a time whose row is not
    tracked is drawn without a fit.
    """
    if not 0 <= pulse < tracks.n_pulses:
        raise ValueError(f"pulse = {pulse!r} is out of range: need 0..{tracks.n_pulses - 1}")
    fig, ax, own = canvas(ax, 3.6)
    import matplotlib

    cmap = matplotlib.colormaps["Blues_r"]
    c0 = tracks.centre[0, pulse]
    near = np.abs(diagram.x - c0) < 40
    for k, tm in enumerate(times_min):
        i = int(np.argmin(np.abs(diagram.t - tm / 60)))
        col = cmap(0.15 + 0.6 * k / max(1, len(times_min) - 1))
        ax.plot(diagram.x[near], diagram.values[i, near], color=col, lw=1.2,
                label=f"t = {diagram.t[i] * 60:.0f} min")
        a, c, v, b = (tracks.amplitude[i, pulse], tracks.centre[i, pulse],
                      tracks.variance[i, pulse], tracks.background[i, pulse])
        if np.isfinite(c):
            xs = diagram.x[near]
            ax.plot(xs, a * np.exp(-(xs - c) ** 2 / (2 * v)) + (b if np.isfinite(b) else 0),
                    color=col, ls="--", lw=0.9)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel("intensity (tracer bright)")
    ax.legend(fontsize=8, frameon=False)
    set_title(fig, ax, own, title, f"Pulse {pulse + 1} from the left with Gaussian fits (Fig. 2a)")
    return fig


def variances(tracks, diffusivity, *, ax=None, title=None):
    """Fig. 2b: the variance of every pulse against time (light), their mean (dark), and the
    line of the naive D over the estimate's window."""
    fig, ax, own = canvas(ax, 3.6)
    t = tracks.t
    for p in range(tracks.n_pulses):
        ax.plot(t * 60, tracks.variance[:, p], color="#9ecae1", lw=0.8)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(tracks.variance, axis=1)
    ax.plot(t * 60, mean, color="#08306b", lw=1.8, label="mean of the pulses")
    t0, t1 = diffusivity.window_h
    w = (t >= t0) & (t <= t1) & np.isfinite(mean)
    if w.any():
        tt = t[w]
        base = float(np.mean(mean[w] - 2 * diffusivity.naive * tt))
        ax.plot(tt * 60, base + 2 * diffusivity.naive * tt, color="k", ls="--", lw=1,
                label=f"2 D t, D = {diffusivity.naive:.1f} mm$^2$/h (naive)")
    ax.set_xlabel("time $t$ (min)")
    ax.set_ylabel(r"variance $s^2$ (mm$^2$)")
    ax.legend(fontsize=8, frameon=False)
    set_title(fig, ax, own, title, "Pulse variances (Fig. 2b)")
    return fig


def velocities(velocity, inner=None, thickness=None, *, r_inner=20.0, r_outer=40.0, ax=None,
               title=None):
    """Fig. 2c: surface (o) and inner (*) velocity samples, the Eq. (3) fit (solid) and the
    Eq. (5) inner line (dashed) for ``thickness`` (mm; a number or an estimate with a
    ``thickness`` attribute)."""
    fig, ax, own = canvas(ax, 3.8)
    L = velocity.length
    x = np.linspace(0, L, 400)
    left = 0.0 if inner is None or inner.tracks is None else inner.tracks.x_left
    vs = eq3_basis(x + left, L, velocity.A.size, velocity.B.size, left) \
        @ np.r_[velocity.A, velocity.B]
    ax.plot(velocity.x, velocity.v, "o", ms=3, mfc="none", color="C0", label="surface")
    ax.plot(x + left, vs, color="C0", lw=1.5, label="Eq. (3) fit")
    if inner is not None and inner.v.size:
        ax.plot(inner.x, inner.v, "*", ms=5, color="C3", label="inner (blurred trajectories)")
    if thickness is not None:
        h = float(getattr(thickness, "thickness", thickness))
        rb = r_outer - h
        rho = (r_outer**2 - rb**2) / (rb**2 - r_inner**2)
        ax.plot(x + left, -rho * vs, color="C3", ls="--", lw=1.2,
                label=f"Eq. (5), thickness {h:.2f} mm")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"axial velocity $v_x$ (mm/h)")
    ax.legend(fontsize=8, frameon=False)
    set_title(fig, ax, own, title, "Axial velocities, surface and inner (Fig. 2c)")
    return fig


def diagram_tracks(diagram, tracks=None, inner=None, *, ax=None, title=None, cmap="gray"):
    """The diagram as built (values as read, time downward) with the surface tracks and the
    inner trajectories drawn over it. Returns ``(fig, mappable)``."""
    fig, ax, own = canvas(ax, 5.6)
    te = time_edges(diagram.t)
    vals = np.where(diagram.valid, diagram.values, np.nan)
    m = ax.pcolormesh(diagram.x_edges, te, vals, cmap=cmap, shading="flat", rasterized=True)
    if tracks is not None:
        for p in range(tracks.n_pulses):
            ax.plot(tracks.centre[:, p], tracks.t, color="C1", lw=0.9)
    if inner is not None and inner.tracks is not None:
        for p in range(inner.tracks.n_pulses):
            ax.plot(inner.tracks.centre[:, p], inner.tracks.t, color="C3", lw=0.9, ls="--")
    ax.set_ylim(te[-1], te[0])
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"time $t$ (h)")
    set_title(fig, ax, own, title, "Diagram with surface tracks (solid) and inner "
              "trajectories (dashed)")
    return fig, m


def sections(measured, model=None, r_b=None, *, ax=None, title=None, cmap="gray_r"):
    """The measured cross-section (Fig. 1c) above a model's (Fig. 4b), r stretched 2.8x, the
    boundary ``r_b`` (mm; a number or an estimate with ``r_b``) marked on both. ``ax`` is one
    Axes (measured only) or a pair. Returns ``(fig, mappable)``."""
    panels = [measured] + ([model] if model is not None else [])
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.0, 0.6 + 1.4 * len(panels)), layout="constrained")
        axes, own = list(fig.subplots(len(panels), 1, squeeze=False)[:, 0]), True
    else:
        axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
        if len(axes) != len(panels):
            raise ValueError(f"ax must be {len(panels)} Axes for {len(panels)} panel(s)")
        fig, own = axes[0].get_figure(), False
    rb = None if r_b is None else float(getattr(r_b, "r_b", r_b))
    m = None
    for a, cs in zip(axes, panels):
        vals = np.where(cs.valid, cs.values, np.nan)
        m = a.pcolormesh(cs.x_edges, cs.r_edges, vals, cmap=cmap, shading="flat",
                         rasterized=True, vmin=0, vmax=1 if cs.kind == "model" else None)
        a.set_aspect(R_STRETCH)
        a.set_ylabel(r"$r$ (mm)")
        a.set_title(f"{'measured' if cs.kind == 'photo' else 'model'}, t = {cs.t_h:g} h",
                    fontsize=9)
        if rb is not None:
            boundary_line(a, rb)
    axes[-1].set_xlabel(r"axial position $x$ (mm)")
    set_title(fig, axes[0], own, title, "Cross-sections, measured (Fig. 1c) and model (Fig. 4b),"
              " r stretched 2.8x" if model is not None else "Cross-section (Fig. 1c), r "
              "stretched 2.8x")
    return fig, m
