"""The outcome of a fit: the fitted scene, values with uncertainties, diagnostics, files.

A fit folder (:meth:`FitResult.save`, :func:`load_fit`):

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
``fit.png``                data | model | residual (both records in a joint fit)
``section_model.csv``      with a cross-section in the fit: its fitted model through its
                           camera (:meth:`mol_drum.CrossSection.to_csv` format)
``section_residuals.csv``  and its data - model, same format
=========================  ============================================================
"""

from __future__ import annotations

import functools
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import require_number
from ..analysis.cross_section import CrossSection
from ..analysis.diagram import Diagram
from ..io.provenance import jsonable, write_json
from ..io.runfolder import OutputFolder
from ..io.scenefile import read_scene_file, write_scene_file
from ..model.scene import Scene
from ..numerics.edges import edges_from_centres
from .photometry import Photometry
from .settings import FitSettings

__all__ = ["FitResult", "load_fit", "FILES", "SECTION_FILES"]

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

    def figure(self):
        """matplotlib Figure: data | model | residual (x across, time downward), and below
        the same for the cross-section when it was fitted too."""
        from matplotlib.figure import Figure

        two = self.section_model is not None
        fig = Figure(figsize=(11.0, 6.6 if two else 4.2), layout="constrained")
        grid = fig.subplots(2 if two else 1, 3, squeeze=False,
                            gridspec_kw={"height_ratios": [2, 1]} if two else None)
        e, t = self.data.x_edges, self.data.t
        te = edges_from_centres(t, ends="half")
        res = np.where(self.data.valid, self.residuals.values, np.nan)
        _three(fig, grid[0], e, te, self.data.values, self.model.values, res,
               self.noise_sigma, f"diagram, chi2/dof "
               f"{self.chi2_dof_records.get('photometry', self.chi2_dof):.3f}")
        grid[0][0].set_ylabel("t (h)")
        for ax in grid[0]:
            ax.set_ylim(te[-1], te[0])
        if two:
            cs = self.section_data
            sig = self.diagnostics.get("cross_section_sigma") or np.nanstd(
                self.section_residuals.values)
            _three(fig, grid[1], cs.x_edges, cs.r_edges, np.asarray(cs.values, float),
                   self.section_model.values, self.section_residuals.values, sig,
                   f"cross-section at {cs.t_h:g} h, chi2/dof "
                   f"{self.chi2_dof_records.get('cross_section', float('nan')):.3f}")
            grid[1][0].set_ylabel("r (mm)")
        fig.suptitle(f"fit: chi2/dof {self.chi2_dof:.3f}, " + ", ".join(
            f"{n.split('.')[-1]} {v:.4g}" for n, v in list(self.values.items())[:4]),
            fontsize=9)
        return fig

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


def _three(fig, axes, xe, ye, data, model, res, sigma, label):
    """data | model | residual panels of one record."""
    lo, hi = np.nanpercentile(data, [0.5, 99.5])
    lim = 4 * sigma if sigma and sigma > 0 else np.nanmax(np.abs(res))
    panels = [(f"data ({label})", data, "gray", lo, hi), ("model", model, "gray", lo, hi),
              ("residual (data - model)", res, "RdBu_r", -lim, lim)]
    for ax, (title, v, cmap, a, b) in zip(axes, panels):
        img = ax.pcolormesh(xe, ye, v, cmap=cmap, vmin=a, vmax=b, shading="flat",
                            rasterized=True)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x (mm)")
        fig.colorbar(img, ax=ax, location="bottom", shrink=0.8, pad=0.02)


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


def load_fit(folder) -> FitResult:
    """The FitResult saved in ``folder``; ``data`` is rebuilt as model + residuals, and so
    is ``section_data`` of a joint fit (from :data:`SECTION_FILES`).

    Nothing in the folder is trusted, as :func:`mol_drum.load` trusts nothing of a run
    folder: every field of ``fit.json`` is type-checked, both diagrams must parse and lie on
    one grid of x and t, and the scene must read.

    Raises
    ------
    ValueError
        One message naming the folder and the file: a file of :data:`FILES` (other than
        fit.png) missing, not UTF-8, not parsing, a field missing or of the wrong type, or
        residuals on another grid than the model; for a joint fit (``section`` in fit.json)
        the same of the section's files.
    """
    folder = Path(folder)
    for f in FILES[:-1]:
        if not (folder / f).is_file():
            raise ValueError(f"{folder} does not hold a mol_drum fit: {f} is missing")
    try:
        return _read_fit(folder)
    except _Damaged as exc:
        raise ValueError(f"{folder} is not a readable mol_drum fit: {exc}") from None


class _Damaged(Exception):
    pass


