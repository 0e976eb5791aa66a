"""``python -m mol_drum sweep``: a parameter sweep of a scene file on local or cluster cores.

  python -m mol_drum sweep [SCENE.toml] --vary PATH=a:b:n --vary PATH=v1,v2,...
                           [--grid NX,NI,NS | --spacing DX,DRI,DRS] [--zip]
                           [--workers N | --dask ADDRESS | --dask local] --out DIR
                           [--runs] [--store DIR] [--scheme S] [--integrator I]
                           [--rtol R] [--atol A] [--quiet] [--force]

``--vary PATH=a:b:n`` takes n values evenly from a to b; ``PATH=v1,v2,...`` lists them
(numbers, or words such as ``diffusion.interface=harmonic,arithmetic``). Paths are those of
scene files (``diffusion.surface_axial``, ``geometry.surface_thickness``, ``flow.A[0]``).

DIR receives sweep.csv (one row per point: parameters, summaries, error), sweep.png (a line
plot for one varied path, heat maps for two), sweep.json (what ran: command, vary, grid,
solver, engine, versions, timing, errors) and scene.toml (the base scene); with ``--runs``
also runs/<index>/, the run folder of every point. Like ``run``: DIR must be new, empty or
(with ``--force``) a previous sweep; everything is written into a hidden sibling that is
renamed at the end, so no partial folder is left. ``--store DIR2`` keeps the finished points
in a resumable store as they arrive (:mod:`mol_drum.batch.store`): re-running the same
command skips them. Exit status: 0 all points done, 1 some failed (they are in sweep.csv),
2 bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import platform
import shutil
import sys
import time
from importlib import metadata
from pathlib import Path

from .._checks import require_number
from ..io.export import DEPENDENCIES, write_run
from ..io.runfolder import (is_run_file, remove_run_folder, sibling, signals_deferred,
                            swap_in)
from ..io.scenefile import SceneFile, Solver, read_scene_file, write_scene_file
from ..model.scene import Scene
from ..numerics.grid import DEFAULT_GRID, Grid
from ..numerics.integrators import INTEGRATORS
from ..numerics.schemes import SCHEMES
from .executor import PointProgress, open_executor
from .spec import value_range
from .sweep import sweep

__all__ = ["register", "main", "parse_vary", "add_engine_options", "engine_from_args"]

_MARKER = "sweep.json"
#: What a sweep writes into its folder (and the per-point run folders under _RUNS).
SWEEP_FILES = frozenset({"sweep.csv", "sweep.png", _MARKER, "scene.toml"})
_RUNS = "runs"


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``sweep`` command to an ``argparse`` subparsers object.

    The parser's ``handler`` default is called with the parsed arguments and returns the
    exit status (bad input is reported on stderr in one line, status 2).
    """
    p = subparsers.add_parser("sweep", help="sweep parameters of a scene over many cores",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", nargs="?", default=None, metavar="SCENE.toml",
                   help="scene file (default: the paper scene)")
    p.add_argument("--vary", action="append", required=True, metavar="PATH=SPEC",
                   help="PATH=a:b:n (n values from a to b) or PATH=v1,v2,...; repeat per path")
    grid = p.add_mutually_exclusive_group()
    grid.add_argument("--grid", default=None, metavar="NX,NI,NS",
                      help="cell counts for every point (default: the file's [grid], else "
                           f"{DEFAULT_GRID.nx},{DEFAULT_GRID.n_inner},{DEFAULT_GRID.n_surface})")
    grid.add_argument("--spacing", default=None, metavar="DX,DRI,DRS",
                      help="cell sizes (mm), re-counted on each point's geometry")
    p.add_argument("--zip", action="store_true", help="pair the values instead of crossing")
    add_engine_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--runs", action="store_true", help="also write a run folder per point")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="resumable store of finished points (re-running skips them)")
    p.add_argument("--scheme", default=None, choices=sorted(SCHEMES))
    p.add_argument("--integrator", default=None, choices=sorted(INTEGRATORS))
    p.add_argument("--rtol", type=float, default=None)
    p.add_argument("--atol", type=float, default=None)
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--force", action="store_true", help="replace a previous sweep in DIR")
    p.set_defaults(handler=_handle)
    return p


def add_engine_options(parser) -> None:
    """``--workers N | --dask ADDRESS | --dask local [--dask-workers N]``, for any command
    that runs a batch of solves (sweep, fit); read them back with :func:`engine_from_args`."""
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, default=None, metavar="N",
                        help="local worker processes (default 1: serial)")
    engine.add_argument("--dask", default=None, metavar="ADDRESS",
                        help="a dask scheduler address (tcp://host:8786) or 'local' "
                             '(needs: pip install "mol_drum[dask]")')
    parser.add_argument("--dask-workers", type=int, default=None, metavar="N",
                        help="workers of --dask local (default: the machine's cores)")


