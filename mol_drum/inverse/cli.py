"""Command line of the inverse problem: ``track`` (the paper's analysis) and ``fit``.

  python -m mol_drum track DIAGRAM [--image --x-mm A,B --t-h A,B --channel C --invert
                                    --crop R0,R1,C0,C1] --out DIR
  python -m mol_drum fit DIAGRAM [--scene S.toml] [--free D,A,B,h] [--tie T=S | --tie none]
                                 [--blur-mm B] [--affine fit|varpro|fixed] [--sigma S]
                                 [--grid NX,NI,NS] [--scheme S] [--polish NX,NI,NS|none]
                                 [--workers N] [--max-nfev N] [--quiet] --out DIR

DIAGRAM is a ``diagram.csv`` (mol_drum's format), a run folder holding one, or an image
(PNG/TIFF/JPEG, or ``--image``) with its calibration ``--x-mm`` and ``--t-h`` (outer pixel
edges). ``track`` writes tracks.csv, velocity_fit.json, diffusivity.json and tracks.png;
``fit`` writes fit.json, scene_fitted.toml, model_diagram.csv, residuals.csv and fit.png.
Both check DIR before any work and write it as ``run`` writes its folder
(:mod:`mol_drum.io.runfolder`: new, empty or with ``--force`` a folder mol_drum wrote; all or
nothing; a finished result that cannot be written is rescued), with provenance.json.

:func:`register` adds both commands to an ``argparse`` sub-parser set (handlers return an exit
status; errors are mapped by :func:`mol_drum.io.cli.main`: 0 done, 1 failed, 2 bad input,
130 interrupted, 143 terminated); :func:`main` runs them on their own.
"""

from __future__ import annotations

import functools
import sys
import time
from pathlib import Path

import numpy as np

from ..analysis.diagram import CHANNELS, Diagram
from ..analysis.diffusivity import paper_estimates
from ..batch.cli import add_engine_options, engine_from_args
from ..io.options import (
    add_grid_options,
    add_method_options,
    grid_from_args,
    parse_grid,
    parse_numbers,
    solver_from_args,
)
from ..io.provenance import Provenance, write_json
from ..io.runfolder import OutputFolder
from ..io.scenefile import read_scene_file
from ..model.meta import scene_params
from ..numerics.method import Solver
from ..numerics.schemes import SCHEMES
from ..run.progress import StatusLine
from ..run.solve import solver_of
from .fit import DEFAULT_FREE, FIT_GRID, FIT_SCHEME, POLISH_GRID, POLISH_SCHEME, TIME_BUDGET_S, fit
from .photometry import AFFINE_MODES, EXPOSURES, ILLUMINATIONS, Photometry
from .result import write_fit_files
from .settings import FitLimits, Polish

__all__ = ["register", "main", "ALIASES", "read_diagram"]

#: Short names accepted by --free and --tie: the ``alias`` of each parameter's metadata.
ALIASES = {i.alias: i.path for i in scene_params() if i.alias}

_IMAGE_SUFFIXES = {".png", ".tif", ".tiff", ".jpg", ".jpeg"}


