"""Command line of the inverse problem: ``fit`` (and ``track``, a deprecated alias of
``analyse``).

  python -m mol_drum fit INPUT [--scene S.toml] [--free D,A,B,h] [--tie T=S | --tie none]
                               [--photometry default|camera] [--blur-mm B]
                               [--affine fit|varpro|fixed] [--sigma S]
                               [--grid NX,NI,NS] [--scheme S] [--polish NX,NI,NS|none]
                               [--workers N] [--max-nfev N] [--quiet] --out DIR

INPUT and its options are those of ``analyse`` (:func:`mol_drum.analysis.cli.input_options`,
read by :func:`mol_drum.analysis.cli.read_input`): a ``diagram.csv`` (mol_drum's format), a
run folder holding one, an image (PNG/TIFF/JPEG, or ``--image``) or a figure with its
calibration ``--x-mm`` and ``--t-h``, or camera frames. ``fit`` writes fit.json,
scene_fitted.toml, model_diagram.csv, residuals.csv and fit.png; it checks DIR before any
work and writes it as ``run`` writes its folder (:mod:`mol_drum.io.runfolder`: new, empty or
with ``--force`` a folder mol_drum wrote; all or nothing; a finished result that cannot be
written is rescued), with provenance.json. ``track`` is ``analyse`` under its former name
(the same options and report folder, with a deprecation note).

:func:`register` adds both commands to an ``argparse`` sub-parser set (handlers return an exit
status; errors are mapped by :func:`mol_drum.io.cli.main`: 0 done, 1 failed, 2 bad input,
130 interrupted, 143 terminated); :func:`main` runs them on their own.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ..analysis import cli as analysis_cli
from ..analysis.diagram import Diagram
from ..batch.cli import add_engine_options, engine_from_args
from ..io.options import (
    add_grid_options,
    add_method_options,
    grid_from_args,
    parse_grid,
    solver_from_args,
)
from ..io.provenance import Provenance
from ..io.runfolder import OutputFolder
from ..io.scenefile import read_scene_file
from ..model.meta import scene_params
from ..numerics.method import Solver
from ..numerics.schemes import SCHEMES
from ..run.progress import StatusLine
from ..run.solve import solver_of
from .fitting import fit
from .photometry import AFFINE_MODES, EXPOSURES, ILLUMINATIONS, Photometry
from .result import write_fit_files
from .settings import (
    DEFAULT_FREE,
    FIT_GRID,
    FIT_SCHEME,
    POLISH_GRID,
    POLISH_SCHEME,
    TIME_BUDGET_S,
    FitLimits,
    Free,
    Polish,
)

__all__ = ["register", "main", "ALIASES", "read_diagram", "PHOTOMETRY_PRESETS"]

#: Short names accepted by --free and --tie: the ``alias`` of each parameter's metadata.
ALIASES = {i.alias: i.path for i in scene_params() if i.alias}
#: ``fit --photometry``: Photometry() built from the options, or Photometry.camera().
PHOTOMETRY_PRESETS = ("default", "camera")


def register(subparsers) -> None:
    """Add ``track`` (deprecated: ``analyse``) and ``fit`` to ``subparsers`` (from
    ``parser.add_subparsers()``)."""
    analysis_cli.add_options(subparsers.add_parser(
        "track", help="deprecated: the former name of analyse (the paper's analysis)"))
    # INPUT as analyse reads it; fit's own --exposure (the photometry's) replaces the frames'
    p = subparsers.add_parser("fit", help="fit the model's parameters to a diagram (and a "
                              "cross-section)", conflict_handler="resolve")
    analysis_cli.input_options(p)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: new, empty, or with --force a previous output")
    p.add_argument("--force", action="store_true",
                   help="replace a folder mol_drum wrote (only its own files)")
    analysis_cli.section_options(p)
    p.add_argument("--section-photometry", metavar="KEY=VALUE,...", default=None,
                   help="the cross-section's camera model, Photometry fields (e.g. "
                        "blur_mm=0,illumination=linear; default Photometry())")
    _fit_options(p)
    p.set_defaults(handler=_fit)
    _extend_analyse(subparsers)


def _fit_options(p) -> None:
    """The fit's own options (model, camera, grid, method, polish, limits) on ``p``."""
    p.add_argument("--scene", metavar="S.toml", help="scene of the fixed parameters "
                   "(default: the paper scene with the pulse centres of the first row)")
    p.add_argument("--free", default=",".join(DEFAULT_FREE), metavar="P,P,...",
                   help="free parameters, dotted paths or " + ", ".join(
                       f"{k}={v}" for k, v in ALIASES.items()) + " (default D,A,B,h)")
    p.add_argument("--tie", action="append", default=None, metavar="TARGET=SOURCE",
                   help="keep TARGET equal to SOURCE (repeatable; default Dr=D; 'none')")
    p.add_argument("--photometry", default="default", choices=PHOTOMETRY_PRESETS,
                   help="camera model: Photometry() with the options below, or the camera "
                        "preset Photometry.camera() (row exposure in the raw light, linear "
                        "flat field, the blur free unless --blur-mm is given; --illumination "
                        "and --exposure override its fields)")
    p.add_argument("--blur-mm", type=float, default=None,
                   help="camera blur sd (mm; default 0, with --photometry camera free)")
    p.add_argument("--affine", default="fit", choices=AFFINE_MODES,
                   help="offset and gain: fitted, projected out (varpro) or fixed 0 and 1")
    p.add_argument("--sigma", type=float, default=None,
                   help="noise sd of the values (default: estimated from the data)")
    add_grid_options(p, default=FIT_GRID, what="")
    add_method_options(p, default=Solver(scheme=FIT_SCHEME), what="")
    p.add_argument("--polish", default=None, metavar="NX,NI,NS|none",
                   help=f"finer-grid check and polish (default {POLISH_GRID.nx},"
                        f"{POLISH_GRID.n_inner},{POLISH_GRID.n_surface} {POLISH_SCHEME})")
    p.add_argument("--polish-scheme", default=POLISH_SCHEME, choices=sorted(SCHEMES))
    add_engine_options(p)       # --workers N | --dask ADDRESS|local: the Jacobian's solves
    p.add_argument("--polish-steps", type=int, default=2, metavar="N",
                   help="Gauss-Newton polish steps on the finer grid (default 2)")
    p.add_argument("--illumination", default=None, choices=tuple(ILLUMINATIONS),
                   help="flat field along x: offset and gain constant (default), linear or "
                        "quadratic")
    p.add_argument("--exposure", dest="row_exposure", default=None, choices=EXPOSURES,
                   help="one exposure (default), or a factor per row (flicker, a drifting "
                        "lamp)")
    p.add_argument("--time-budget", type=float, default=TIME_BUDGET_S, metavar="S",
                   help=f"wall-time budget of the fit (s, default {TIME_BUDGET_S:g})")
    p.add_argument("--max-nfev", type=int, default=30, help="optimiser evaluations")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--systematics", action="store_true",
                   help="also refit under the usual alternatives (camera model, finer polish, "
                        "D_i, pulse width, each half) and write systematics.csv")