def _read_fit(folder: Path) -> FitResult:
    info = _fit_json(folder / "fit.json")
    _check_json(info)
    kind, sigma = info["data"]["kind"], info["data"]["sigma"]
    sigma = None if sigma is None else np.asarray(sigma, float)
    diagrams = {}
    for name in ("model_diagram.csv", "residuals.csv"):
        try:
            diagrams[name] = Diagram.from_csv(folder / name, kind=kind, sigma=sigma)
        except (OSError, ValueError) as exc:
            raise _Damaged(f"{name}: {exc}") from None
    model, residuals = diagrams["model_diagram.csv"], diagrams["residuals.csv"]
    if model.values.shape != residuals.values.shape or not (
            np.array_equal(model.x, residuals.x) and np.array_equal(model.t, residuals.t)):
        raise _Damaged(f"residuals.csv ({residuals.values.shape[0]} rows x "
                       f"{residuals.values.shape[1]}) is not on the x and t of "
                       f"model_diagram.csv ({model.values.shape[0]} x {model.values.shape[1]})")
    try:
        model = Diagram(model.x, model.t, model.values, kind=kind, sigma=sigma,
                        mask=residuals.mask)
        data = Diagram(model.x, model.t, model.values + np.nan_to_num(residuals.values),
                       kind=kind, sigma=sigma, mask=residuals.mask)
    except ValueError as exc:
        raise _Damaged(f"fit.json data.sigma: {exc}") from None
    try:
        scene = read_scene_file(folder / "scene_fitted.toml").scene
    except (OSError, ValueError) as exc:
        raise _Damaged(f"scene_fitted.toml: {exc}") from None
    fields = {k: info[k] for k in ("values", "stderr", "covariance", "correlation",
                                   "chi2_dof", "noise_sigma", "n_solves", "wall_s",
                                   "timings", "converged", "message", "chi2_dof_records")}
    fields["warnings"] = tuple(info["warnings"])
    fields["settings"], fields["diagnostics"] = _settings(info)
    if "section" in info:
        fields.update(_read_section(folder, info["section"]))
    result = FitResult(scene=scene, data=data, model=model, residuals=residuals, **fields)
    _check_consistent(result)
    return result


def _settings(info: dict) -> tuple[FitSettings, dict]:
    """fit.json's settings and diagnostics; a fit saved before FitSettings kept both in one
    dict, whose keys beyond the settings' are its diagnostics."""
    d = info["settings"]
    try:
        settings = FitSettings.from_dict(d)
    except (KeyError, TypeError, ValueError) as exc:
        raise _Damaged(f"settings: {exc}") from None
    if "diagnostics" in info:
        if not isinstance(info["diagnostics"], dict):
            raise _Damaged(f"diagnostics must be a dict, got {info['diagnostics']!r}")
        return settings, info["diagnostics"]
    return FitSettings.split(d)


def _read_section(folder: Path, about: dict) -> dict:
    """section_data, section_model, section_residuals of a joint fit's folder."""
    read = {}
    for name in SECTION_FILES:
        if not (folder / name).is_file():
            raise _Damaged(f"fit.json names a cross-section but {name} is missing")
        try:
            read[name] = CrossSection.from_csv(folder / name)
        except ValueError as exc:
            raise _Damaged(f"{name}: {exc}") from None
    model, residuals = read[SECTION_FILES[0]], read[SECTION_FILES[1]]
    if model.shape != residuals.shape or not (
            np.array_equal(model.x, residuals.x) and np.array_equal(model.r, residuals.r)):
        raise _Damaged(f"{SECTION_FILES[1]} ({residuals.shape[0]} x {residuals.shape[1]}) is "
                       f"not on the x and r of {SECTION_FILES[0]} ({model.shape[0]} x "
                       f"{model.shape[1]})")
    faces = {"x_faces": model.x_faces, "r_faces": model.r_faces}
    try:
        data = CrossSection(model.x, model.r, model.values + np.nan_to_num(residuals.values),
                            t_h=model.t_h, kind=about["kind"], sigma=about["sigma"],
                            valid=residuals.valid, **faces)
    except (KeyError, TypeError, ValueError) as exc:
        raise _Damaged(f"fit.json section: {exc}") from None
    return {"section_data": data, "section_model": model, "section_residuals": residuals}


def _fit_json(path: Path) -> dict:
    """fit.json, every field checked (numbers written as null when not finite)."""
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise _Damaged(f"{path.name} is not UTF-8 text ({exc.reason} at byte {exc.start})") \
            from None
    except RecursionError:
        raise _Damaged(f"{path.name} is nested too deeply to be a fit's record") from None
    except (OSError, ValueError) as exc:
        raise _Damaged(f"{path.name} does not parse: {exc}") from None
    if not isinstance(info, dict):
        raise _Damaged(f"{path.name} holds a JSON {type(info).__name__}, not an object")
    try:
        names = list(_table(info, "values", ()))
        info["values"] = _table(info, "values", names)
        info["stderr"] = _table(info, "stderr", names)
        for key in ("covariance", "correlation"):
            matrix = _field(info, key, dict)
            if set(matrix) != set(names):
                raise _Damaged(f"{key} is not over the parameters {names}")
            info[key] = {n: _table(matrix, n, names, f"{key}.{n}") for n in names}
        for key in ("chi2_dof", "noise_sigma", "wall_s"):
            info[key] = _number(info, key)
        info["n_solves"] = _number(info, "n_solves", integer=True)
        for key, kind in (("timings", dict), ("converged", bool), ("message", str),
                          ("warnings", list), ("settings", dict), ("data", dict)):
            _field(info, key, kind)
        info["chi2_dof_records"] = _table(info, "chi2_dof_records", ()) \
            if "chi2_dof_records" in info else {}      # folders of before it was saved
        if "section" in info:
            _field(info, "section", dict)
        if not all(isinstance(w, str) for w in info["warnings"]):
            raise _Damaged("warnings must be a list of strings")
        _field(info["data"], "kind", str, "data.kind")
        sigma = info["data"].get("sigma")
        if sigma is not None and not isinstance(sigma, (int, float, list)) or \
                isinstance(sigma, bool):
            raise _Damaged(f"data.sigma must be null, a number or a list, got {sigma!r}")
        info["data"]["sigma"] = sigma
    except _Damaged as exc:
        raise _Damaged(f"{path.name}: {exc}") from None
    return info


