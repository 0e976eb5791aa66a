"""Command-line options that several commands share: the grid and the method.

``run``, ``sweep`` and ``fit`` take the same ``--grid`` and ``--scheme/--integrator/--rtol/
--atol`` options, parsed here once::

    add_grid_options(parser)                # --grid NX,NI,NS (sweep: also --spacing)
    add_method_options(parser)              # --scheme, --integrator, --rtol, --atol
    ...
    grid = grid_from_args(args, spec.grid or DEFAULT_GRID)
    solver = solver_from_args(args, spec.solver)        # a numerics.method.Solver

A scene file's ``[grid]`` and ``[solver]`` tables are the defaults the options override.
Bad values are a ValueError naming the option (the CLI prints it in one line, status 2).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..numerics.grid import DEFAULT_GRID, Grid
from ..numerics.integrators import INTEGRATORS
from ..numerics.method import Solver
from ..numerics.schemes import SCHEMES
from .provenance import clean_text

__all__ = ["add_grid_options", "add_method_options", "grid_from_args", "solver_from_args",
           "parse_grid", "parse_numbers", "scene_name"]


def add_grid_options(parser, *, default: Grid = DEFAULT_GRID, spacing: bool = False,
                     what: str = "the file's [grid], else") -> None:
    """``--grid NX,NI,NS`` (and, with ``spacing``, the exclusive ``--spacing DX,DRI,DRS``)."""
    group = parser.add_mutually_exclusive_group() if spacing else parser
    group.add_argument("--grid", default=None, metavar="NX,NI,NS",
                       help="axial cells, inner-layer cells, surface-layer cells (default: "
                            f"{what} {default.nx},{default.n_inner},{default.n_surface})")
    if spacing:
        group.add_argument("--spacing", default=None, metavar="DX,DRI,DRS",
                           help="cell sizes (mm), re-counted on each point's geometry")


def grid_from_args(args, default: Grid | None = None):
    """The Grid of ``--grid`` (or the ``(dx, dr_inner, dr_surface)`` of ``--spacing``, mm),
    else ``default``."""
    spacing = getattr(args, "spacing", None)
    if spacing is not None:
        return parse_numbers("--spacing", spacing, 3)
    if args.grid is not None:
        return parse_grid(args.grid)
    return default


def parse_grid(text: str, option: str = "--grid") -> Grid:
    """``"NX,NI,NS"`` -> Grid; ValueError naming ``option``."""
    counts = parse_numbers(option, text, 3, int)
    try:
        return Grid(*counts)
    except ValueError as exc:
        raise ValueError(f"{option}: {exc}") from None


def parse_numbers(option: str, text: str, n: int, kind=float) -> tuple:
    """``n`` comma-separated numbers of type ``kind``; ValueError naming ``option``."""
    word = "integers" if kind is int else "numbers"
    try:
        values = tuple(kind(v) for v in str(text).split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise ValueError(f"{option} must be {n} {word} separated by commas, got {text!r}")
    return values


def add_method_options(parser, *, default: Solver | None = None,
                       what: str = "the file's, else") -> None:
    """``--scheme``, ``--integrator``, ``--rtol``, ``--atol`` (read by :func:`solver_from_args`)."""
    default = default or Solver()
    parser.add_argument("--scheme", default=None, choices=sorted(SCHEMES),
                        help=f"advection scheme (default: {what} {default.scheme})")
    parser.add_argument("--integrator", default=None, choices=sorted(INTEGRATORS),
                        help=f"time integrator (default: {what} {default.integrator})")
    parser.add_argument("--rtol", type=float, default=None,
                        help=f"relative tolerance (default: {what} {default.rtol:g})")
    parser.add_argument("--atol", type=float, default=None,
                        help=f"absolute tolerance (default: {what} {default.atol:g})")


def solver_from_args(args, base: Solver | None = None) -> Solver:
    """``base`` (default ``Solver()``) with the method options that were given."""
    given = {k: getattr(args, k, None) for k in ("scheme", "integrator", "rtol", "atol")}
    return dataclasses.replace(base or Solver(),
                               **{k: v for k, v in given.items() if v is not None})


def scene_name(spec, path) -> str:
    """A run's name: the scene file's ``name``, else its file name's stem (undecodable
    bytes replaced, so it can be written), else "paper"."""
    if spec.name:
        return clean_text(spec.name)
    return clean_text(Path(path).stem) if path else "paper"