def _extend_analyse(subparsers) -> None:
    """``analyse ... --fit DIR``: the fit of what ``analyse`` read (the diagram, and the
    section where given) with the fit's defaults, written into DIR; registered here, above
    the analysis layer, on the ``analyse`` parser when it exists."""
    p = subparsers.choices.get("analyse")
    if p is None:
        return
    p.add_argument("--fit", metavar="DIR", default=None,
                   help="also fit the model (fit's defaults) to what was read, into DIR")
    p.set_defaults(handler=_analyse_and_fit)


def _analyse_and_fit(args) -> int:
    if not getattr(args, "fit", None):
        return analysis_cli.analyse(args)
    defaults = argparse.ArgumentParser(add_help=False, conflict_handler="resolve")
    _fit_options(defaults)
    fit_args = argparse.Namespace(**{**vars(defaults.parse_args([])), "out": args.fit,
                                     "force": args.force, "quiet": args.quiet,
                                     "input": args.input, "scene": None, "section_photometry":
                                     None, "command": "fit", "argv": getattr(args, "argv", [])})
    out = _output(fit_args, "fit")          # both folders checked before any work
    return analysis_cli.analyse(args, then=lambda diagram, section: _fit_records(
        fit_args, diagram, section, out))


def main(argv=None) -> int:
    """Run ``track`` or ``fit`` as a program of its own (``argv`` starts with the command);
    returns the exit status."""
    from ..io.cli import main as cli_main

    return cli_main(sys.argv[1:] if argv is None else list(argv), extra=(register,))


def _read(args) -> Diagram:
    """The Diagram of ``args`` by :func:`mol_drum.analysis.cli.read_input` (the one reader of
    INPUT), its options and memory checked first (:func:`mol_drum.analysis.cli.check_reading`);
    ``analyse``'s options that ``args`` lacks take their defaults."""
    parser = argparse.ArgumentParser(add_help=False)
    analysis_cli.input_options(parser)
    full = parser.parse_args([str(args.input)])
    vars(full).update(vars(args))
    for name in ("section", "flat", "model"):     # analyse's own options, not fit's
        vars(full).setdefault(name, None)
    analysis_cli.check_reading(full, what="reading INPUT")   # before anything is read
    return analysis_cli.read_input(full)


def read_diagram(args) -> Diagram:
    """Deprecated: :func:`mol_drum.analysis.cli.read_input` is the one reader of INPUT.

    ``args`` may name the input ``diagram`` (the former positional) or ``input``.
    """
    warnings.warn("mol_drum.inverse.cli.read_diagram is now "
                  "mol_drum.analysis.cli.read_input", DeprecationWarning, stacklevel=2)
    given = argparse.Namespace(**vars(args))
    if not hasattr(given, "input"):
        given.input = given.diagram
    return _read(given)


def _output(args, what: str) -> OutputFolder:
    """The --out folder, checked before any work (:mod:`mol_drum.io.runfolder`)."""
    inputs = [args.input, getattr(args, "scene", None), getattr(args, "section", None)]
    return OutputFolder(args.out, force=args.force, what=what, rescue=True,
                        label="--out folder",
                        provenance=Provenance(args.command, ["python", "-m", "mol_drum",
                                                             *getattr(args, "argv", [])],
                                              inputs=[p for p in inputs if p and
                                                      Path(p).is_file()]))


