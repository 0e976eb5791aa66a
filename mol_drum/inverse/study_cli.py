"""Command line of a study: ``python -m mol_drum study STUDY.toml --out DIR``.

  python -m mol_drum study STUDY.toml [--workers N | --dask ADDRESS] [--force]
      [--systematics [VARIANTS]] --out DIR

STUDY.toml lists the records and the shared and scaled parameters; file names are relative
to the TOML's folder::

    free = ["D", "A1", "h"]                  # dotted paths or the fit's short names
    shared = ["h"]
    [scale]
    "flow.A[0]" = "omega"                    # base x omega; ["omega", "power"] fits an exponent
    [fit]                                    # optional: grid, scheme, polish ("none" or
    grid = [172, 6, 4]                       # [nx, ni, ns]), polish_steps, max_nfev,
    polish = "none"                          # time_budget_s
    [[record]]
    name = "slow"
    diagram = "slow.csv"                     # a diagram CSV or an image (x_mm, t_h, channel,
    kind = "intensity"                       # invert, crop); or frames = "folder" with
    scene = "slow.toml"                      # frame_options = {x_mm=..., cols=..., rows=...}
    factors = {omega = 1.0}
    photometry = {blur_mm = 1.5}             # optional; section = "cs.csv" too

The command reads and checks the whole TOML and the --out folder before any solve, and writes
the folder of :meth:`~mol_drum.inverse.study_result.StudyResult.save` as ``run`` writes its
own (:mod:`mol_drum.io.runfolder`: new, empty or with ``--force`` a folder mol_drum wrote;
all or nothing; a finished result that cannot be written is rescued), with provenance.json.
Exit status: 0 done, 1 not converged or failed, 2 bad input (one line).
"""

from __future__ import annotations

import functools
import inspect
import sys
import tomllib
from pathlib import Path

from .._checks import require_choice, require_flag, require_number
from ..analysis.cross_section import CrossSection
from ..analysis.diagram import Diagram
from ..batch.cli import add_engine_options, engine_from_args
from ..io.provenance import Provenance
from ..io.runfolder import OutputFolder
from ..io.scenefile import read_scene_file
from ..numerics.grid import Grid
from ..run.solve import solver_of
from .cli import ALIASES
from .photometry import Photometry
from .settings import DEFAULT_FREE, FIT_SOLVER, POLISH_GRID, FitLimits, Free, Polish
from .start import default_scene
from .study import Record, fit_study
from .study_result import write_study_files
from .study_systematics import WITHOUT
from .systematics import VARIANTS

__all__ = ["register", "read_study", "STUDY_KEYS", "RECORD_KEYS", "FIT_KEYS"]

STUDY_KEYS = ("free", "shared", "scale", "tie", "fit", "record")
RECORD_KEYS = ("name", "diagram", "frames", "frame_options", "kind", "sigma", "x_mm", "t_h",
               "channel", "invert", "crop", "section", "section_photometry", "scene",
               "factors", "photometry")
FIT_KEYS = ("grid", "scheme", "polish", "polish_scheme", "polish_steps", "max_nfev",
            "time_budget_s")
_IMAGES = {".png", ".tif", ".tiff", ".jpg", ".jpeg"}


def register(subparsers) -> None:
    """Add ``study`` to ``subparsers`` (from ``parser.add_subparsers()``)."""
    p = subparsers.add_parser("study", help="fit several records together: shared "
                              "parameters and scaling laws")
    p.add_argument("study", metavar="STUDY.toml", help="the records and the declarations")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: new, empty, or with --force a previous output")
    p.add_argument("--force", action="store_true",
                   help="replace a folder mol_drum wrote (only its own files)")
    p.add_argument("--systematics", nargs="?", const="all", metavar="VARIANTS",
                   help="also refit the study under the usual alternatives (each record's "
                        "camera model, finer polish, D_i, pulse width, each half, each "
                        "record left out), or only the comma-separated VARIANTS "
                        "(e.g. exposure,without:w1), and write systematics.csv")
    add_engine_options(p)       # --workers N | --dask ADDRESS|local: the records' solves
    p.set_defaults(handler=_study)


