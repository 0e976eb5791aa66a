"""A fit's records in phi: the data through the inverse of the fitted camera, the model as
the camera sees it, and their residual (what
:meth:`~mol_drum.inverse.result.FitResult.figure` draws).

The fit models a record as I = e_t (offset(x) + gain(x) phi_seen) (:mod:`.photometry`:
the flat field's polynomials in x, the row exposure factors e_t with ``exposure="row"``,
else 1). Its inverse puts the measured intensity D on the model's scale:

    phi_data = (D / e_t - offset(x)) / gain(x),    phi_model = phi_seen,

so the residual phi_data - phi_model = (D - I) / (e_t gain(x)) is the fit's residual in phi.
The row factors are divided out of the data: the model panel shows the model alone, and any
flicker the factors do not explain stays in the data (and the residual).

phi_seen is the stored model inverted, (I / e_t - offset) / gain, where no solve is needed
(one exposure). With row factors, e_t is not recoverable from the stored I alone, so the
fitted scene is solved once (on the fit's final grid and scheme, or pass ``run=``) and seen
through the fitted blur; e_t is then each row's least-squares ratio of the stored model to
offset + gain phi_seen (exact for the fit's own factors when the run is the fit's solve).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.cross_section import CrossSection
from ..analysis.diagram import Diagram
from ..analysis.observe import seen
from ..io.data_model import data_model
from ..model.scene import Scene
from ..run.result import Result
from ..run.solve import solve
from .photometry import Photometry, linear_names

__all__ = ["PhiRecords", "in_phi", "fit_figure", "camera_maps", "fit_run"]


@dataclass(frozen=True)
class PhiRecords:
    """A fit's records in phi (:func:`in_phi`).

    Attributes
    ----------
    data, model, residual : Diagram
        ``kind="phi"`` on the data's lattice and mask: the measured diagram through the
        inverse of the fitted camera, the fitted model as the camera sees it (blur, no
        photometry), data - model. Pixels that are not valid are NaN in data and residual.
    row_exposure : ndarray (n_t,)
        The fitted row factors e_t divided out of the data (ones with one exposure).
    noise : float
        The diagram's noise sd in phi: sigma / |gain| (mean over the pixels).
    section_data, section_model, section_residual : CrossSection or None
        The same of the cross-section (``kind="model"``) when the fit had one.
    section_noise : float or None
    r_b : float
        The fitted layer boundary r_outer - surface thickness (mm).
    """

    data: Diagram
    model: Diagram
    residual: Diagram
    row_exposure: np.ndarray
    noise: float
    r_b: float
    section_data: CrossSection | None = None
    section_model: CrossSection | None = None
    section_residual: CrossSection | None = None
    section_noise: float | None = None


def in_phi(fit, run: Result | None = None) -> PhiRecords:
    """The fit's data, model and residual in phi, on shared units (module docstring).

    Parameters
    ----------
    fit : FitResult
    run : Result, optional
        ``solve(fit.scene, ...)`` to see the model through, when you have it. Needed only
        with row exposure factors (``Photometry(exposure="row")``); default: solved here
        once (:func:`fit_run`). Given, it is used for the diagram's model in any case.

    Returns
    -------
    PhiRecords
    """
    if run is not None and not isinstance(run, Result):
        raise ValueError(f"run must be a Result (solve(fit.scene)), got {type(run).__name__}")
    photometry = fit.settings.photometry
    data = fit.data
    blur = fit.values.get("photometry.blur_mm", photometry.blur_mm)
    offset, gain = camera_maps(fit, "photometry", photometry, data.x,
                               (float(data.x_edges[0]), float(data.x_edges[-1])))
    valid = data.valid
    D, M = np.asarray(data.values, float), np.asarray(fit.model.values, float)
    e = np.ones(data.shape[0])
    level = photometry.flicker_level(data) if photometry.exposure == "row" else None
    if photometry.exposure == "row" and run is None:
        run = fit_run(fit)
    if run is not None:
        phi_model = seen(run, data, blur_mm=blur).values
        if photometry.exposure == "row":
            e = _row_factors(M, offset + gain * phi_model, valid, level)
    else:
        phi_model = np.where(valid, (M - offset) / gain, np.nan)
    seen_data = D / e[:, None] if level is None else level - (level - D) / e[:, None]
    phi_data = np.where(valid, (seen_data - offset) / gain, np.nan)
    sigma = np.mean(np.broadcast_to(np.asarray(fit.noise_sigma, float), data.shape))
    out = dict(data=_diagram(data, phi_data), model=_diagram(data, phi_model),
               residual=_diagram(data, phi_data - phi_model), row_exposure=e,
               noise=float(sigma / np.mean(np.abs(gain))),
               r_b=float(fit.scene.geometry.r_boundary))
    if fit.section_model is not None:
        out.update(_section_in_phi(fit))
    return PhiRecords(**out)


def fit_figure(fit, run: Result | None = None, *, cmap: str = "gray_r", norm=None,
               title=None):
    """matplotlib Figure of a fit in phi: the diagram's measured | model | residual (Fig. 1b
    against 4a) and, when the fit had one, the cross-section's below (Fig. 1c against 4b,
    r_b marked), data and model of each record on one colour scale
    (:func:`mol_drum.io.data_model.data_model`), the residuals on +-4 noise sd.

    Parameters
    ----------
    fit : FitResult
    run : Result, optional
        See :func:`in_phi`.
    cmap, norm
        Of the data and model panels (default grey, the house power norm on [0, 1]).
    title : None, False or str
        The figure title (None: chi^2/dof and the first fitted values).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    phi = in_phi(fit, run)
    two = phi.section_model is not None
    fig = Figure(figsize=(11.2, 10.4 if two else 5.0), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=(4.6, 5.2)) if two else (fig, None)
    chi = fit.chi2_dof_records
    data_model(phi.data, phi.model, phi.residual, sigma=phi.noise, cmap=cmap, norm=norm,
               row_exposure=phi.row_exposure,
               ax=top.subplots(1, 3, sharex=True, sharey=True),
               title=f"diagram, chi2/dof {chi.get('photometry', fit.chi2_dof):.3f}"
               if two else None)
    if two:
        data_model(phi.section_data, phi.section_model, phi.section_residual,
                   r_b=phi.r_b, sigma=phi.section_noise, cmap=cmap, norm=norm,
                   ax=bottom.subplots(3, 1, sharex=True),
                   title=f"cross-section at t = {phi.section_data.t_h:g} h, chi2/dof "
                   f"{chi.get('cross_section', float('nan')):.3f}, r stretched 2.8x, "
                   f"r_b = {phi.r_b:.4g} mm")
    if title is not False:
        fig.suptitle(title if isinstance(title, str) else
                     f"Fit in phi, the data through the fitted camera: chi2/dof "
                     f"{fit.chi2_dof:.3f}, " + ", ".join(
                         f"{n} {v:.4g}" for n, v in list(fit.values.items())[:3]
                         if not n.startswith(("photometry.", "cross_section."))),
                     fontsize=11)
    return fig


