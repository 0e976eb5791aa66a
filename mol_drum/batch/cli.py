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
plot for one varied path, heat maps for two), sweep.json (what ran: vary, grid, solver,
engine, timing, errors), scene.toml (the base scene) and provenance.json (command, versions,
inputs, the files written); with ``--runs`` also runs/<index>/, the run files of every
point. DIR is checked before the first point and written as ``run`` writes its folder
(:mod:`mol_drum.io.runfolder`): new, empty or (with ``--force``) a folder mol_drum wrote;
all or nothing; a finished sweep that cannot be written is rescued. ``--store DIR2`` (not
inside DIR) keeps the finished points in a resumable store as they arrive
(:mod:`mol_drum.batch.store`): re-running the same command skips them, also after Ctrl-C or
SIGTERM. Exit status: 0 all points done, 1 some failed (they are in sweep.csv), 2 bad
input, 130 interrupted (SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import sys
import time
from pathlib import Path

from .._checks import require_number
from ..io.export import write_run_files
from ..io.options import (
    add_grid_options,
    add_method_options,
    grid_from_args,
    scene_name,
    solver_from_args,
)
from ..io.provenance import Provenance, write_json
from ..io.runfolder import OutputFolder
from ..io.scenefile import SceneFile, read_scene_file, write_scene_file
from ..model.scene import Scene
from ..numerics.grid import DEFAULT_GRID, Grid
from .executor import PointProgress, open_executor
from .spec import value_range
from .store import PointStore
from .sweeping import sweep

__all__ = ["register", "main", "parse_vary", "add_engine_options", "engine_from_args"]

_RUNS = "runs"


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``sweep`` command to an ``argparse`` subparsers object.

    The parser's ``handler`` default is called with the parsed arguments and returns the
    exit status; errors are mapped by :func:`mol_drum.io.cli.main` (bad input: one line on
    stderr, status 2).
    """
    p = subparsers.add_parser("sweep", help="sweep parameters of a scene over many cores",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", nargs="?", default=None, metavar="SCENE.toml",
                   help="scene file (default: the paper scene)")
    p.add_argument("--vary", action="append", required=True, metavar="PATH=SPEC",
                   help="PATH=a:b:n (n values from a to b) or PATH=v1,v2,...; repeat per path")
    add_grid_options(p, spacing=True)
    p.add_argument("--zip", action="store_true", help="pair the values instead of crossing")
    p.add_argument("--tie", action="append", default=[], metavar="TARGET=SOURCE",
                   help="keep path TARGET equal to SOURCE at every point; repeat per path")
    add_engine_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--runs", action="store_true", help="also write a run folder per point")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="resumable store of finished points (re-running skips them)")
    add_method_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--force", action="store_true", help="replace a previous sweep in DIR")
    p.set_defaults(handler=_sweep)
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
    ``--dask-workers`` without ``--dask local``, a count that is not an integer in
    [1, 4 x the machine's cores], or a ``--dask`` port outside 1..65535.
    """
    if args.dask_workers is not None and args.dask != "local":
        raise ValueError("--dask-workers applies only to --dask local")
    # more processes than 4 a core only add memory and start-up time (each holds a solver)
    cap = 4 * (os.cpu_count() or 1)
    for option, value in (("--workers", args.workers), ("--dask-workers", args.dask_workers)):
        if value is not None:
            require_number(option, value, 1, cap, integer=True, unit=f"(4 x the {cap // 4} "
                           "cores of this machine at most)")
    port = re.search(r":(\d+)/?$", args.dask or "")
    if args.dask not in (None, "local") and port:
        require_number("the port of --dask", int(port[1]), 1, 65535, integer=True)
    workers = args.dask_workers if args.dask else args.workers
    engine = (f"dask {args.dask}" if args.dask else
              f"{args.workers} processes" if args.workers and args.workers > 1 else "serial")
    return open_executor(workers=workers, dask=args.dask), engine


def main(argv=None) -> int:
    """``python -m mol_drum sweep ARGS``, standalone: ``argv`` without the word ``sweep``."""
    from ..io.cli import main as cli_main

    argv = sys.argv[1:] if argv is None else list(argv)
    return cli_main(["sweep", *argv], extra=(register,))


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


def _check_store(store, out: Path) -> None:
    """The store must not be the output folder or inside it (the output is replaced)."""
    if store is None:
        return
    real_store = Path(store).resolve()
    real_out = Path(out).resolve()
    if real_store == real_out or real_out in real_store.parents:
        raise ValueError(f"--store {store} is inside --out {out}, which a sweep replaces as a "
                         "whole: keep the store elsewhere, e.g. --store sweep_store")


def _sweep(args) -> int:
    argv = ["python", "-m", "mol_drum", *getattr(args, "argv", ["sweep"])]
    spec = read_scene_file(args.scene) if args.scene else SceneFile(Scene.paper())
    name = scene_name(spec, args.scene)
    vary = parse_vary(args.vary)
    grid = grid_from_args(args, spec.grid or DEFAULT_GRID)
    solver = solver_from_args(args, spec.solver)
    opened, engine = engine_from_args(args)
    out = OutputFolder(args.out, force=args.force, what="sweep", rescue=True,
                       label="--out folder",
                       provenance=Provenance("sweep", argv, inputs=[args.scene],
                                             extra_versions=("dask", "distributed")))
    _check_store(args.store, out.real)
    if args.store is not None:
        PointStore(args.store, label="--store")   # created (or refused) before any work
    for note in out.notes:
        print(f"mol_drum sweep: {note}", file=sys.stderr)
    start = time.perf_counter()
    try:
        with opened as executor:
            ready = time.perf_counter()
            if not args.quiet:
                print(f"mol_drum sweep: scene {name!r}, {', '.join(vary)} on {engine}",
                      file=sys.stderr)
            result = sweep(spec.scene, vary, grid, zip=args.zip, tie=dict(
                               t.split("=", 1) if "=" in t else (t, "") for t in args.tie),
                           measure="result" if args.runs else None, executor=executor,
                           out=args.store, progress=None if args.quiet else PointProgress(),
                           solver=solver)
    except KeyboardInterrupt as exc:
        exc.add_note("mol_drum: nothing written to --out" + (
            f"; the points finished so far are in --store {args.store}" if args.store
            else ""))
        raise
    timing = {"engine_start_s": ready - start, "sweep_s": result.stats["wall_s"],
              "total_s": time.perf_counter() - start}
    info = {"scene": args.scene, "name": name, "vary": vary, "zip": args.zip, "tie": result.tie,
            "grid": grid.to_dict() if isinstance(grid, Grid) else {"spacing_mm": list(grid)},
            "solver": dataclasses.asdict(solver), "engine": engine, "store": args.store,
            "stats": result.stats, "timing": timing,
            "errors": {str(i): str(e) for i, e in result.errors.items()}}

    def write(folder: Path) -> None:
        result.to_csv(folder / "sweep.csv")
        write_json(folder / "sweep.json", info)
        write_scene_file(folder / "scene.toml", spec.scene,
                         grid if isinstance(grid, Grid) else None, solver, name)
        if result.observed:
            result.plot(name=name).savefig(folder / "sweep.png", dpi=120)
        if args.runs:
            for i, r in enumerate(result.results or []):
                if r is not None:
                    run = folder / _RUNS / f"{i:04d}"
                    run.mkdir(parents=True)
                    write_run_files(r, run, figures=False, name=f"{name} #{i}")

    out.write(write)
    for note in out.notes:
        print(f"mol_drum sweep: {note}", file=sys.stderr)
    failed = len(result.errors)
    print(f"mol_drum sweep: {len(result) - failed}/{len(result)} points done, {failed} "
          f"failed, in {timing['total_s']:.1f} s; wrote {out.shown}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