def register(subparsers) -> None:
    """Add ``track`` and ``fit`` to ``subparsers`` (from ``parser.add_subparsers()``)."""
    track = subparsers.add_parser("track", help="the paper's analysis: pulse tracks, Eq. (3), D")
    _input_options(track)
    track.set_defaults(handler=_track)
    p = subparsers.add_parser("fit", help="fit the model's parameters to a diagram")
    _input_options(p)
    p.add_argument("--scene", metavar="S.toml", help="scene of the fixed parameters "
                   "(default: the paper scene with the pulse centres of the first row)")
    p.add_argument("--free", default=",".join(DEFAULT_FREE), metavar="P,P,...",
                   help="free parameters, dotted paths or " + ", ".join(
                       f"{k}={v}" for k, v in ALIASES.items()) + " (default D,A,B,h)")
    p.add_argument("--tie", action="append", default=None, metavar="TARGET=SOURCE",
                   help="keep TARGET equal to SOURCE (repeatable; default Dr=D; 'none')")
    p.add_argument("--blur-mm", type=float, default=0.0, help="camera blur sd (mm)")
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
    p.add_argument("--illumination", default="uniform", choices=tuple(ILLUMINATIONS),
                   help="flat field along x: offset and gain constant, linear or quadratic")
    p.add_argument("--exposure", default="uniform", choices=EXPOSURES,
                   help="one exposure, or a factor per row (flicker, a drifting lamp)")
    p.add_argument("--time-budget", type=float, default=TIME_BUDGET_S, metavar="S",
                   help=f"wall-time budget of the fit (s, default {TIME_BUDGET_S:g})")
    p.add_argument("--max-nfev", type=int, default=30, help="optimiser evaluations")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--systematics", action="store_true",
                   help="also refit under the usual alternatives (camera model, finer polish, "
                        "D_i, pulse width, each half) and write systematics.csv")
    p.set_defaults(handler=_fit)


def main(argv=None) -> int:
    """Run ``track`` or ``fit`` as a program of its own (``argv`` starts with the command);
    returns the exit status."""
    from ..io.cli import main as cli_main

    return cli_main(sys.argv[1:] if argv is None else list(argv), extra=(register,))


def _input_options(p):
    p.add_argument("diagram", metavar="DIAGRAM",
                   help="diagram.csv, a run folder, or an image (PNG/TIFF/JPEG)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: new, empty, or with --force a previous output")
    p.add_argument("--force", action="store_true",
                   help="replace a folder mol_drum wrote (only its own files)")
    p.add_argument("--image", action="store_true", help="DIAGRAM is an image")
    p.add_argument("--x-mm", metavar="LEFT,RIGHT", help="image: x of the outer pixel edges")
    p.add_argument("--t-h", metavar="TOP,BOTTOM", help="image: t of the outer pixel edges")
    p.add_argument("--channel", default="luma", choices=CHANNELS, help="image channel")
    p.add_argument("--invert", action="store_true", help="image: tracer dark on light")
    p.add_argument("--crop", metavar="R0,R1,C0,C1", help="image: keep these pixels")
    p.add_argument("--kind", choices=("phi", "intensity"), default=None,
                   help="what a CSV's values are (default phi)")


def read_diagram(args) -> Diagram:
    """The Diagram named on the command line (ValueError naming the bad option)."""
    path = Path(args.diagram)
    sigma = getattr(args, "sigma", None)
    if path.is_dir():
        path = path / "diagram.csv"
    if not path.exists():
        raise ValueError(f"DIAGRAM {path} does not exist")
    if args.image or path.suffix.lower() in _IMAGE_SUFFIXES:
        if args.x_mm is None or args.t_h is None:
            raise ValueError("an image needs its calibration: --x-mm LEFT,RIGHT and "
                             "--t-h TOP,BOTTOM (positions of the outer pixel edges)")
        return Diagram.from_image(path, x_mm=parse_numbers("--x-mm", args.x_mm, 2),
                                  t_h=parse_numbers("--t-h", args.t_h, 2),
                                  channel=args.channel, invert=args.invert,
                                  crop=parse_numbers("--crop", args.crop, 4, int) if args.crop
                                  else None, sigma=sigma)
    return Diagram.from_csv(path, kind=args.kind or "phi", sigma=sigma)


def _output(args, what: str) -> OutputFolder:
    """The --out folder, checked before any work (:mod:`mol_drum.io.runfolder`)."""
    inputs = [args.diagram, getattr(args, "scene", None)]
    return OutputFolder(args.out, force=args.force, what=what, rescue=True,
                        label="--out folder",
                        provenance=Provenance(args.command, ["python", "-m", "mol_drum",
                                                             *getattr(args, "argv", [])],
                                              inputs=[p for p in inputs if p and
                                                      Path(p).is_file()]))


