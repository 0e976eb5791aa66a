"""The paper's analysis figures drawn from data (Figs. 2a, 2b, 2c; Fig. 1c beside 4b).

They compose like :mod:`mol_drum.io.plot`: each takes ``ax=`` (draw into that Axes and return
its Figure), ``title=`` (None: the default, False: none, a string) and returns a
:class:`matplotlib.figure.Figure` built without pyplot. The images (:func:`diagram_tracks`,
:func:`sections`) return the mappable too, ``(fig, mappable)``, for a shared colour bar.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._checks import require_number
from ..io.figures import R_STRETCH, WIDTH_IN, boundary_line, canvas, set_title, time_edges
from .surface_flow import eq3_basis

__all__ = ["pulse_profiles", "variances", "velocities", "diagram_tracks", "sections"]


def pulse_profiles(diagram, tracks, pulse: int = 1, times_min=(3, 11, 19, 26), *, ax=None,
                   title=None):
    """Fig. 2a: one pulse's intensity at chosen times (min), with its Gaussian fits.

    The data are drawn as dots and each fit as a solid line of the same colour with a white
    edge above them, so the fits stay visible where they lie on the data. ``pulse`` counts
    from the left (the paper shows the second, 1); a time whose row is not tracked is drawn
    without a fit.
    """
    pulse = require_number("pulse", pulse, 0, tracks.n_pulses - 1, integer=True)
    fig, ax, own = canvas(ax, 3.6)
    import matplotlib
    from matplotlib import patheffects

    cmap = matplotlib.colormaps["viridis"]
    edge = [patheffects.Stroke(linewidth=3.2, foreground="white"), patheffects.Normal()]
    c0 = tracks.centre[0, pulse]
    near = np.abs(diagram.x - c0) < 40
    xs = diagram.x[near]
    fine = np.linspace(xs[0], xs[-1], 8 * xs.size) if xs.size > 1 else xs
    for k, tm in enumerate(times_min):
        i = int(np.argmin(np.abs(diagram.t - tm / 60)))
        col = cmap(0.8 * k / max(1, len(times_min) - 1))
        ax.plot(xs, diagram.values[i, near], "o", ms=3.2, color=col, alpha=0.6, mec="none",
                label=f"t = {diagram.t[i] * 60:.0f} min")
        a, c, v, b = (tracks.amplitude[i, pulse], tracks.centre[i, pulse],
                      tracks.variance[i, pulse], tracks.background[i, pulse])
        if np.isfinite(c):
            ax.plot(fine, a * np.exp(-(fine - c) ** 2 / (2 * v)) + (b if np.isfinite(b) else 0),
                    color=col, lw=1.6, path_effects=edge, zorder=3)
    from matplotlib.lines import Line2D

    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel("intensity (tracer bright)")
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles + [Line2D([], [], color="0.3", lw=1.6)], labels + ["Gaussian fits"],
              fontsize=8, frameon=False)
    set_title(fig, ax, own, title, f"Pulse {pulse + 1} from the left with Gaussian fits (Fig. 2a)")
    return fig


def variances(tracks, diffusivity, *, ax=None, title=None):
    """Fig. 2b: the variance of every pulse against time, their mean while all of them are
    tracked, and the line of the naive D over the estimate's window, drawn again zoomed on
    that window (a panel on the right; an inset when ``ax`` is given).

    Each pulse keeps its own curve to the row where it is lost; the mean stops at the first
    loss (a mean over fewer pulses would jump, as from 150 to 50 mm^2 when four of five
    merged on one record).
    """
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(WIDTH_IN, 4.0), layout="constrained")
        ax, zoom = fig.subplots(1, 2, width_ratios=(2.2, 1))
        own = True
    else:
        fig, ax, own = canvas(ax, 3.6)
        zoom = ax.inset_axes([0.6, 0.45, 0.37, 0.45])
    t, var = tracks.t, tracks.variance
    t0, t1 = diffusivity.window_h
    tracked = np.isfinite(var)
    every = tracked.all(axis=1)
    upto = t.size if every.all() else int(np.argmin(every))        # the first loss
    import matplotlib

    shade = matplotlib.colormaps["viridis"]
    for a in (ax, zoom):
        for p in range(tracks.n_pulses):
            a.plot(t * 60, var[:, p], color=shade(0.9 * p / max(1, tracks.n_pulses - 1)),
                   lw=0.8, alpha=0.8,
                   label=f"pulse {p + 1}" if a is ax and tracks.n_pulses <= 8 else None)
        a.plot(t[:upto] * 60, var[:upto].mean(axis=1), color="k", lw=1.6,
               label=f"mean of the {tracks.n_pulses} pulses while all are tracked"
               if a is ax else None)
    w = (t >= t0) & (t <= t1) & tracked.any(axis=1)
    if w.any() and np.isfinite(diffusivity.naive):
        tt = t[w]
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            base = float(np.nanmedian(np.nanmean(var[w] - 2 * diffusivity.naive * tt[:, None],
                                                 axis=1)))
        for a in (ax, zoom):
            a.plot(tt * 60, base + 2 * diffusivity.naive * tt, color="C3", ls="--", lw=2.0,
                   zorder=5, gid="naive D", label=f"2 D t over {t0 * 60:g}-{t1 * 60:g} min, D = "
                   f"{diffusivity.naive:.1f} mm$^2$/h (naive)" if a is ax else None)
        near = tracked & (t <= 1.5 * t1)[:, None]
        zoom.set_xlim(0, 1.5 * t1 * 60)
        zoom.set_ylim(0, 1.05 * float(np.max(var[near], initial=1.0)))
    zoom.tick_params(labelsize=7 if not own else 8)
    zoom.set_title("the fitted window", fontsize=7 if not own else 9)
    if own:
        zoom.set_xlabel("time $t$ (min)")
    ax.set_xlabel("time $t$ (min)")
    ax.set_ylabel(r"variance $s^2$ (mm$^2$)")
    if own:
        fig.legend(fontsize=7, frameon=False, loc="outside lower center", ncols=4)
    else:
        ax.legend(fontsize=7, frameon=False, loc="upper left")
    set_title(fig, ax, own, title, "Pulse variances (Fig. 2b)")
    return fig


def velocities(velocity, inner=None, thickness=None, *, r_inner=20.0, r_outer=40.0, ax=None,
               title=None):
    """Fig. 2c: surface (o) and inner (*) velocity samples, the Eq. (3) fit (solid where
    samples support it, dashed across the gaps where it extrapolates,
    ``VelocityFit.gaps``) and the Eq. (5) inner line
    for ``thickness`` (mm; a number or an estimate with a ``thickness`` attribute; grey and
    marked unreliable for a velocity-ratio estimate that is not ``reliable``)."""
    fig, ax, own = canvas(ax, 3.8)
    L = velocity.length
    left = 0.0 if inner is None or inner.tracks is None else inner.tracks.x_left
    x = np.unique(np.r_[np.linspace(0, L, 400) + left,
                        [e for g in velocity.gaps for e in g[:2]]])
    vs = eq3_basis(x, L, velocity.A.size, velocity.B.size, left) @ np.r_[velocity.A, velocity.B]
    gap, inside = np.zeros(x.size, bool), np.zeros(x.size, bool)
    for a, b, _ in velocity.gaps:               # the two pieces meet at the gap's ends
        gap |= (x >= a) & (x <= b)
        inside |= (x > a) & (x < b)
    ax.plot(velocity.x, velocity.v, "o", ms=3, mfc="none", color="C0", label="surface")
    ax.plot(x, np.where(inside, np.nan, vs), color="C0", lw=1.5, label="Eq. (3) fit")
    if gap.any():
        ax.plot(x, np.where(gap, vs, np.nan), color="C0", lw=1.2, ls="--",
                label="Eq. (3), extrapolated (no samples)")
    if inner is not None and inner.v.size:
        ax.plot(inner.x, inner.v, "*", ms=5, color="C3", label="inner (blurred trajectories)")
    if thickness is not None:
        h = float(getattr(thickness, "thickness", thickness))
        sure = getattr(thickness, "reliable", True)
        rb = r_outer - h
        rho = (r_outer**2 - rb**2) / (rb**2 - r_inner**2)
        ax.plot(x, -rho * vs, color="C3" if sure else "0.55", ls="--" if sure else ":",
                lw=1.2, label=f"Eq. (5), thickness {h:.2f} mm"
                + ("" if sure else " (unreliable)"))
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