def engine_from_args(args):
    """``(context manager yielding the executor, description)`` of :func:`add_engine_options`.

    The context manager is :func:`~mol_drum.batch.executor.open_executor`; ValueError for
    ``--dask-workers`` without ``--dask local`` or a bad count.
    """
    if args.dask_workers is not None and args.dask != "local":
        raise ValueError("--dask-workers applies only to --dask local")
    for option, value in (("--workers", args.workers), ("--dask-workers", args.dask_workers)):
        if value is not None:
            require_number(option, value, 1, integer=True)
    workers = args.dask_workers if args.dask else args.workers
    engine = (f"dask {args.dask}" if args.dask else
              f"{args.workers} processes" if args.workers and args.workers > 1 else "serial")
    return open_executor(workers=workers, dask=args.dask), engine


def main(argv=None) -> int:
    """``python -m mol_drum sweep ARGS``, standalone: ``argv`` without the word ``sweep``."""
    parser = argparse.ArgumentParser(prog="python -m mol_drum")
    register(parser.add_subparsers(dest="command", required=True))
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(["sweep", *argv])
    args.command_line = ["python", "-m", "mol_drum", "sweep", *argv]
    return args.handler(args)


def _handle(args) -> int:
    try:
        return _sweep(args)
    except ValueError as exc:
        print(f"mol_drum sweep: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"mol_drum sweep: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("mol_drum sweep: interrupted; nothing written to --out"
              + (" (finished points are in --store)" if args.store else ""), file=sys.stderr)
        return 130


def parse_vary(specs) -> dict:
    """``["PATH=a:b:n", "PATH=v1,v2"]`` -> ``{PATH: values}``; ValueError naming a bad spec."""
    vary = {}
    for spec in specs:
        path, sep, values = spec.partition("=")
        path = path.strip()
        if not sep or not path or not values.strip():
            raise ValueError(f"--vary {spec!r}: need PATH=a:b:n or PATH=v1,v2,...")
        if path in vary:
            raise ValueError(f"--vary {spec!r}: {path} is varied twice")
        if ":" in values:
            parts = values.split(":")
            try:
                a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
                if len(parts) != 3 or n < 1:
                    raise ValueError
            except (ValueError, IndexError):
                raise ValueError(f"--vary {spec!r}: a:b:n needs two numbers and a count "
                                 "n >= 1 (e.g. 20:60:9)") from None
            vary[path] = value_range(a, b, n, f"--vary {spec!r}")
        else:
            vary[path] = [_value(v.strip()) for v in values.split(",")]
    return vary


def _value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def _triple(text, option, kind):
    try:
        values = tuple(kind(v) for v in text.split(","))
        if len(values) != 3:
            raise ValueError
    except ValueError:
        raise ValueError(f"{option} must be three {kind.__name__}s separated by commas, "
                         f"got {text!r}") from None
    return values


def _check_out(folder: Path, force: bool) -> None:
    if not folder.exists():
        return
    if not folder.is_dir():
        raise ValueError(f"--out {folder} exists and is not a folder")
    if not any(folder.iterdir()):
        return
    if not (folder / _MARKER).is_file():
        raise ValueError(f"--out folder {folder} is not empty and holds no sweep "
                         f"({_MARKER}): choose another folder")
    if not force:
        raise ValueError(f"--out folder {folder} already holds a sweep: use --force to "
                         "replace it, or choose another folder")
    foreign = _foreign_entries(folder)
    if foreign:
        raise ValueError(f"--out folder {folder} holds files that a sweep does not write: "
                         f"{', '.join(foreign)}; --force replaces only a sweep's own files: "
                         "move them away or choose another folder")


def _foreign_entries(folder: Path) -> list[str]:
    """Entries of a sweep folder that a sweep did not write (run folders under runs/ are
    judged like a run's own folder)."""
    out = []
    for entry in sorted(folder.iterdir()):
        if entry.name == _RUNS and entry.is_dir() and not entry.is_symlink():
            for run in sorted(entry.iterdir()):
                if not run.is_dir() or run.is_symlink():
                    out.append(f"{_RUNS}/{run.name}")
                    continue
                out += [f"{_RUNS}/{run.name}/{f.name}" for f in sorted(run.iterdir())
                        if not is_run_file(f.name)]
        elif entry.name not in SWEEP_FILES or not entry.is_file():
            out.append(entry.name)
    return out


def _remove_sweep_folder(path: Path) -> list[str]:
    """Delete what a sweep wrote in ``path`` (never anything else), then ``path`` if empty;
    the entries kept (see :func:`mol_drum.io.runfolder.remove_run_folder`)."""
    kept = []
    for entry in sorted(path.iterdir()):
        if entry.name == _RUNS and entry.is_dir() and not entry.is_symlink():
            for run in sorted(entry.iterdir()):
                kept += [f"{_RUNS}/{run.name}/{k}" for k in remove_run_folder(run)]
            if not any(entry.iterdir()):
                entry.rmdir()
            else:
                kept.append(_RUNS)
        elif entry.name in SWEEP_FILES and entry.is_file():
            entry.unlink()
        else:
            kept.append(entry.name)
    if not any(path.iterdir()):
        path.rmdir()
    return kept


def _sweep(args) -> int:
    spec = read_scene_file(args.scene) if args.scene else SceneFile(Scene.paper())
    name = spec.name or (Path(args.scene).stem if args.scene else "paper")
    vary = parse_vary(args.vary)
    if args.spacing is not None:
        grid = _triple(args.spacing, "--spacing", float)
    elif args.grid is not None:
        try:
            grid = Grid(*_triple(args.grid, "--grid", int))
        except ValueError as exc:
            raise ValueError(f"--grid: {exc}") from None
    else:
        grid = spec.grid or DEFAULT_GRID
    solver = dataclasses.replace(spec.solver or Solver(), **{
        k: v for k, v in dict(scheme=args.scheme, integrator=args.integrator,
                              rtol=args.rtol, atol=args.atol).items() if v is not None})
    out = Path(args.out)
    _check_out(out, args.force)
    opened, engine = engine_from_args(args)
    start = time.perf_counter()
    with opened as executor:
        ready = time.perf_counter()
        if not args.quiet:
            print(f"mol_drum sweep: scene {name!r}, {', '.join(vary)} on {engine}",
                  file=sys.stderr)
        result = sweep(spec.scene, vary, grid, zip=args.zip,
                       observe="result" if args.runs else None, executor=executor,
                       out=args.store, progress=None if args.quiet else PointProgress(),
                       scheme=solver.scheme, integrator=solver.integrator,
                       rtol=solver.rtol, atol=solver.atol)
    timing = {"engine_start_s": ready - start, "sweep_s": result.stats["wall_s"],
              "total_s": time.perf_counter() - start}
    _write(out, args, spec, name, vary, grid, solver, engine, result, timing)
    failed = len(result.errors)
    print(f"mol_drum sweep: {len(result) - failed}/{len(result)} points done, {failed} "
          f"failed, in {timing['total_s']:.1f} s; wrote {out.resolve()}")
    return 1 if failed else 0


def _write(out, args, spec, name, vary, grid, solver, engine, result, timing):
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = sibling(out, "partial")
    tmp.mkdir()
    try:
        result.to_csv(tmp / "sweep.csv")
        if result.observed:
            result.plot(name=name).savefig(tmp / "sweep.png", dpi=120)
        write_scene_file(tmp / "scene.toml", spec.scene,
                         grid if isinstance(grid, Grid) else None, solver, name)
        if args.runs:
            for i, r in enumerate(result.results or []):
                if r is not None:
                    write_run(r, tmp / _RUNS / f"{i:04d}", figures=False, name=f"{name} #{i}")
        info = {
            "command": getattr(args, "command_line", None)
            or ["python", "-m", "mol_drum", *sys.argv[1:]],
            "scene": args.scene, "name": name, "vary": vary, "zip": args.zip,
            "grid": grid.to_dict() if isinstance(grid, Grid) else {"spacing_mm": list(grid)},
            "solver": dataclasses.asdict(solver), "engine": engine, "store": args.store,
            "stats": result.stats, "timing": timing,
            "errors": {str(i): str(e) for i, e in result.errors.items()},
            "versions": _versions(), "python": platform.python_version(),
            "platform": platform.platform(),
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="seconds"),
        }
        (tmp / _MARKER).write_text(json.dumps(info, indent=2, default=str) + "\n",
                                   encoding="utf-8")
        _check_out(out, args.force)
        with signals_deferred():
            kept = swap_in(tmp, out, remove=_remove_sweep_folder)
        for entry in kept:
            print(f"mol_drum sweep: kept {entry}, which appeared in the previous sweep "
                  "folder while this one ran", file=sys.stderr)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)       # our own hidden folder, never the user's
        raise


def _versions() -> dict:
    out = {}
    for dist in (*DEPENDENCIES, "dask", "distributed"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


if __name__ == "__main__":
    sys.exit(main())