def _track(args) -> int:
    diagram = read_diagram(args)
    out = _output(args, "track")
    est = paper_estimates(diagram, background=diagram.kind == "intensity")

    def write(folder: Path) -> None:
        est.tracks.to_csv(folder / "tracks.csv")
        v, d = est.velocity, est.diffusivity
        write_json(folder / "velocity_fit.json", {
            "A": v.A, "B": v.B, "stderr_A": v.stderr_A, "stderr_B": v.stderr_B,
            "covariance": v.covariance, "n_samples": int(v.v.size),
            "residual_rms_mm_per_h": v.residual_rms, "length_mm": v.length})
        write_json(folder / "diffusivity.json", {
            "naive": d.naive, "naive_stderr": d.naive_stderr,
            "naive_per_pulse": d.naive_per_pulse, "corrected": d.corrected,
            "corrected_stderr": d.corrected_stderr, "corrected_per_pulse": d.corrected_per_pulse,
            "window_h": list(d.window_h), "units": "mm^2/h",
            "lost_at_h": est.tracks.lost_at, "lost_reason": list(est.tracks.reason)})
        _tracks_figure(diagram, est).savefig(folder / "tracks.png", dpi=120)

    out.write(write)
    print(est.summary())
    print(f"  output    tracks.csv, velocity_fit.json, diffusivity.json, tracks.png in "
          f"{out.shown}")
    return 0


def _fit(args) -> int:
    diagram = read_diagram(args)
    scene = read_scene_file(args.scene).scene if args.scene else None
    free = tuple(ALIASES.get(n.strip(), n.strip()) for n in args.free.split(",") if n.strip())
    kwargs = {}
    if args.tie is not None:
        kwargs["tie"] = {} if args.tie == ["none"] else dict(_tie(t) for t in args.tie)
    grid = grid_from_args(args)
    solver = solver_from_args(args, Solver(scheme=FIT_SCHEME))
    polish = None if (args.polish or "").lower() == "none" else Polish(
        parse_grid(args.polish, "--polish") if args.polish else POLISH_GRID,
        solver_of(solver, scheme=args.polish_scheme), args.polish_steps)
    limits = FitLimits(max_nfev=args.max_nfev, time_budget_s=args.time_budget)
    engine, _ = engine_from_args(args)
    out = _output(args, "fit")
    progress = None if args.quiet else _FitProgress()
    photometry = Photometry(blur_mm=args.blur_mm, affine=args.affine,
                            illumination=args.illumination, exposure=args.exposure)
    try:
        with engine as pool:
            res = fit(diagram, scene, free=free, photometry=photometry, grid=grid,
                      solver=solver, polish=polish, limits=limits, executor=pool,
                      progress=progress, **kwargs)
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


def _tracks_figure(diagram, est):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 5.0), layout="constrained")
    ax = fig.subplots()
    ax.pcolormesh(diagram.x_edges, np.r_[diagram.t, diagram.t[-1] + (diagram.t[-1] - diagram.t[-2]
                                                                     if diagram.t.size > 1 else 1)],
                  diagram.values, cmap="gray_r", shading="flat", rasterized=True)
    for p in range(est.tracks.n_pulses):
        ax.plot(est.tracks.centre[:, p], est.tracks.t, lw=1.0)
    ax.set_ylim(diagram.t[-1], diagram.t[0])
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("t (h)")
    ax.set_title(f"pulse tracks; Eq. (3) A1 = {est.velocity.A[0]:.2f} mm/h, D naive "
                 f"{est.diffusivity.naive:.1f}, corrected {est.diffusivity.value:.1f} mm^2/h",
                 fontsize=9)
    return fig


def _tie(text):
    if "=" not in text:
        raise ValueError(f"--tie must be TARGET=SOURCE, got {text!r}")
    t, s = (ALIASES.get(v.strip(), v.strip()) for v in text.split("=", 1))
    return t, s


if __name__ == "__main__":
    sys.exit(main())
