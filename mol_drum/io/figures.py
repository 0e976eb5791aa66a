"""Layout, norms, edges and titles shared by the figures of every layer (:mod:`mol_drum.io.plot`,
:mod:`mol_drum.io.movie`, :mod:`mol_drum.analysis.compare`, ...): the house style.

Everything builds on :class:`matplotlib.figure.Figure` (no pyplot); matplotlib is imported
inside the functions so that ``import mol_drum`` stays light.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.differences import describe
from ..numerics.edges import edges_from_centres

#: Vertical (r) stretch of the cross-section figures, as in the paper (Figs. 1c, 3b, 4b).
R_STRETCH = 2.8

#: Exponent of the default power norm of the tracer figures (see :func:`tracer_norm`).
DEFAULT_GAMMA = 0.5

WIDTH_IN = 7.0      # figure width (inches) of every figure


def tracer_norm(norm=None):
    """The colour norm of a tracer figure, phi in [0, 1].

    ``None`` gives ``PowerNorm(DEFAULT_GAMMA, 0, 1)``, ``"linear"`` a linear
    ``Normalize(0, 1)``, ``"power"`` the default power norm; any matplotlib norm is returned
    as is. A fresh norm is made each call (norms are mutable).
    """
    from matplotlib.colors import Normalize, PowerNorm

    if norm is None or (isinstance(norm, str) and norm == "power"):
        return PowerNorm(DEFAULT_GAMMA, vmin=0.0, vmax=1.0)
    if isinstance(norm, str) and norm == "linear":
        return Normalize(vmin=0.0, vmax=1.0)
    if isinstance(norm, Normalize):
        return norm
    raise ValueError(f"norm must be None, 'power', 'linear' or a matplotlib Normalize, "
                     f"got {norm!r}")


def canvas(ax, height_in: float):
    """(figure, axes, own): a new constrained-layout Figure, or the figure of ``ax``."""
    if ax is not None:
        return _figure_of(ax), ax, False
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH_IN, height_in), layout="constrained")
    return fig, fig.add_subplot(), True


def stretched(g, ax=None, panels: int = 1, panel_gap_in: float = 0.42):
    """(figure, list of axes, colour-bar axes or None, own) for (x, r) panels, r stretched
    :data:`R_STRETCH` times, stacked ``panels`` high, laid out by hand (margins in inches) so
    that the figure fits the panels; with ``ax`` given, that axes (no colour-bar axes)."""
    if ax is not None:
        return _figure_of(ax), [ax], None, False
    from matplotlib.figure import Figure

    left, right, bottom, top, bar, gap = 0.75, 1.15, 0.55, 0.42, 0.13, 0.28
    width = WIDTH_IN - left - right
    height = width * R_STRETCH * (g.r_outer - g.r_inner) / g.length
    height = min(max(height, 0.6), 6.0)     # set_aspect narrows the panel beyond these
    total = panels * height + (panels - 1) * panel_gap_in
    # whole tenths of an inch (+1e-3): whole pixels at dpi 50, 100, 150, ... (savefig
    # truncates the pixel size); the slack goes to the top margin
    fig_h = math.ceil((total + bottom + top) * 10 - 1e-9) / 10 + 1e-3
    fig = Figure(figsize=(WIDTH_IN, fig_h))
    axes = []
    for k in range(panels):
        y0 = bottom + (panels - 1 - k) * (height + panel_gap_in)
        axes.append(fig.add_axes((left / WIDTH_IN, y0 / fig_h, width / WIDTH_IN,
                                  height / fig_h)))
    cax = fig.add_axes(((left + width + gap) / WIDTH_IN, bottom / fig_h, bar / WIDTH_IN,
                        total / fig_h))
    return fig, axes, cax, True


def set_stretch(ax, g, xlabel: bool = True):
    ax.set_xlim(0.0, g.length)
    ax.set_ylim(g.r_inner, g.r_outer)
    ax.set_aspect(R_STRETCH, anchor="W")
    if xlabel:
        ax.set_xlabel(r"axial position $x$ (mm)")
    ax.set_ylabel(r"radius $r$ (mm)")


def boundary_line(ax, r_b: float, label: bool = True):
    """r_b as a black dashed line over a white one: visible on light and dark maps."""
    ax.axhline(r_b, color="white", lw=1.8, alpha=0.85, zorder=3)
    ax.axhline(r_b, color="black", lw=0.8, ls=(0, (4, 3)), zorder=3.1)
    if label:
        import matplotlib.patheffects as pe

        ax.annotate(r"$r_b$", (1.0, r_b), xycoords=("axes fraction", "data"),
                    xytext=(3, 0), textcoords="offset points", va="center", ha="left",
                    fontsize=8, annotation_clip=False,
                    path_effects=[pe.withStroke(linewidth=2, foreground="white")])


def set_title(fig, ax, own: bool, title, default: str):
    """``title`` None: ``default``; False: none; a string: that. A figure of its own gets a
    suptitle, a user's axes an axes title (the user's figure may hold other panels)."""
    if title is False:
        return
    if title is not None and not isinstance(title, str):
        raise ValueError(f"title must be None, False or a string, got {title!r}")
    text = default if title is None else title
    if not own:
        ax.set_title(text, fontsize=10)
    elif fig.get_layout_engine() is None:          # laid out by hand: pin to the top edge
        fig.suptitle(text, fontsize=11, y=1 - 0.08 / fig.get_figheight(), va="top")
    else:
        fig.suptitle(text, fontsize=11)


def scene_label(scene, name: str | None = None, parts: tuple | None = None) -> str:
    """The scene part of a default title: the physical parameters that differ from the paper
    scene (:func:`mol_drum.model.differences.describe`, limited to ``parts`` when given),
    after ``name`` when one is given."""
    what = describe(scene, parts=parts)
    if name and name != "paper":
        return f"{name} ({what})"
    return what


#: The parts a figure of the flow alone depends on.
FLOW_PARTS = ("geometry", "flow")


def time_edges(t: np.ndarray) -> np.ndarray:
    """Row edges (h) of diagram rows sampled at ``t``: midpoints, the ends at t[0], t[-1]."""
    return edges_from_centres(t, ends="centres")


def _figure_of(ax):
    fig = ax.get_figure(root=True) if _has_root_kw() else ax.figure
    return fig


def _has_root_kw() -> bool:
    import matplotlib
    major, minor = (int(v) for v in matplotlib.__version__.split(".")[:2])
    return (major, minor) >= (3, 10)


def split(source, need_result: str | None = None):
    """``(scene, result)`` of a Result, ``(scene, None)`` of a Scene (ValueError when a
    figure ``need_result`` needs a solved run)."""
    from ..model.scene import Scene
    from ..run.result import Result

    if isinstance(source, Result):
        return source.scene, source
    if isinstance(source, Scene):
        if need_result:
            raise ValueError(f"{need_result} needs a Result (a solved run), got a Scene")
        return source, None
    raise ValueError(f"expected a Result or a Scene, got {type(source).__name__}")


def add_colorbar(fig, mappable, cax, ax, label):
    from matplotlib.colors import PowerNorm

    if cax is not None:
        bar = fig.colorbar(mappable, cax=cax, label=label)
    else:
        bar = fig.colorbar(mappable, ax=ax, label=label, pad=0.02)
    norm = mappable.norm
    if isinstance(norm, PowerNorm) and norm.vmin is not None and norm.vmax is not None:
        # a power scale crowds the ticks near 0: on a short bar (a stretched cross-section,
        # about an inch tall) keep four so that the labels do not overlap
        height_in = bar.ax.get_position().height * fig.figure.get_size_inches()[1]
        choice = ((0, 0.02, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0) if height_in > 2.5
                  else (0, 0.1, 0.4, 1.0))
        ticks = [t for t in choice if norm.vmin <= t <= norm.vmax]
        bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
    return bar
