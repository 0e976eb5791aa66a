"""The paper's figures as matplotlib Figures (mm, h), for notebooks, papers and ``run``.

Each function takes a :class:`~mol_drum.run.result.Result` (or, for the flow figures, a
:class:`~mol_drum.model.scene.Scene`) and returns a :class:`matplotlib.figure.Figure`, built
without pyplot: no global state is touched, any backend (Agg included) can save it, and a
notebook shows it when it is the cell's value. matplotlib is imported only when a figure is
drawn, so ``import mol_drum`` stays light.

Every function takes the same style keywords:

``ax``
    Draw into this matplotlib Axes (e.g. one panel of your own multi-panel figure) and
    return its Figure; the function then adds no figure title, only an axes title.
``cmap``, ``norm``
    Colour map and norm (tracer figures: default ``"gray_r"`` and a power norm
    γ = :data:`DEFAULT_GAMMA`, see :func:`diagram`; ``norm="linear"`` for a linear scale).
``title``
    ``None``: the default title, naming the figure of the paper and the physical parameters
    that differ from the paper scene (D, layer thickness, flow, ...: :func:`scene_label`);
    ``False``: no title; a string: that title. Solver details are in ``run.json``.

=====================  ==================================================================
function               figure
=====================  ==================================================================
velocity_profiles      Fig. 2c: v_x^s(x) and v_x^i(x), optional measured points
radial_velocity        Fig. 3a: v_r^i(x, r = r_b), upwelling zone v_r > 0 shaded
streamlines            Fig. 3b: streamlines (contours of psi) over |v|, vortex senses
diagram                Figs. 1b/4a: phi at the outer wall, x across, time downward
diagram_pair           Figs. 1b/4a beside the "tracer from below" companion diagram
cross_section          Figs. 1c/4b: phi(r, x) at a snapshot (the end), r stretched 2.8x
cross_sections         every kept snapshot, one panel each, one colour bar
snapshot_figures       one cross-section Figure per snapshot, keyed by PNG file name
run_figures            every default figure of a run, keyed by PNG file name
tracer_drift           (M(t) - M(0)) / M(0) of the total tracer M
=====================  ==================================================================

Grey scales follow the camera: coloured particles (phi = 1) are dark.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..run.result import Result
from ._flowplots import radial_velocity, streamlines, velocity_profiles
from .figures import (
    DEFAULT_GAMMA,
    R_STRETCH,
    add_colorbar,
    boundary_line,
    canvas,
    scene_label,
    set_stretch,
    set_title,
    split,
    stretched,
    time_edges,
    tracer_norm,
)

__all__ = ["velocity_profiles", "radial_velocity", "streamlines", "diagram", "diagram_pair",
           "cross_section", "cross_sections", "snapshot_figures", "run_figures",
           "tracer_drift",
           "scene_label", "tracer_norm", "R_STRETCH", "DEFAULT_GAMMA"]

_TRACER_CMAP = "gray_r"


def diagram(result: Result, name: str | None = None, *, ax=None, cmap: str = _TRACER_CMAP,
            norm=None, title=None, colorbar: bool = True):
    """Figs. 1b/4a: the spatio-temporal diagram, phi at the outer wall over the whole run.

    x runs across, time downward; grey scale as the camera (coloured = dark).

    The default norm is a power norm, grey level ∝ phi^γ with γ = :data:`DEFAULT_GAMMA`
    (0.5), not a linear scale. The paper's key observation, the blurred trajectories that
    run towards the centre, stands out from its surroundings by a few hundredths of phi on
    a background of phi ≈ 0.1-0.2 (default run, t = 4 h: phi = 0.16 on the trajectory at
    x = 146 mm against 0.115 at 156 mm), which a linear scale draws as 10-20 % grey: almost
    white, the trajectories barely visible. γ = 0.5 draws that background at 32-45 % grey
    and stretches small differences there by d(phi^γ)/dphi = 0.5 phi^-0.5 ≈ 1.4 (2.5 at
    phi = 0.04), while the pulses near phi = 1 stay dark. Pass ``norm="linear"`` for the
    linear scale, and see :func:`diagram_pair` for the tracer from below alone.

    Parameters
    ----------
    result : Result
    name : str, optional
    ax, cmap, norm, title
        See the module docstring.
    colorbar : bool
        Add a colour bar.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, result = split(result, need_result="diagram")
    if not result.diagram.size:
        raise ValueError("this run kept no diagram (Observe(diagram_every=None))")
    t_edges = time_edges(result.diagram_times)
    fig, ax, own = canvas(ax, 5.6)
    img = ax.pcolormesh(result.x_faces, t_edges, result.diagram, cmap=cmap,
                        norm=tracer_norm(norm), shading="flat", rasterized=True)
    ax.set_ylim(t_edges[-1], t_edges[0])
    ax.set_xlim(0.0, scene.geometry.length)
    ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"time $t$ (h)")
    if colorbar:
        add_colorbar(fig, img, None, ax, r"tracer $\phi$ at the outer wall")
    set_title(fig, ax, own, title, "Spatio-temporal diagram of the surface (Figs. 1b, 4a) · "
              + scene_label(scene, name))
    return fig


