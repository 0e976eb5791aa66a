"""Command line of mol_drum::

  python -m mol_drum run [SCENE.toml] [--out DIR] [--grid NX,NI,NS] [--scheme NAME]
                         [--integrator NAME] [--rtol R] [--atol A] [--memory-limit SIZE]
                         [--no-figures] [--quiet] [--force]
  python -m mol_drum scene [FILE]      write the default (paper) scene file to FILE or stdout
  python -m mol_drum plot DIR [--t T ...]   redraw the figures of a saved run in DIR
  python -m mol_drum compare RUN_A RUN_B    the difference of two runs (mol_drum.analysis.compare)
  python -m mol_drum movie DIR              an animation of the kept rows (mol_drum.io.movie)

``run`` solves a scene file (default: the paper scene), shows progress on stderr and writes
CSV tables, figures, scene.toml and run.json into DIR (default ./mol_drum_out). The file's
[grid] and [solver] tables are defaults that the options override.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import math
import signal
import sys
import threading
import warnings
from pathlib import Path

from .. import __version__
from ..model.scene import Scene
from ..numerics.grid import DEFAULT_GRID
from ..numerics.integrators import IntegrationError
from ..numerics.method import Solver
from ..numerics.schemes import DEFAULT_SCHEME
from ..run.budget import (
    MemoryEstimate,
    check_memory,
    check_steps,
    estimate_figures,
    estimate_memory,
    format_bytes,
)
from ..run.progress import NoProgress, TextProgress
from ..run.solve import solve
from .export import write_run_files
from .manifest import check_add_files
from .options import (
    add_grid_options,
    add_method_options,
    grid_from_args,
    scene_name,
    solver_from_args,
)
from .provenance import Provenance, clean_text
from .reading import load
from .runfolder import OutputFolder, add_files
from .scenefile import SceneFile, read_scene_file, scene_file_text

#: Default output folder of ``run``.
DEFAULT_OUT = "mol_drum_out"


def main(argv=None, extra=()) -> int:
    """Run the command line; returns the exit status (0 success, 1 failed run, 2 bad input,
    130 interrupted by SIGINT/Ctrl-C, 143 terminated by SIGTERM).

    ``extra``: ``register(subparsers)`` functions of commands from higher layers (sweep,
    fit, compare, ...; wired by ``mol_drum.__main__``); each sets ``handler`` on its
    arguments, ``handler(args) -> exit status`` (``args.argv`` is the command line), and
    shares this function's error handling: ValueError -> 2, IntegrationError, BatchError,
    OSError, MemoryError -> 1, SIGINT -> 130 "interrupted", SIGTERM -> 143 "terminated"
    (a ``"mol_drum: ..."`` note on the interruption says what was kept).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    with _sigterm_as_interrupt(), _warnings_as_lines():
        try:
            args = _parser(extra).parse_args(_glue_negative_grid(argv))
            args.argv = list(argv)
            if getattr(args, "handler", None) is not None:
                return args.handler(args)
            return {"run": _run, "scene": _scene, "plot": _plot}[args.command](args, argv)
        except ValueError as exc:
            return _error(exc, 2)
        except RecursionError:
            return _error("an input is nested too deeply (thousands of levels of arrays or "
                          "tables) to be read", 2)
        except (IntegrationError, OSError) as exc:
            return _error(exc, 1)
        except RuntimeError as exc:
            if not type(exc).__module__.startswith("mol_drum."):
                raise
            return _error(exc, 1)                               # a batch's BatchError
        except MemoryError as exc:
            return _error(f"out of memory ({exc or 'MemoryError'}); use a coarser grid, "
                          "fewer diagram rows or snapshots; nothing written", 1)
        except KeyboardInterrupt as exc:
            notes = [n.split(": ", 1)[1] for n in getattr(exc, "__notes__", ())
                     if n.startswith("mol_drum: ")]
            what = "terminated" if isinstance(exc, Terminated) else "interrupted"
            print(f"mol_drum: {what}; {notes[0] if notes else 'nothing written'}",
                  file=sys.stderr)
            return 143 if isinstance(exc, Terminated) else 130