def camera_maps(fit, prefix: str, photometry: Photometry, x, walls):
    """(offset(x), gain(x)) of one record's fitted camera at the columns ``x`` (mm): the
    fitted coefficients (``fit.values``), or the given ones when fixed or not in the fit."""
    names = linear_names(prefix, photometry)
    if photometry.affine != "fixed" and all(n in fit.values for n in names):
        c = np.array([fit.values[n] for n in names], float)
    else:
        c = photometry.start()
    basis = photometry.basis(np.asarray(x, float), walls)
    k = basis.shape[1]
    return basis @ c[:k], basis @ c[k:]


def fit_run(fit) -> Result:
    """``solve(fit.scene)`` on the fit's final grid and scheme (the polish's, else the
    fit's), as ``result.write_fit_files`` writes the fitted scene."""
    if not isinstance(fit.scene, Scene):
        raise ValueError(f"fit.scene must be a Scene, got {type(fit.scene).__name__}")
    grid, solver = fit.settings.fitted_method()
    return solve(fit.scene, grid, solver=solver)


def _row_factors(M, m, valid, level=None) -> np.ndarray:
    """Each row's least-squares factor e_t of the model m to the stored model: M = e_t m,
    or with raw-domain flicker on an inverted record (``level`` = c) c - M = e_t (c - m)."""
    if level is not None:
        M, m = level - M, level - m
    num = np.where(valid, M * m, 0.0).sum(axis=1)
    den = np.where(valid, m * m, 0.0).sum(axis=1)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)


def _diagram(like: Diagram, values) -> Diagram:
    return Diagram(like.x, like.t, values, kind="phi", mask=~like.valid)


def _section_in_phi(fit) -> dict:
    cs, model = fit.section_data, fit.section_model
    photometry = fit.settings.section_photometry or Photometry()
    offset, gain = camera_maps(fit, "cross_section", photometry, cs.x,
                               (0.0, float(fit.scene.geometry.length)))
    valid = cs.valid & model.valid
    phi_d = np.where(valid, (np.asarray(cs.values, float) - offset) / gain, np.nan)
    phi_m = np.where(valid, (np.asarray(model.values, float) - offset) / gain, np.nan)
    sigma = fit.diagnostics.get("cross_section_sigma")
    noise = None if sigma is None else float(sigma / np.mean(np.abs(gain)))
    make = lambda v: CrossSection(cs.x, cs.r, v, t_h=cs.t_h, kind="model",  # noqa: E731
                                  valid=valid, x_faces=cs.x_faces, r_faces=cs.r_faces)
    return dict(section_data=make(phi_d), section_model=make(phi_m),
                section_residual=make(phi_d - phi_m), section_noise=noise)