def _field(table: dict, key: str, kind, where: str | None = None):
    if key not in table:
        raise _Damaged(f"{where or key} is missing")
    if not isinstance(table[key], kind) or kind is not bool and isinstance(table[key], bool):
        raise _Damaged(f"{where or key} must be a {kind.__name__}, got {table[key]!r}")
    return table[key]


def _number(table: dict, key: str, where: str | None = None, *, integer: bool = False):
    """A number of fit.json; null stands for a non-finite value (nan)."""
    if key not in table:
        raise _Damaged(f"{where or key} is missing")
    if table[key] is None and not integer:
        return float("nan")
    try:
        return require_number(where or key, table[key], integer=integer)
    except ValueError as exc:
        raise _Damaged(str(exc)) from None


def _table(info: dict, key: str, names, where: str | None = None) -> dict:
    """``{parameter: number}``, over exactly ``names`` when they are given."""
    table = _field(info, key, dict, where)
    if names and set(table) != set(names):
        raise _Damaged(f"{where or key} is not over the parameters {list(names)}")
    return {n: _number(table, n, f"{where or key}.{n}") for n in table}


def _check_json(info: dict) -> None:
    """fit.json's values that its types alone do not check (reliability-3 R3-11): the data's
    kind and sigma (a number or an array of numbers), counts, times and errors >= 0."""
    from .._checks import require_choice
    from ..analysis.diagram import KINDS

    try:
        require_choice("data.kind", info["data"]["kind"], KINDS)
        sigma = info["data"]["sigma"]
        if sigma is not None:
            try:
                a = np.asarray(sigma, dtype=float)
            except (TypeError, ValueError):
                a = None
            if a is None or a.ndim > 2 or not np.all(a[np.isfinite(a)] > 0):
                raise ValueError(f"data.sigma must be null, a number > 0 or a table of "
                                 f"them, got {sigma!r:.80}")
        for key in ("n_solves", "wall_s", "chi2_dof", "noise_sigma"):
            _not_negative(key, info[key])
        for name, v in info["stderr"].items():
            _not_negative(f"stderr.{name}", v)
        for name, v in info["timings"].items():
            _not_negative(f"timings.{name}", v)
    except ValueError as exc:
        raise _Damaged(f"fit.json: {exc}") from None


def _not_negative(name, value):
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return
    require_number(name, value, 0.0)


def _check_consistent(res: FitResult) -> None:
    """The files of one fit folder agree (reliability-3 R3-11): fit.json's values are
    scene_fitted.toml's, the scene lasts as long as the diagram, and the section's files
    share one time that lies within the record, inside the drum."""
    from ..analysis.consistency import check_section
    from ..model import paths

    for name, value in res.values.items():
        try:
            held = float(paths.get(res.scene, name))
        except (KeyError, ValueError, TypeError, IndexError):
            continue                                  # a camera parameter: not in the scene
        if np.isfinite(value) and not np.isclose(value, held, rtol=1e-9, atol=1e-12):
            raise _Damaged(f"fit.json values.{name} = {value!r}, but scene_fitted.toml holds "
                           f"{held!r}: the two files are not of one fit")
    t = res.data.t
    slack = 0.5 * float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if res.scene.duration < t[-1] - slack:
        raise _Damaged(f"scene_fitted.toml: duration = {res.scene.duration:g} h, but "
                       f"model_diagram.csv runs to {t[-1]:g} h")
    if res.section_model is None:
        return
    t_model, t_res = res.section_model.t_h, res.section_residuals.t_h
    if t_model != t_res:
        raise _Damaged(f"{SECTION_FILES[1]}: t_h = {t_res:g} h, but {SECTION_FILES[0]} "
                       f"holds {t_model:g} h")
    saved = res.settings.section_t_h
    if saved is not None and not np.isclose(saved, t_model):
        raise _Damaged(f"{SECTION_FILES[0]}: t_h = {t_model:g} h, but fit.json "
                       f"settings.cross_section_t_h = {saved:g} h")
    try:
        check_section(res.section_model, diagram=res.data, geometry=res.scene.geometry,
                      names={"x": "x", "r": "r", "t": "t_h"})
    except ValueError as exc:
        raise _Damaged(f"{SECTION_FILES[0]}: {exc}") from None
