"""Data against model on one scale: measured | model | residual of one record, in phi.

The figure a referee asks of a fit: the measured record converted to phi, the model as the
camera sees it and their difference, side by side (a diagram, the paper's Fig. 1b against
4a: time downward) or stacked (a cross-section, Fig. 1c against 4b: r stretched
:data:`~mol_drum.io.figures.R_STRETCH` times, the boundary r_b marked). Data and model share
one colour norm and one colour bar; the residual has its own symmetric scale and colour bar.

This is the io layer's drawing: it takes records already in phi (any object with ``values``
and ``x_edges`` and either ``t`` (h, a diagram) or ``r_edges`` (mm, a cross-section), an
optional ``valid``), so it knows nothing of a fit. The conversion of a fit's records
through the inverse of its fitted camera is :func:`mol_drum.inverse.data_model.in_phi`, and
:meth:`mol_drum.inverse.result.FitResult.figure` draws both records with this function.
"""

from __future__ import annotations

import numpy as np

from .figures import (
    R_STRETCH,
    WIDTH_IN,
    _figure_of,
    add_colorbar,
    boundary_line,
    set_title,
    time_edges,
    tracer_norm,
)

__all__ = ["data_model", "residual_limit", "RESIDUAL_SD"]

#: The residual's colour scale spans +-RESIDUAL_SD noise sd (when the noise is given).
RESIDUAL_SD = 4.0


def data_model(data, model, residual=None, *, r_b=None, sigma=None, row_exposure=None,
               ax=None, cmap: str = "gray_r", norm=None, residual_max=None, title=None):
    """Measured | model | residual of one record in phi, data and model on one colour scale.

    Parameters
    ----------
    data, model : Diagram or CrossSection
        The record in phi (dimensionless) and the model on its lattice (same shape): a
        diagram (``t`` in h, drawn with time downward, the panels side by side) or a
        cross-section (``r_edges`` in mm, drawn with r stretched 2.8x, the panels stacked).
        Pixels that are not ``valid`` (or not finite) are left blank.
    residual : same, optional
        data - model (default: computed).
    r_b : float, optional
        The layer boundary r_outer - surface thickness (mm), marked on every panel of a
        cross-section (ignored for a diagram).
    sigma : float, optional
        The noise sd in phi: the residual scale is then +-:data:`RESIDUAL_SD` sd.
    row_exposure : array (n_t,), optional
        The row exposure factors already divided out of a diagram's data: their range is
        named in the data panel's title.
    ax : sequence of three Axes, optional
        Draw into these (data, model, residual) and return their figure; the colour bars
        take their room from them, and a ``title`` string becomes the suptitle of the
        (sub)figure that holds them (None: no title).
    cmap, norm
        Colour map and norm of the data and model panels (one norm instance shared by both:
        default the house power norm on phi in [0, 1], :func:`~mol_drum.io.figures.tracer_norm`;
        ``"linear"`` for a linear one; or any matplotlib norm).
    residual_max : float, optional
        Half-width of the residual's symmetric scale (phi); default from ``sigma``, else the
        99.5th percentile of |residual| (:func:`residual_limit`).
    title : None, False or str
        The figure title (None: the default).

    Returns
    -------
    matplotlib.figure.Figure
    """
    section = hasattr(data, "r_edges")
    d, m = _image(data), _image(model)
    if d.shape != m.shape:
        raise ValueError(f"model must be on the data's lattice: shape {m.shape} for the "
                         f"data's {d.shape}")
    res = d - m if residual is None else _image(residual)
    lim = residual_limit(res, sigma) if residual_max is None else float(residual_max)
    fig, axes, own = _axes(ax, section, data)
    shared = tracer_norm(norm)
    xe = np.asarray(data.x_edges, float)
    ye = np.asarray(data.r_edges, float) if section else time_edges(np.asarray(data.t, float))
    img = [a.pcolormesh(xe, ye, v, cmap=cmap, norm=shared, shading="flat", rasterized=True)
           for a, v in zip(axes[:2], (d, m))]
    rimg = axes[2].pcolormesh(xe, ye, res, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat",
                              rasterized=True)
    what = "data − model" + (f" (±{RESIDUAL_SD:g} noise sd)" if sigma and residual_max is None
                             else "")
    measured = "measured, through the fitted camera"
    if row_exposure is not None and np.ptp(np.asarray(row_exposure, float)) > 0:
        e = np.asarray(row_exposure, float)
        measured += f"\n(row factors {e.min():.3g}-{e.max():.3g} divided out)"
    for a, label in zip(axes, (measured, "model, as the camera sees it",
                               f"residual, {what}")):
        a.set_title(label, fontsize=9)
        a.set_xlim(xe[0], xe[-1])
    host = axes[0].figure          # the (sub)figure that holds the panels
    if section:
        _section_axes(axes, ye, r_b)
    else:
        for a in axes:
            a.set_ylim(ye[-1], ye[0])
            a.set_xlabel(r"axial position $x$ (mm)")
        axes[0].set_ylabel(r"time $t$ (h)")
        for a in axes[1:]:
            a.tick_params(labelleft=False)
    add_colorbar(host, img[0], None, list(axes[:2]),
                 r"tracer $\phi$" + ("" if section else " at the outer wall"))
    host.colorbar(rimg, ax=axes[2], label=r"residual $\Delta\phi$", pad=0.02, extend="both")
    if not own:         # the panels carry their titles: the record's goes above them
        if isinstance(title, str):
            host.suptitle(title, fontsize=10)
        return fig
    set_title(fig, axes[0], own, title, ("Cross-section at t = "
                                          f"{getattr(data, 't_h', float('nan')):g} h, measured "
                                          "(Fig. 1c) against the model (Fig. 4b)")
              if section else "Diagram, measured (Fig. 1b) against the model (Fig. 4a)")
    return fig


