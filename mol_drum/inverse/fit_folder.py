"""Reading a fit folder back: :func:`load_fit`, which trusts nothing of what it reads.

Every field of ``fit.json`` is type-checked, both diagrams must parse and lie on one grid,
the scene must read, and the files must agree with each other (values against
``scene_fitted.toml``, durations, the section's time and radii, counts >= 0); every error
is one ``ValueError`` naming the folder and the file. The folder's layout is
:data:`mol_drum.inverse.result.FILES` (and ``SECTION_FILES`` for a joint fit), written by
:meth:`mol_drum.inverse.result.FitResult.save`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._checks import require_number
from ..analysis.cross_section import CrossSection
from ..analysis.diagram import Diagram
from ..io.scenefile import read_scene_file
from .result import FILES, SECTION_FILES, FitResult
from .settings import FitSettings

__all__ = ["load_fit"]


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
    """fit.json's values that its types alone do not check: the data's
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
    """The files of one fit folder agree: fit.json's values are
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