def _variants(text, records):
    """--systematics: None (not asked), "all" (every variant) or checked names, before
    any solve."""
    if text is None or text == "all":
        return text
    allowed = list(VARIANTS) + [f"{WITHOUT}{r.name}" for r in records]
    return [require_choice("--systematics", v.strip(), allowed) for v in text.split(",")]


def _study(args) -> int:
    records, options, inputs = read_study(args.study)
    variants = _variants(getattr(args, "systematics", None), records)
    engine, _ = engine_from_args(args)
    out = OutputFolder(args.out, force=args.force, what="study", rescue=True,
                       label="--out folder",
                       provenance=Provenance(args.command, ["python", "-m", "mol_drum",
                                                            *getattr(args, "argv", [])],
                                             inputs=inputs))
    with engine as pool:
        res = fit_study(records, executor=pool, **options)
        spread = None if variants is None else res.systematics(
            None if variants == "all" else variants, executor=pool)
    out.write(functools.partial(write_study_files, res, systematics=spread))
    print(res.summary(spread))
    print(f"  output    study.json, summary.csv, study.png, "
          f"{'' if spread is None else 'systematics.csv, '}records/ in {out.shown}")
    if not res.converged:
        print(f"mol_drum: error: the study did not converge ({res.message}); the folder "
              "holds the last point reached", file=sys.stderr)
        return 1
    return 0