def residual_limit(residual, sigma=None) -> float:
    """Half-width (phi) of a residual's symmetric colour scale: :data:`RESIDUAL_SD` x
    ``sigma`` when given, else the 99.5th percentile of |residual| over its finite pixels
    (1 when there are none or all are 0)."""
    if sigma is not None and np.isfinite(sigma) and sigma > 0:
        return RESIDUAL_SD * float(sigma)
    a = np.abs(np.asarray(residual, float))
    a = a[np.isfinite(a)]
    lim = float(np.percentile(a, 99.5)) if a.size else 0.0
    return lim if lim > 0 else 1.0


def _image(record) -> np.ndarray:
    """The record's values, NaN where not valid."""
    v = np.array(record.values, dtype=float)
    valid = getattr(record, "valid", None)
    if valid is not None:
        v[~np.asarray(valid, bool)] = np.nan
    return v


def _axes(ax, section: bool, data):
    """(figure, three axes, own)."""
    if ax is not None:
        axes = list(ax)
        if len(axes) != 3:
            raise ValueError(f"ax must be three Axes (data, model, residual), got {len(axes)}")
        return _figure_of(axes[0]), axes, False
    from matplotlib.figure import Figure

    if section:
        xe, re = np.asarray(data.x_edges, float), np.asarray(data.r_edges, float)
        panel = (WIDTH_IN - 1.6) * R_STRETCH * (re[-1] - re[0]) / (xe[-1] - xe[0])
        fig = Figure(figsize=(WIDTH_IN, 3 * min(max(panel, 0.5), 3.0) + 1.3),
                     layout="constrained")
        axes = list(fig.subplots(3, 1, sharex=True))
    else:
        fig = Figure(figsize=(1.6 * WIDTH_IN, 5.0), layout="constrained")
        axes = list(fig.subplots(1, 3, sharex=True, sharey=True))
    return fig, axes, True


def _section_axes(axes, r_edges, r_b):
    for k, a in enumerate(axes):
        a.set_ylim(r_edges[0], r_edges[-1])
        a.set_aspect(R_STRETCH)
        a.set_ylabel(r"radius $r$ (mm)")
        if r_b is not None:
            boundary_line(a, float(r_b))
        if k < 2:
            a.tick_params(labelbottom=False)
    axes[-1].set_xlabel(r"axial position $x$ (mm)")