def diagram_pair(result: Result, below: Result | None = None, name: str | None = None, *,
                 cmap: str = _TRACER_CMAP, norm=None, title=None):
    """The diagram (Figs. 1b/4a) beside the diagram of the tracer that starts below r_b.

    The companion run (:func:`mol_drum.run.companion.solve_from_below`) keeps only the
    inner-layer part of the off-centre pulses: its surface diagram shows nothing but the
    tracer that wells up near the centre and drifts towards it, the blurred trajectories
    the paper points out, which the full diagram shows only faintly.

    Parameters
    ----------
    result : Result
    below : Result
        The companion run, ``solve_from_below(result)``. Deprecated: without it the figure
        solves it here (a figure that solves: it costs more than ``result`` itself, 12 s
        against 3 s for the default scene and grid, since a function initial condition
        forgoes the half-drum symmetry); ``below`` will be required.
    name : str, optional
    cmap, norm, title
        See the module docstring. The default norm of the companion panel is the power
        norm scaled to its own maximum (it holds only a few per cent of the tracer).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import PowerNorm
    from matplotlib.figure import Figure

    scene, result = split(result, need_result="diagram_pair")
    if below is None:
        warnings.warn("diagram_pair(result) solves the companion run: pass "
                      "below=mol_drum.run.companion.solve_from_below(result) (it will be "
                      "required)", DeprecationWarning, stacklevel=2)
        from ..run.companion import solve_from_below
        below = solve_from_below(result)
    fig = Figure(figsize=(11.0, 5.0), layout="constrained")
    a, b = fig.subplots(1, 2, sharey=True)
    diagram(result, ax=a, cmap=cmap, norm=norm, title="all tracer")
    top = float(below.diagram.max()) if below.diagram.size else 1.0
    own = PowerNorm(DEFAULT_GAMMA, vmin=0.0, vmax=top if top > 0 else 1.0)
    diagram(below, ax=b, cmap=cmap, norm=own if norm is None else norm,
            title=f"tracer that starts below $r_b$ (scale to its maximum {top:.2g})")
    b.set_ylabel("")
    set_title(fig, a, True, title, "Surface diagram and the tracer from below (Figs. 1b, "
              f"4a) · {scene_label(scene, name)}")
    return fig


def cross_section(result: Result, name: str | None = None, t: float | None = None, *,
                  ax=None, cmap: str = _TRACER_CMAP, norm=None, title=None,
                  colorbar: bool = True):
    """Figs. 1c/4b: phi(r, x) at snapshot time ``t`` (default the last), r stretched 2.8x.

    The default norm is the power norm of :func:`diagram`, for the same reason: the tracer
    that has left the surface layer and the thin sheets near the centre are faint.

    Parameters
    ----------
    result : Result
    name : str, optional
    t : float, optional
        A snapshot time (h) of ``result``; default the last.
    ax, cmap, norm, title
        See the module docstring.
    colorbar : bool

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = _snapshot_times(result, None if t is None else [t], "cross_section")[-1 if t is None
                                                                              else 0]
    scene = result.scene
    fig, (ax,), cax, own = stretched(scene.geometry, ax)
    img = _section_panel(ax, result, t, cmap, norm)
    set_stretch(ax, scene.geometry)
    if colorbar:
        add_colorbar(fig, img, cax, ax, r"tracer $\phi$")
    elif cax is not None:
        cax.remove()
    set_title(fig, ax, own, title, f"Cross-section at t = {t:g} h (Figs. 1c, 4b) · "
              + scene_label(scene, name))
    return fig


def cross_sections(result: Result, times=None, name: str | None = None, *,
                   cmap: str = _TRACER_CMAP, norm=None, title=None):
    """Every requested snapshot of ``result`` (default: all kept), one panel each, stacked
    with one shared colour bar; with one time the figure equals :func:`cross_section`'s.

    Parameters
    ----------
    result : Result
    times : sequence of float, optional
        Snapshot times (h) of ``result``; a time that was not kept raises ``ValueError``
        listing the kept ones.
    name : str, optional
    cmap, norm, title
        See the module docstring.

    Returns
    -------
    matplotlib.figure.Figure
    """
    times = _snapshot_times(result, times, "cross_sections")
    if len(times) == 1:
        return cross_section(result, name, times[0], cmap=cmap, norm=norm, title=title)
    g = result.scene.geometry
    fig, axes, cax, _ = stretched(g, panels=len(times))
    norm = tracer_norm(norm)
    for k, (ax, t) in enumerate(zip(axes, times)):
        img = _section_panel(ax, result, t, cmap, norm)
        set_stretch(ax, g, xlabel=k == len(times) - 1)
        if k < len(times) - 1:
            ax.tick_params(labelbottom=False)
        ax.set_title(f"t = {t:g} h", fontsize=9, loc="left")
    add_colorbar(fig, img, cax, axes[0], r"tracer $\phi$")
    set_title(fig, axes[0], True, title, "Cross-sections (Figs. 1c, 4b) · "
              + scene_label(result.scene, name))
    return fig