def read_study(path) -> tuple[list, dict, list]:
    """(records, keywords of :func:`~mol_drum.inverse.fit_study`, input files) of a study
    TOML; ValueError naming the file and the key."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"STUDY {path} does not exist or is not a file")
    try:
        info = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is not valid TOML: {_line(exc)}") from None
    _keys(info, STUDY_KEYS, str(path))
    tables = info.get("record")
    if not isinstance(tables, list) or not tables or \
            not all(isinstance(t, dict) for t in tables):
        raise ValueError(f"{path} lists no records: give one [[record]] table per record")
    base, inputs = path.parent, [str(path)]
    records = [_record(t, base, f"{path} record {i + 1}", inputs)
               for i, t in enumerate(tables)]
    options = dict(free=_paths(info.get("free", None), f"{path}: free"),
                   shared=_paths(info.get("shared", []), f"{path}: shared"),
                   scale=_scale(info.get("scale", {}), str(path)))
    if options["free"] is None:
        del options["free"]
    if "tie" in info:
        tie = info["tie"]
        if not isinstance(tie, dict):
            raise ValueError(f"{path}: tie must be a table target = source")
        tie = {ALIASES.get(k, k): ALIASES.get(v, v) for k, v in tie.items()}
        options["free"] = Free(options.get("free", DEFAULT_FREE), tie=tie)
    options.update(_fit_table(info.get("fit", {}), f"{path} [fit]"))
    return records, options, inputs


def _line(exc) -> str:
    return " ".join(str(exc).split())


def _keys(table, allowed, where) -> None:
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table")
    for key in table:
        require_choice(f"{where}: key", key, allowed)


def _paths(value, where):
    if value is None:
        return None
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{where} must be a list of dotted paths, got {value!r}")
    return tuple(ALIASES.get(v, v) for v in value)


def _scale(table, where) -> dict:
    if not isinstance(table, dict):
        raise ValueError(f"{where}: scale must be a table path = factor")
    out = {}
    for key, law in table.items():
        if isinstance(law, list):
            law = tuple(law)
        out[ALIASES.get(key, key)] = law
    return out


def _fit_table(table, where) -> dict:
    _keys(table, FIT_KEYS, where)
    out = {}
    solver = FIT_SOLVER
    if "scheme" in table:
        solver = solver_of(solver, scheme=str(table["scheme"]))
    out["solver"] = solver
    if "grid" in table:
        out["grid"] = _grid(table["grid"], f"{where} grid")
    polish = table.get("polish", None)
    if isinstance(polish, str) and polish.lower() == "none":
        out["polish"] = None
    else:
        fine = solver_of(solver, scheme=str(table.get("polish_scheme", "vanleer")))
        steps = require_number(f"{where} polish_steps", table.get("polish_steps", 2), 0,
                               integer=True)
        out["polish"] = Polish(POLISH_GRID if polish is None else
                               _grid(polish, f"{where} polish"), fine, steps)
    limits = {}
    if "max_nfev" in table:
        limits["max_nfev"] = require_number(f"{where} max_nfev", table["max_nfev"], 1,
                                            integer=True)
    if "time_budget_s" in table:
        limits["time_budget_s"] = require_number(f"{where} time_budget_s",
                                                 table["time_budget_s"], 0, lo_open=True)
    out["limits"] = FitLimits(**limits)
    return out


def _grid(value, where) -> Grid:
    if not (isinstance(value, list) and len(value) == 3):
        raise ValueError(f"{where} must be [nx, n_inner, n_surface], got {value!r}")
    try:
        return Grid(*(require_number(where, v, 1, integer=True) for v in value))
    except ValueError as exc:
        raise ValueError(f"{where}: {_line(exc)}") from None


def _file(base, value, where, inputs) -> Path:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where} must be a file name, got {value!r}")
    p = Path(value) if Path(value).is_absolute() else base / value
    if not p.exists():
        raise ValueError(f"{where}: {value} does not exist (relative to {base})")
    if p.is_file():
        inputs.append(str(p))
    return p


def _record(table, base, where, inputs) -> Record:
    _keys(table, RECORD_KEYS, where)
    if "name" not in table:
        raise ValueError(f"{where} has no name")
    where = f"{where} ({table['name']!r})"
    diagram = _diagram(table, base, where, inputs)
    scene = read_scene_file(_file(base, table["scene"], f"{where} scene", inputs)).scene \
        if "scene" in table else default_scene(diagram)
    section = None
    if "section" in table:
        cs = CrossSection.from_csv(_file(base, table["section"], f"{where} section", inputs))
        section = (cs, _photometry(table.get("section_photometry", {}),
                                   f"{where} section_photometry"))
    factors = table.get("factors", {})
    if not isinstance(factors, dict):
        raise ValueError(f"{where}: factors must be a table name = number")
    return Record(diagram, scene, section, name=table["name"], factors=factors,
                  photometry=_photometry(table.get("photometry", {}), f"{where} photometry"))


def _photometry(table, where) -> Photometry:
    _keys(table, tuple(inspect.signature(Photometry).parameters), where)
    try:
        return Photometry(**table)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {_line(exc)}") from None


def _diagram(table, base, where, inputs) -> Diagram:
    sigma = table.get("sigma")
    if sigma is not None:
        sigma = require_number(f"{where} sigma", sigma, 0, lo_open=True)
    if ("frames" in table) == ("diagram" in table):
        raise ValueError(f"{where} needs one of diagram = FILE or frames = FOLDER")
    if "frames" in table:
        options = table.get("frame_options", {})
        allowed = [k for k in inspect.signature(Diagram.from_frames).parameters
                   if k not in ("cls", "frames", "progress")]
        _keys(options, allowed, f"{where} frame_options")
        return Diagram.from_frames(_file(base, table["frames"], f"{where} frames", inputs),
                                   **options)
    p = _file(base, table["diagram"], f"{where} diagram", inputs)
    if p.suffix.lower() in _IMAGES:
        if "x_mm" not in table or "t_h" not in table:
            raise ValueError(f"{where}: an image needs x_mm = [left, right] and t_h = "
                             "[top, bottom] (positions of the outer pixel edges)")
        return Diagram.from_image(p, x_mm=tuple(table["x_mm"]), t_h=tuple(table["t_h"]),
                                  channel=table.get("channel", "luma"),
                                  invert=require_flag(f"{where} invert",
                                                      table.get("invert", False)),
                                  crop=table.get("crop"), sigma=sigma)
    return Diagram.from_csv(p, kind=table.get("kind", "phi"), sigma=sigma)