def _fit(args) -> int:
    out = _output(args, "fit")              # checked before anything is read
    diagram = _read(args)
    section = analysis_cli.read_section(args, diagram)
    return _fit_records(args, diagram, section, out)


def _section_photometry(spec) -> Photometry:
    """``--section-photometry blur_mm=0,illumination=linear`` as a Photometry."""
    if not spec:
        return Photometry()
    fields = {}
    for item in spec.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--section-photometry must be KEY=VALUE,..., got {item!r}")
        try:
            fields[key.strip()] = float(value)
        except ValueError:
            fields[key.strip()] = value.strip()
    known = Photometry.__dataclass_fields__
    unknown = sorted(set(fields) - set(known))
    if unknown:
        raise ValueError(f"--section-photometry: unknown field(s) {', '.join(unknown)}; the "
                         f"fields are {', '.join(known)}")
    return Photometry(**fields)


def _fit_records(args, diagram, section, out) -> int:
    """Fit ``diagram`` (and ``section``) by the options ``args``; write into ``out``."""
    scene = read_scene_file(args.scene).scene if args.scene else None
    paths = tuple(ALIASES.get(n.strip(), n.strip()) for n in args.free.split(",") if n.strip())
    tie = None if args.tie is None else {} if args.tie == ["none"] else dict(
        _tie(t) for t in args.tie)
    free = Free(paths, tie=tie)
    grid = grid_from_args(args)
    solver = solver_from_args(args, Solver(scheme=FIT_SCHEME))
    polish = None if (args.polish or "").lower() == "none" else Polish(
        parse_grid(args.polish, "--polish") if args.polish else POLISH_GRID,
        solver_of(solver, scheme=args.polish_scheme), args.polish_steps)
    limits = FitLimits(max_nfev=args.max_nfev, time_budget_s=args.time_budget)
    engine, _ = engine_from_args(args)
    cross_section = None if section is None else (
        section, _section_photometry(getattr(args, "section_photometry", None)))
    progress = None if args.quiet else _FitProgress()
    photometry, free = _photometry(args, free)
    try:
        with engine as pool:
            res = fit(diagram, scene, free=free, photometry=photometry, grid=grid,
                      solver=solver, polish=polish, limits=limits, executor=pool,
                      progress=progress, cross_section=cross_section)
            spread = res.systematics(executor=pool) if args.systematics else None
    finally:
        if progress is not None:
            progress.close()
    out.write(functools.partial(_write_fit, res, spread))
    print(res.summary())
    if spread is not None:
        print(spread.summary())
    print(f"  output    fit.json, scene_fitted.toml, model_diagram.csv, residuals.csv, fit.png"
          f" in {out.shown}")
    if not res.converged:
        print(f"mol_drum: error: the fit did not converge ({res.message}); the folder holds "
              "the last point reached", file=sys.stderr)
        return 1
    return 0


def _photometry(args, free: Free) -> tuple[Photometry, Free]:
    """The diagram's camera model of ``--photometry`` and its field options, and ``free``
    with the blur added where the camera preset frees it."""
    fields = {k: v for k, v in (("illumination", args.illumination),
                                ("exposure", args.row_exposure)) if v is not None}
    if getattr(args, "photometry", "default") == "camera":
        if args.blur_mm is None:
            free = dataclasses.replace(free, paths=tuple(dict.fromkeys(
                free.paths + ("photometry.blur_mm",))))
            base = Photometry.camera()
        else:
            base = Photometry.camera(blur_mm=args.blur_mm)
        return dataclasses.replace(base, affine=args.affine, **fields), free
    return Photometry(blur_mm=args.blur_mm or 0.0, affine=args.affine, **fields), free


def _write_fit(res, spread, folder):
    write_fit_files(res, folder)
    if spread is not None:
        spread.write_csv(Path(folder) / "systematics.csv")


class _FitProgress(StatusLine):
    """Solves and cost of a fit on stderr: one line redrawn on a terminal, plain lines
    (at most one per stage change or 5 s) otherwise."""

    def __init__(self):
        super().__init__()
        self._last, self._stage = -float("inf"), None

    def update(self, done, total, **info):
        stage, cost = info.get("stage", ""), info.get("cost", float("nan"))
        now = time.perf_counter()
        if not self.tty and stage == self._stage and now - self._last < 5.0:
            return
        self._last, self._stage = now, stage
        text = f"mol_drum fit: {done:g} of ~{total:g} solves ({stage})"
        if np.isfinite(cost):
            text += f", cost {cost:.6g}"
        self.write_status(text, finished=False)


def _tie(text):
    if "=" not in text:
        raise ValueError(f"--tie must be TARGET=SOURCE, got {text!r}")
    t, s = (ALIASES.get(v.strip(), v.strip()) for v in text.split("=", 1))
    return t, s


if __name__ == "__main__":
    sys.exit(main())
