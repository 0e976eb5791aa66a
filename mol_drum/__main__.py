"""Command line: ``python -m mol_drum run`` solves the default scene and prints a summary."""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .grid import Grid
from .integrators import INTEGRATORS, IntegrationError
from .operator import SCHEMES
from .progress import NoProgress, TextProgress
from .scene import Scene
from .solve import solve


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mol_drum", description=__doc__)
    parser.add_argument("--version", action="version", version=__version__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="solve a scene (default: the paper scene)")
    run.add_argument("--grid", default=None, metavar="NX,NI,NS",
                     help="axial cells, inner-layer cells, surface-layer cells")
    run.add_argument("--scheme", default="upwind", choices=sorted(SCHEMES))
    run.add_argument("--integrator", default="cvode", choices=sorted(INTEGRATORS))
    run.add_argument("--quiet", action="store_true", help="no progress output")
    args = parser.parse_args(argv)

    try:
        grid = _parse_grid(args.grid)
        progress = NoProgress() if args.quiet else TextProgress()
        result = solve(Scene.paper(), grid, scheme=args.scheme, integrator=args.integrator,
                       progress=progress)
    except (ValueError, IntegrationError) as exc:
        print(f"mol_drum: error: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    return 0


def _parse_grid(text):
    if text is None:
        return None
    try:
        nx, ni, ns = (int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--grid must be three integers NX,NI,NS, got {text!r}") from None
    return Grid(nx, ni, ns)


if __name__ == "__main__":
    sys.exit(main())