#: Longest error or warning line printed; a longer one (a 10⁶-entry value) is cut.
MESSAGE_LIMIT = 1000


def one_line(text, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` on one line (newlines as spaces), cut to ``limit`` characters."""
    text = " ".join(clean_text(str(text)).split("\n"))
    if len(text) > limit:
        text = f"{text[:limit - 40]} ... ({len(text) - limit + 40} characters cut)"
    return text


def _error(exc, status: int) -> int:
    print(f"mol_drum: error: {one_line(exc)}", file=sys.stderr)
    return status


@contextlib.contextmanager
def _warnings_as_lines():
    """Warnings reach the terminal as ``mol_drum: warning: ...``, one line, without
    Python's ``file:line:`` and source line (the filters are left as they are)."""
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"mol_drum: warning: {one_line(message)}", file=file or sys.stderr)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = previous


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every cleanup runs (exit status 143)."""


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises :class:`Terminated` while the block runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _glue_negative_grid(argv):
    """``--grid -1,4,3`` as ``--grid=-1,4,3``, so the value is checked, not taken for an option."""
    out = list(argv)
    for i in range(len(out) - 1):
        if out[i] == "--grid" and out[i + 1].startswith("-"):
            out[i:i + 2] = [f"--grid={out[i + 1]}"]
            break
    return out


def _parser(extra=()):
    parser = argparse.ArgumentParser(prog="python -m mol_drum", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=__version__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="solve a scene (default: the paper scene)")
    run.add_argument("scene", nargs="?", default=None, metavar="SCENE.toml",
                     help="scene file (default: the paper scene, Scene.paper())")
    run.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                     help=f"output folder (default ./{DEFAULT_OUT})")
    add_grid_options(run)
    add_method_options(run)
    run.add_argument("--memory-limit", default=None, metavar="SIZE",
                     help="memory the run may use, e.g. 8G or 500M; 'none' turns the "
                          "check off (default: the memory available now)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    run.add_argument("--force", action="store_true",
                     help="replace a previous run in the output folder")
    scene = sub.add_parser("scene", help="write the default scene file (to edit and run)")
    scene.add_argument("file", nargs="?", default=None, metavar="FILE",
                       help="where to write it (default: stdout)")
    scene.add_argument("--force", action="store_true", help="replace an existing FILE")
    plot = sub.add_parser("plot", help="redraw the figures of a saved run")
    plot.add_argument("folder", metavar="DIR", help="a run folder written by `run`")
    plot.add_argument("--t", type=float, nargs="+", default=None, metavar="T",
                      help="snapshot times (h) to draw, one cross_section_<t>h.png each "
                           "(default: every kept snapshot)")
    for register in extra:
        register(sub)
    return parser


def _run(args, argv) -> int:
    spec = read_scene_file(args.scene) if args.scene else SceneFile(Scene.paper())
    name = scene_name(spec, args.scene)
    grid = grid_from_args(args, spec.grid or DEFAULT_GRID)
    solver = solver_from_args(args, spec.solver)
    memory_limit = _parse_size(args.memory_limit)
    out = OutputFolder(args.out, force=args.force, what="run", rescue=True,
                       provenance=Provenance("run", ["python", "-m", "mol_drum", *argv],
                                             inputs=[args.scene]))
    estimate = estimate_memory(spec.scene, grid, half=None, outputs=True,
                               integrator=solver.build_integrator(),
                               figures=not args.no_figures)
    check_memory(estimate, memory_limit)
    check_steps(spec.scene, grid, solver.build_integrator())
    for note in out.notes:
        print(f"mol_drum: {note}", file=sys.stderr)
    for warning in _method_warnings(solver):
        print(f"mol_drum: warning: {warning}", file=sys.stderr)
    progress = NoProgress() if args.quiet else TextProgress()
    if not args.quiet:
        print(f"mol_drum: solving scene {name!r}, {spec.scene.duration:g} h, grid "
              f"{grid.nx}x({grid.n_inner}+{grid.n_surface}) = {grid.n} unknowns, "
              f"{solver.scheme} advection, {solver.integrator}", file=sys.stderr)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", UserWarning)    # shown by _warnings_as_lines
            result = solve(spec.scene, grid, solver=solver, progress=progress,
                           memory_limit=memory_limit)
    finally:
        progress.close()
    options = dict(name=name)
    files = out.write(functools.partial(write_run_files, result, figures=not args.no_figures,
                                        **options),
                      rescue_write=functools.partial(write_run_files, result, figures=False,
                                                     **options))
    for note in out.notes:
        print(f"mol_drum: {note}", file=sys.stderr)
    size = sum(f.stat().st_size for f in files)
    print(result.summary())
    print(f"  memory    estimated {format_bytes(estimate.total)} before the run "
          f"(limit: {format_bytes(memory_limit) if memory_limit else 'the memory available'})")
    print(f"  output    {len(files)} files ({size / 1e6:.1f} MB) in "
          f"{clean_text(str(out.real))}{'' if args.no_figures else ', figures *.png'}")
    return 0


def _method_warnings(solver: Solver) -> list[str]:
    """Why a chosen method may surprise: measured in the README's method section.

    (``cvode-band`` warns by itself, with the measured drift, in the one case where it cannot
    conserve: when it falls back to difference quotients.)
    """
    notes = []
    if solver.scheme == "central":
        notes.append("central advection is unbounded: where advection dominates "
                     "diffusion on the grid, phi leaves [0, 1], by orders of magnitude for "
                     f"fast flows; {DEFAULT_SCHEME} (the default) is bounded")
    return notes


def _scene(args, argv) -> int:
    # no name: a run of the written file is titled by the file's name, not "paper"
    text = scene_file_text(Scene.paper(), DEFAULT_GRID, Solver(), name=None)
    if args.file is None:
        sys.stdout.write(text)
        return 0
    path = Path(args.file)
    if path.is_dir() or not path.name:
        raise ValueError(f"FILE {args.file!r} is a folder: name the scene file to write")
    if path.exists() and not args.force:
        raise ValueError(f"{path} exists: use --force to replace it")
    path.write_text(text, encoding="utf-8")
    print(f"mol_drum: wrote the paper scene to {path}; edit it, then "
          f"`python -m mol_drum run {path}`", file=sys.stderr)
    return 0


def _plot(args, argv) -> int:
    from . import plot

    folder = Path(args.folder)
    result = load(folder)
    name = read_scene_file(folder / "scene.toml").name
    shown = len(result.snapshots if args.t is None else args.t)
    rows, nx = result.diagram.shape if result.diagram.size else (0, result.x.size)
    check_memory(MemoryEstimate(output=estimate_figures(
        rows, nx, result.r.size, shown, per_snapshot=shown > 1)), what="these figures")
    check_add_files(folder, ())                 # a folder we cannot write: before drawing
    figures = plot.run_figures(result, name=name, times=args.t, per_snapshot=shown > 1)
    files = add_files(folder, {f: functools.partial(_savefig, fig) for f, fig in
                               figures.items()},
                      provenance=Provenance("plot", ["python", "-m", "mol_drum", *argv]))
    print(f"mol_drum: redrew {len(files)} figures in {clean_text(str(folder.resolve()))}")
    return 0


def _savefig(fig, path, dpi=150):
    fig.savefig(path, dpi=dpi, format=Path(path).suffix[1:])


def _parse_size(text):
    """``--memory-limit``: bytes from '8G', '500M', '2.5e9'; inf for 'none'; None if absent."""
    if text is None:
        return None
    if text.strip().lower() in ("none", "off", "inf"):
        return math.inf
    factor = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text.strip()[-1:].upper(), 1)
    try:
        value = float(text.strip()[:-1] if factor > 1 else text) * factor
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"--memory-limit must be a size such as 8G or 500M (or 'none'), "
                         f"got {text!r}")
    return value


if __name__ == "__main__":
    sys.exit(main())
