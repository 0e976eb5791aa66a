"""The outcome of a fit: the fitted scene, values with uncertainties, diagnostics, files.

A fit folder (:meth:`FitResult.save`, :func:`~mol_drum.inverse.fit_folder.load_fit`):

=========================  ============================================================
``fit.json``               values, standard errors, covariance, correlation, chi^2/dof
                           (in all and per record), solves, wall time and timings,
                           warnings, settings
``scene_fitted.toml``      the fitted scene (with the grid and whole Solver of the
                           polish, else of the fit):
                           ``python -m mol_drum run scene_fitted.toml`` repeats it
``model_diagram.csv``      the fitted model as the camera sees it (mol_drum's diagram
                           format)
``residuals.csv``          data - model, same format
``fit.png``                data | model | residual in phi, data and model on one scale
                           (both records in a joint fit; :meth:`FitResult.figure`)
``section_model.csv``      with a cross-section in the fit: its fitted model through its
                           camera (:meth:`mol_drum.CrossSection.to_csv` format)
``section_residuals.csv``  and its data - model, same format
=========================  ============================================================
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.diagram import Diagram
from ..io.provenance import jsonable, write_json
from ..io.runfolder import OutputFolder
from ..io.scenefile import write_scene_file
from ..model.scene import Scene
from .photometry import Photometry
from .settings import FitSettings

__all__ = ["FitResult", "write_fit_files", "FILES", "SECTION_FILES"]

FILES = ("fit.json", "scene_fitted.toml", "model_diagram.csv", "residuals.csv", "fit.png")
SECTION_FILES = ("section_model.csv", "section_residuals.csv")


@dataclass(frozen=True)
class FitResult:
    """A finished fit (see :func:`mol_drum.inverse.fit`), built once and frozen
    (``dataclasses.replace`` makes a variant).

    Attributes
    ----------
    scene : Scene
        The fitted scene, runnable by :func:`mol_drum.solve` and ``python -m mol_drum run``.
    values, stderr : dict of str -> float
        By dotted name, with ``photometry.offset`` and ``photometry.gain`` unless fixed.
        stderr is sqrt(diag(covariance)).
    covariance, correlation : dict of str -> dict of str -> float
        (J^T J)^-1 scaled by chi^2/dof (J of the residuals in noise units).
    chi2_dof : float
        sum(r^2) / (N - p) of the final model, r = (model - data) / sigma.
    noise_sigma : float
        The noise level used (given, or estimated from the data: Diagram.noise_sigma).
    data, model, residuals : Diagram
        What was fitted, the fitted model as the camera sees it, and data - model.
    n_solves : int
        Forward solves in all (fit, Jacobians, finer-grid check and polish, diagnostics).
    wall_s : float
    timings : dict
        residual_s (every residual solve, the finer-grid check and polish included),
        jacobian_s, polish_s (check and polish), other_s (optimiser, start, camera),
        cpu_s (CPU time of this process; worker processes not included).
    converged : bool
    message : str
    warnings : tuple of str
    settings : FitSettings
        What was asked (:class:`~mol_drum.inverse.settings.FitSettings`): free, tie,
        bounds, start values, photometry, grid, Solver, Polish, FitLimits.
    diagnostics : dict
        What the fit found: the coarse optimum (``coarse``), ``nfev``, the finer-grid
        check (``check``: costs before and after the polish, each parameter's shift in
        sd), ``error_model`` (measured pixel correlation, variance inflation, statistical
        and grid parts of each sd), the thickness profile (``basins``,
        ``second_basin``), and ``singular_values`` / ``weakest_direction``: of the Jacobian
        with unit columns, and the least constrained combination of parameters.
    chi2_dof_records : dict
        chi^2/dof of each record: ``"photometry"`` (the diagram) and ``"cross_section"``.
    section_data, section_model, section_residuals : CrossSection or None
        With a cross-section in the fit: the photo, the fitted model through its camera,
        and data - model.
    """

    scene: Scene
    values: dict
    stderr: dict
    covariance: dict
    correlation: dict
    chi2_dof: float
    noise_sigma: float
    data: Diagram
    model: Diagram
    residuals: Diagram
    n_solves: int
    wall_s: float
    settings: FitSettings
    timings: dict = field(default_factory=dict)
    converged: bool = True
    message: str = ""
    warnings: tuple = ()
    diagnostics: dict = field(default_factory=dict)
    chi2_dof_records: dict = field(default_factory=dict)
    section_data: object = None
    section_model: object = None
    section_residuals: object = None

    def __post_init__(self):
        if isinstance(self.settings, dict):         # the former untyped settings
            warnings.warn("FitResult(settings=dict) is deprecated: a FitSettings, with what "
                          "the fit found in diagnostics=", DeprecationWarning, stacklevel=3)
            settings, found = FitSettings.split(self.settings)
            object.__setattr__(self, "settings", settings)
            object.__setattr__(self, "diagnostics", {**found, **self.diagnostics})
        object.__setattr__(self, "warnings", tuple(self.warnings))

    @property
    def n_data(self) -> int:
        return int(self.data.valid.sum())

    def summary(self) -> str:
        """A table of values ± standard errors and the diagnostics."""
        lines = [f"mol_drum fit: {len(self.values)} parameters, {self.n_data} pixels, "
                 f"chi2/dof {self.chi2_dof:.4f} (noise sigma {self.noise_sigma:.4g}), "
                 f"{self.n_solves} solves, {self.wall_s:.1f} s, "
                 f"{'converged' if self.converged else 'NOT converged'} ({self.message})"]
        if len(self.chi2_dof_records) > 1:
            lines.append("  chi2/dof per record: " + ", ".join(
                f"{'diagram' if k == 'photometry' else 'cross-section'} {v:.4f}"
                for k, v in self.chi2_dof_records.items()))
        width = max(len(n) for n in self.values)
        edge = self.diagnostics.get("at_bound") or {}
        for n, v in self.values.items():
            lines.append(f"  {n:<{width}}  {v:12.5g} ± {self.stderr[n]:.3g}" + (
                "" if n not in edge else f" one-sided: at its {edge[n]['side']} bound "
                f"{edge[n]['bound']:g}, {'+' if edge[n]['side'] == 'lower' else '-'}"
                f"{self.stderr[n]:.3g} only"))
        em = self.diagnostics.get("error_model")
        if em:
            worst = max(em["variance_inflation"].values(), default=1.0)
            lines.append("  error bars: least squares with the residuals' measured pixel "
                         "correlation (" + (f"sd widened up to {np.sqrt(worst):.2g}x"
                                            if worst > 1.0001 else "none found") + ")"
                         + ("; plus a grid term |finer-grid shift| / 3 in quadrature"
                            if em.get("grid_term") else "; no grid term (no finer-grid check)"))
        check = self.diagnostics.get("check")
        if check:
            moved = {n: v for n, v in check.get("shift_sd", {}).items()
                     if np.isfinite(v) and not n.startswith(("photometry.", "cross_section."))}
            top = sorted(moved, key=lambda n: -abs(moved[n]))[:3]
            lines.append(f"  finer-grid check {check['grid']} {check['scheme']}: cost "
                         f"{check['cost_at_fit']:.6g} at the coarse optimum, "
                         f"{check['cost_final']:.6g} after {check['steps_accepted']} polish "
                         "step(s)" + ("" if check.get("converged", True) else
                                      " (NOT converged: its next step is in the error bars)")
                         + "; moved " + ", ".join(f"{n} {moved[n]:+.2f} sd" for n in top))
        basin = self.diagnostics.get("second_basin")
        if basin:
            lines.append(f"  thickness profile: the other basin at {basin['thickness_mm']:.3g}"
                         f" mm is {basin['delta_chi2']:.3g} chi2 units above the best")
        weak = self.diagnostics.get("weakest_direction")
        if weak:
            sv = self.diagnostics["singular_values"]
            top = sorted(weak.items(), key=lambda kv: -abs(kv[1]))[:3]
            lines.append(f"  weakest direction (singular value {sv[-1]:.2g} of 1): "
                         + " ".join(f"{v:+.2f} {n}" for n, v in top))
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def systematics(self, variants=None, executor=None, progress=None):
        """Refit under the alternatives a careful researcher would try and return the
        systematic spread beside the statistical sd, and ``total_stderr``
        (:func:`mol_drum.inverse.systematics.systematics`; its ``save(folder)`` writes
        ``systematics.csv`` into this fit's folder).

        Parameters
        ----------
        variants : sequence of str, optional
            Names of :data:`~mol_drum.inverse.systematics.VARIANTS` (default all).
        executor : concurrent.futures.Executor, optional
            Runs the refits in parallel.
        progress : Progress, optional
            Updated as refits finish.

        Returns
        -------
        Systematics
        """
        from .systematics import systematics

        return systematics(self, variants, executor, progress)

    def camera_view(self, result, like: Diagram | None = None) -> Diagram:
        """A run (e.g. ``solve(self.scene)``) as this fit's camera sees it: the diagram
        ``like`` (default the fitted data) would be, with the fitted photometry
        (:func:`mol_drum.inverse.camera_view`)."""
        from .photometry import camera_view

        return camera_view(result, like=self.data if like is None else like,
                           photometry=self.fitted_photometry())

    def fitted_photometry(self) -> Photometry:
        """The diagram's camera with the fitted blur, offset and gain (the flat field's
        higher terms are not carried)."""
        p = self.settings.photometry.to_dict()
        p.update(affine="fixed", illumination="uniform")
        for key in ("blur_mm", "offset", "gain"):
            if f"photometry.{key}" in self.values:
                p[key] = self.values[f"photometry.{key}"]
        return Photometry(**p)

    def predict(self, measure, duration=None, n=None, method="linear", seed=None,
                executor=None, **options):
        """The observable ``measure`` (a name of
        :data:`~mol_drum.analysis.observables.OBSERVABLES`, e.g. ``"uniform_time"``) of the
        fitted scene after ``duration`` h, with the sd propagated from this fit's covariance
        (``method="linear"`` or ``"sample"``): :func:`mol_drum.inverse.predict.predict`,
        which lists the ``options``. Returns a
        :class:`~mol_drum.inverse.predict.Prediction`."""
        from .predict import predict

        return predict(self, measure, duration, n, method, seed, executor, **options)

    def sample(self, n_walkers=None, n_steps=2000, *, executor=None, seed=None,
               progress=None, **options):
        """Draws from the fit's posterior with its own likelihood: emcee's chain (the
        ``[bayes]`` extra), or ``method="importance"`` (independent draws from the fit's
        Laplace approximation, weighted; :mod:`mol_drum.inverse.importance`); see
        :func:`mol_drum.inverse.posterior.sample` for the options.

        Returns
        -------
        Posterior
        """
        from .posterior import sample

        return sample(self, n_walkers, n_steps, executor=executor, seed=seed,
                      progress=progress, **options)

    def to_json(self) -> dict:
        return {"values": self.values, "stderr": self.stderr, "covariance": self.covariance,
                "correlation": self.correlation, "chi2_dof": self.chi2_dof,
                "noise_sigma": self.noise_sigma, "n_data": self.n_data,
                "n_solves": self.n_solves, "wall_s": self.wall_s, "timings": self.timings,
                "converged": self.converged, "message": self.message,
                "warnings": list(self.warnings), "settings": self.settings.to_dict(),
                "diagnostics": self.diagnostics,
                "chi2_dof_records": self.chi2_dof_records,
                "data": {"kind": self.data.kind, "sigma": jsonable(self.data.sigma)},
                **({"section": {"kind": self.section_data.kind,
                                "sigma": self.section_data.sigma}}
                   if self.section_model is not None else {})}

    def figure(self, run=None, **style):
        """matplotlib Figure of the fit in phi: the measured diagram through the inverse of
        the fitted camera (offset, gain, flat field; row exposure factors divided out), the
        model as the camera sees it and the residual, data and model on one colour scale,
        and below the same for the cross-section when it was fitted too, r_b marked
        (:func:`mol_drum.inverse.data_model.fit_figure`; ``run`` and ``style``: ``cmap``,
        ``norm``, ``title`` are passed on). With row factors the fitted scene is solved once
        unless ``run`` (``solve(self.scene, ...)``) is given."""
        from .data_model import fit_figure

        return fit_figure(self, run, **style)

    def save(self, folder, *, overwrite: bool = False, provenance=None) -> list[Path]:
        """Write :data:`FILES` (and provenance.json) into ``folder``, all or nothing
        (:class:`mol_drum.io.runfolder.OutputFolder`: new, empty, or with ``overwrite`` a
        folder mol_drum wrote).

        Raises
        ------
        ValueError
            ``folder`` is refused; the scene cannot be written as TOML (a callable initial
            condition). Nothing is written then.
        """
        return OutputFolder(folder, force=overwrite, what="fit", provenance=provenance
                            ).write(functools.partial(write_fit_files, self))


def write_fit_files(res: FitResult, folder: Path) -> None:
    """Write :data:`FILES` (and :data:`SECTION_FILES` for a joint fit) into the existing
    ``folder`` (what :meth:`FitResult.save` writes)."""
    folder = Path(folder)
    grid, solver = res.settings.fitted_method()
    write_scene_file(folder / "scene_fitted.toml", res.scene, grid, solver, name="fitted")
    write_json(folder / "fit.json", res.to_json())
    res.model.to_csv(folder / "model_diagram.csv")
    res.residuals.to_csv(folder / "residuals.csv")
    if res.section_model is not None:
        res.section_model.to_csv(folder / SECTION_FILES[0])
        res.section_residuals.to_csv(folder / SECTION_FILES[1])
    res.figure().savefig(folder / "fit.png", dpi=120)


def __getattr__(name):
    if name == "load_fit":          # its home before it had a module of its own
        warnings.warn("mol_drum.inverse.result.load_fit is now mol_drum.inverse.load_fit "
                      "(mol_drum.inverse.fit_folder)", DeprecationWarning, stacklevel=2)
        from .fit_folder import load_fit

        return load_fit
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