def snapshot_figures(result: Result, times=None, name: str | None = None, **style) -> dict:
    """One :func:`cross_section` Figure per snapshot, keyed by PNG file name.

    The names are those of the snapshot CSVs with ``.png``: ``cross_section_5h.png``
    (:func:`mol_drum.io.export.snapshot_filenames`), so a caller saves them with
    ``fig.savefig(folder / name)``.

    Parameters
    ----------
    result : Result
    times : sequence of float, optional
        Snapshot times (h); default all kept.
    name : str, optional
    **style
        ``cmap``, ``norm``, ``title`` of :func:`cross_section`.

    Returns
    -------
    dict of str -> matplotlib.figure.Figure
    """
    from .export import snapshot_filenames

    times = _snapshot_times(result, times, "snapshot_figures")
    names = snapshot_filenames(result.snapshots)
    return {names[t][:-len(".csv")] + ".png": cross_section(result, name, t, **style)
            for t in times}


def run_figures(result: Result, name: str | None = None, times=None,
                per_snapshot: bool = False) -> dict:
    """Every default figure of a run, keyed by PNG file name, for ``run`` and ``plot DIR``.

    ``velocity_profiles.png``, ``radial_velocity.png``, ``streamlines.png``,
    ``diagram.png``, ``cross_section.png`` (:func:`cross_sections` of ``times``: one panel
    per requested snapshot) and ``tracer_drift.png``; figures whose record the run did not
    keep are left out. ``per_snapshot`` adds one file per snapshot
    (:func:`snapshot_figures`). Save with ``fig.savefig(folder / filename, dpi=...)``.

    Parameters
    ----------
    result : Result
    name : str, optional
    times : sequence of float, optional
        Snapshot times (h) to draw; default all kept.
    per_snapshot : bool

    Returns
    -------
    dict of str -> matplotlib.figure.Figure
    """
    _, result = split(result, need_result="run_figures")
    out = {f"{f.__name__}.png": f(result, name) for f in
           (velocity_profiles, radial_velocity, streamlines)}
    if result.diagram.size:
        out["diagram.png"] = diagram(result, name)
    if result.snapshots:
        out["cross_section.png"] = cross_sections(result, times, name)
    if result.mass.size:
        out["tracer_drift.png"] = tracer_drift(result, name)
    if result.snapshots and per_snapshot:
        out.update(snapshot_figures(result, times, name))
    return out


def tracer_drift(result: Result, name: str | None = None, *, ax=None, title=None):
    """Relative drift of the total tracer M(t) = int phi 2 pi r dr dx against time.

    Parameters
    ----------
    result : Result
    name : str, optional
    ax, title
        See the module docstring.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene, result = split(result, need_result="tracer_drift")
    if not result.mass.size:
        raise ValueError("this run kept no tracer record (Observe(mass=False))")
    m0 = result.mass[0]
    drift = result.drift_curve if m0 != 0 else result.mass - m0
    fig, ax, own = canvas(ax, 3.6)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(result.mass_times, drift, color="C0", lw=0.8,
            marker="." if drift.size < 50 else None,
            label=f"max |drift| = {result.mass_drift:.2e}")
    eps = np.finfo(float).eps
    ax.axhspan(-eps, eps, color="C2", alpha=0.15, lw=0, label="±1 machine epsilon")
    ax.set_xlim(result.mass_times[0], result.mass_times[-1] if result.mass_times.size > 1
                else result.mass_times[0] + 1)
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useMathText=True)
    ax.set_xlabel(r"time $t$ (h)")
    ax.set_ylabel(r"$(M(t) - M(0))\,/\,M(0)$" if m0 != 0 else r"$M(t) - M(0)$ (mm$^3$)")
    ax.legend(frameon=False, fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    set_title(fig, ax, own, title, f"Total tracer drift · {scene_label(scene, name)}")
    return fig


def _snapshot_times(result, times, caller: str) -> list:
    _, result = split(result, need_result=caller)
    if not result.snapshots:
        raise ValueError("this run kept no snapshot (Observe(snapshots=()))")
    if times is None:
        return sorted(result.snapshots)
    picked = []
    for t in np.atleast_1d(np.asarray(times, dtype=float)):
        if float(t) not in result.snapshots:
            raise ValueError(f"t = {float(t)!r} h is not a snapshot time; kept: "
                             f"{sorted(result.snapshots)}")
        picked.append(float(t))
    if not picked:
        raise ValueError("times is empty: give at least one snapshot time (h)")
    return picked


def _section_panel(ax, result, t, cmap, norm):
    g = result.scene.geometry
    img = ax.pcolormesh(result.x_faces, result.r_faces, result.snapshots[t], cmap=cmap,
                        norm=tracer_norm(norm), shading="flat", rasterized=True)
    boundary_line(ax, g.r_boundary)
    return img
