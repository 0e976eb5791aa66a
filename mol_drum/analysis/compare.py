"""The difference of two runs, as numbers and figures: ``python -m mol_drum compare A B``.

:func:`compare` puts both runs on a common grid by conservative averaging
(:mod:`mol_drum.analysis.metrics`: each cell weighed by its overlap length along x and its
annular area along r, so the total tracer is kept) and measures

* the surface diagram's relative L2 difference ||A - B|| / ||B|| over their common rows
  (each x-bin weighed by its length),
* the cross-section's relative L2 difference at their latest common snapshot (each bin
  weighed by its volume),
* the tracer drift of each run,
* the parameters that differ, named by dotted path as in a scene file
  (``diffusion.surface_axial``; grid and solver settings as ``grid.nx``, ``solver.rtol``).

B is the reference. The common grid is the coarser of the two along each direction (the
cells of the run with fewer cells), so neither run is compared on cells finer than its own;
both runs must share the drum (r_i, r_s, L).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import require_number
from ..io.figures import R_STRETCH, time_edges, tracer_norm
from ..io.provenance import Provenance, jsonable, write_json
from ..io.runfolder import OutputFolder
from ..model.differences import differences, format_value
from ..run.result import Result
from . import metrics, observe

__all__ = ["Comparison", "compare", "compare_figures", "register", "main"]

_SETTINGS = ("grid.nx", "grid.n_inner", "grid.n_surface", "solver.scheme",
             "solver.integrator", "solver.rtol", "solver.atol")


@dataclass
class Comparison:
    """What :func:`compare` found. Arrays are on the common grid (mm, h).

    Attributes
    ----------
    names : (str, str)
        Labels of A and B.
    diagram_l2 : float
        ||A - B|| / ||B|| of the surface diagrams over ``times`` (nan without common rows).
    section_l2 : float
        The same for the cross-sections at ``section_time`` (nan without a common snapshot).
    section_time : float or None
        The latest snapshot time (h) both runs kept.
    drift : (float, float)
        max |M(t) - M(0)| / M(0) of A and of B.
    differences : dict
        ``{path: (value in A, value in B)}`` for every parameter and setting that differs.
    x_edges, times, diagrams : ndarray, ndarray, (ndarray, ndarray)
        Common x-bins (mm), common diagram times (h), both diagrams on them.
    r_edges, sections : ndarray, (ndarray, ndarray)
        Common r-bins (mm) and both cross-sections on (r_edges, x_edges).
    """

    names: tuple
    diagram_l2: float
    section_l2: float
    section_time: float | None
    drift: tuple
    differences: dict
    x_edges: np.ndarray = field(repr=False)
    times: np.ndarray = field(repr=False)
    diagrams: tuple = field(repr=False)
    r_edges: np.ndarray = field(repr=False)
    sections: tuple = field(repr=False)

    def summary(self) -> str:
        """A few lines for a terminal."""
        a, b = self.names
        lines = [f"compare A = {a} with B = {b} (B is the reference)"]
        if self.differences:
            lines.append("  differ    " + "; ".join(
                f"{p}: {format_value(va)} -> {format_value(vb)}"
                for p, (va, vb) in self.differences.items()))
        else:
            lines.append("  differ    nothing: same parameters, grid and solver")
        lines.append(f"  diagram   rel. L2 ||A - B|| / ||B|| = {self.diagram_l2:.4g} over "
                     f"{self.times.size} common rows, {self.x_edges.size - 1} x-bins")
        where = "no common snapshot" if self.section_time is None else \
            f"at t = {self.section_time:g} h on {self.r_edges.size - 1} x " \
            f"{self.x_edges.size - 1} bins"
        lines.append(f"  section   rel. L2 = {self.section_l2:.4g} {where}")
        lines.append(f"  drift     A {self.drift[0]:.2e}, B {self.drift[1]:.2e}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The numbers (no arrays), JSON-ready."""
        return {"A": self.names[0], "B": self.names[1], "diagram_rel_l2": self.diagram_l2,
                "section_rel_l2": self.section_l2, "section_time_h": self.section_time,
                "common_diagram_rows": int(self.times.size),
                "tracer_drift": {"A": self.drift[0], "B": self.drift[1]},
                "differences": {p: [_jsonable(va), _jsonable(vb)]
                                for p, (va, vb) in self.differences.items()}}


def compare(a: Result, b, names: tuple = ("A", "B"), *, blur_mm: float = 0.0,
            view=None) -> Comparison:
    """Compare run ``a`` with run ``b`` (the reference) on a common grid, or with a measured
    diagram on its pixels.

    Parameters
    ----------
    a : Result
    b : Result or Diagram
        A run of the same drum (equal r_inner, r_outer, length), or a measured diagram:
        then only the diagrams are compared, on ``b``'s pixels and rows.
    names : (str, str)
        Labels used in the summary and the figures.
    blur_mm : float
        With a measured ``b``: the camera's blur (mm, >= 0). ``a`` is seen on ``b``'s pixels
        and rows by the observation map the fit uses,
        :func:`mol_drum.analysis.observe.seen` (linear interpolation in x and t, then the
        blur); a ``kind="phi"`` diagram only.
    view : callable (Result, Diagram) -> Diagram, optional
        With a measured intensity diagram: how ``a`` looks through the camera, with its
        photometric map, called as ``view(a, like=b)``, e.g.
        ``functools.partial(mol_drum.inverse.camera_view, photometry=...)`` (the same
        observation map followed by offset + gain * phi). Not with ``blur_mm``.

    Returns
    -------
    Comparison
    """
    from .diagram import Diagram

    if isinstance(b, Diagram):
        return _compare_measured(a, b, names, blur_mm, view)
    ga, gb = a.scene.geometry, b.scene.geometry
    for part in ("r_inner", "r_outer", "length"):
        if getattr(ga, part) != getattr(gb, part):
            raise ValueError(f"runs of different drums cannot be compared cell by cell: "
                             f"geometry.{part} is {getattr(ga, part):g} in A and "
                             f"{getattr(gb, part):g} in B (mm)")
    ma, mb = a, b                      # a Result carries its faces (x_faces, r_faces)
    x_edges = (ma if ma.x.size <= mb.x.size else mb).x_faces
    r_edges = _common_r(ma, mb, ga, gb)

    times, rows_a, rows_b = _common(a.diagram_times, b.diagram_times)
    if a.diagram.size and b.diagram.size and times.size:
        da = metrics.average_1d(a.diagram[rows_a], ma.x_faces, x_edges)
        db = metrics.average_1d(b.diagram[rows_b], mb.x_faces, x_edges)
        diagram_l2 = _rel(da, db, np.diff(x_edges)[None, :])
    else:
        times = np.empty(0)
        da = db = np.empty((0, x_edges.size - 1))
        diagram_l2 = float("nan")

    snaps, _, _ = _common(np.array(sorted(a.snapshots)), np.array(sorted(b.snapshots)))
    if snaps.size:
        t = float(snaps[-1])
        ta = min(a.snapshots, key=lambda s: abs(s - t))
        tb = min(b.snapshots, key=lambda s: abs(s - t))
        sa = metrics.average_2d(a.snapshots[ta], ma.r_faces, ma.x_faces, r_edges, x_edges)
        sb = metrics.average_2d(b.snapshots[tb], mb.r_faces, mb.x_faces, r_edges, x_edges)
        vol = np.pi * np.diff(r_edges ** 2)[:, None] * np.diff(x_edges)[None, :]
        section_l2, section_time = _rel(sa, sb, vol), t
    else:
        sa = sb = np.empty((r_edges.size - 1, x_edges.size - 1))
        section_l2, section_time = float("nan"), None

    diff = differences(a.scene, b.scene)
    for path in _SETTINGS:
        va, vb = _setting(a, path), _setting(b, path)
        if va != vb:
            diff[path] = (va, vb)
    return Comparison(names=tuple(names), diagram_l2=diagram_l2, section_l2=section_l2,
                      section_time=section_time, drift=(a.mass_drift, b.mass_drift),
                      differences=diff, x_edges=x_edges, times=times, diagrams=(da, db),
                      r_edges=r_edges, sections=(sa, sb))


def _compare_measured(a, b, names, blur_mm, view) -> Comparison:
    blur_mm = require_number("blur_mm", blur_mm, 0.0, unit="mm")
    if view is not None:
        if blur_mm:
            raise ValueError("pass the blur to view= (its photometry), not blur_mm= as well")
        seen = np.asarray(view(a, like=b).values, float)
    elif b.kind == "phi":
        seen = observe.seen(a, b, blur_mm=blur_mm).values
    else:
        raise ValueError("a measured intensity diagram needs view= (how the run looks "
                         "through the camera, e.g. functools.partial("
                         "mol_drum.inverse.camera_view, photometry=...))")
    ok = b.valid
    da, db = np.where(ok, seen, np.nan), np.where(ok, b.values, np.nan)
    l2 = float(np.sqrt(np.nansum((da - db) ** 2) / np.nansum(db ** 2)))
    nan2 = np.empty((0, b.shape[1]))
    return Comparison(names=tuple(names), diagram_l2=l2, section_l2=float("nan"),
                      section_time=None, drift=(a.mass_drift, float("nan")), differences={},
                      x_edges=b.x_edges, times=b.t, diagrams=(da, db),
                      r_edges=np.empty(0), sections=(nan2, nan2))


def compare_figures(c: Comparison, *, cmap: str = "gray_r", norm=None) -> dict:
    """Figures of A, B and A - B: ``{"compare_diagram.png": ..., "compare_cross_section.png":
    ...}`` (a figure whose data is missing is left out).

    Parameters
    ----------
    c : Comparison
    cmap, norm
        Colour map and norm of the A and B panels (default grey and the power norm of
        :func:`mol_drum.io.plot.diagram`); the difference is drawn on a symmetric red-blue
        scale.

    Returns
    -------
    dict of str -> matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    out = {}
    a, b = c.names
    if c.times.size:
        fig = Figure(figsize=(13.0, 4.8), layout="constrained")
        axes = fig.subplots(1, 3, sharey=True)
        t_edges = time_edges(c.times)
        _panels(fig, axes, c.x_edges, t_edges, c.diagrams, (a, b), cmap, norm,
                r"$\phi$ at the outer wall")
        for ax in axes:
            ax.set_ylim(t_edges[-1], t_edges[0])
        axes[0].set_ylabel(r"time $t$ (h)")
        fig.suptitle(f"Surface diagrams: rel. L2 difference {c.diagram_l2:.3g}", fontsize=11)
        out["compare_diagram.png"] = fig
    if c.section_time is not None:
        fig = Figure(figsize=(7.5, 5.0), layout="constrained")
        axes = fig.subplots(3, 1, sharex=True)
        _panels(fig, axes, c.x_edges, c.r_edges, c.sections, (a, b), cmap, norm, r"$\phi$")
        for ax in axes:
            ax.set_aspect(R_STRETCH)
            ax.set_ylabel(r"radius $r$ (mm)")
        for ax in axes[:2]:
            ax.set_xlabel("")
        fig.suptitle(f"Cross-sections at t = {c.section_time:g} h: rel. L2 difference "
                     f"{c.section_l2:.3g}", fontsize=11)
        out["compare_cross_section.png"] = fig
    return out


def _panels(fig, axes, x, y, data, names, cmap, norm, label):
    first = None
    for ax, d, name in zip(axes[:2], data, names):
        first = ax.pcolormesh(x, y, d, cmap=cmap, norm=tracer_norm(norm), shading="flat",
                              rasterized=True)
        ax.set_title(name, fontsize=10)
    fig.colorbar(first, ax=list(axes[:2]), label=label, pad=0.02)
    diff = data[0] - data[1]
    lim = float(np.max(np.abs(diff))) or 1.0
    img = axes[2].pcolormesh(x, y, diff, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat",
                             rasterized=True)
    axes[2].set_title(f"{names[0]} − {names[1]}", fontsize=10)
    fig.colorbar(img, ax=axes[2], label="difference", pad=0.02)
    for ax in axes:
        ax.set_xlabel(r"axial position $x$ (mm)")


def _common_r(ma, mb, ga, gb) -> np.ndarray:
    """Layer-aligned bins (the coarser layer of the two) when r_b agrees, else uniform."""
    if ga.r_boundary == gb.r_boundary:
        ni = min(ma.grid.n_inner, mb.grid.n_inner)
        ns = min(ma.grid.n_surface, mb.grid.n_surface)
        inner = (ma if ma.grid.n_inner == ni else mb).r_faces
        surface = (ma if ma.grid.n_surface == ns else mb).r_faces
        return np.r_[inner[:ni + 1], surface[-ns:]]
    return np.linspace(ga.r_inner, ga.r_outer, min(ma.r.size, mb.r.size) + 1)


def _common(ta, tb, tol: float = 1e-9):
    """Times (h) in both ``ta`` and ``tb`` (to ``tol``) and their indices in each."""
    ta, tb = np.asarray(ta, float), np.asarray(tb, float)
    if ta.size == 0 or tb.size == 0:
        return np.empty(0), np.empty(0, int), np.empty(0, int)
    j = np.clip(np.searchsorted(tb, ta), 0, tb.size - 1)
    j_lo = np.clip(j - 1, 0, tb.size - 1)
    best = np.where(np.abs(tb[j_lo] - ta) < np.abs(tb[j] - ta), j_lo, j)
    hit = np.abs(tb[best] - ta) <= tol
    return ta[hit], np.flatnonzero(hit), best[hit]


def _rel(a, b, w) -> float:
    try:
        return metrics.relative_l2(a, b, w)
    except ValueError:          # B is zero: relative difference undefined
        return float("nan")


def _setting(result, path):
    table, key = path.split(".")
    if table == "grid":
        return getattr(result.grid, key)
    if key == "integrator":            # the registry name ("" -> None: not registered)
        return result.integrator or None
    return getattr(result.solver, key)


def _jsonable(value):
    try:
        return jsonable(value)
    except TypeError:           # e.g. a callable initial condition: named by its repr
        return repr(value)


# ---------------------------------------------------------------------------- command line

def register(subparsers):
    """Add ``compare RUN_A RUN_B [--out DIR]`` to an argparse subparsers object; the parsed
    arguments carry ``handler`` (call ``args.handler(args)``)."""
    p = subparsers.add_parser("compare", help="the difference of two saved runs",
                              description=__doc__.split("\n\n")[0])
    _arguments(p)
    p.set_defaults(handler=handle)
    return p


def handle(args, argv=None) -> int:
    """Run the ``compare`` command for parsed ``args``; returns the exit status."""
    from ..io.reading import load

    require_number("--dpi", args.dpi, 10, 1200, integer=True)   # 100000: bad_alloc
    a, b = Path(args.run_a), Path(args.run_b)
    out = None
    if args.out:                # checked before the work; never over a user's files
        out = OutputFolder(args.out, force=args.force, what="comparison", rescue=True,
                           label="--out folder", provenance=Provenance(
                               "compare", ["python", "-m", "mol_drum",
                                           *getattr(args, "argv", [])],
                               inputs=[p / "result.npz" for p in (a, b)
                                       if (p / "result.npz").is_file()]))
    c = compare(load(a), load(b), names=(a.name or str(a), b.name or str(b)))
    print(c.summary())
    if out is not None:
        figures = compare_figures(c)

        def write(folder):
            for filename, fig in figures.items():
                fig.savefig(folder / filename, dpi=args.dpi)
            write_json(folder / "comparison.json", c.to_dict())

        out.write(write)
        print(f"  output    {', '.join([*figures, 'comparison.json'])} in {out.shown}")
    return 0


def main(argv=None) -> int:
    """``python -m mol_drum.analysis.compare RUN_A RUN_B [--out DIR]``; the exit status."""
    from ..io.cli import main as cli_main

    argv = sys.argv[1:] if argv is None else list(argv)
    return cli_main(["compare", *argv], extra=(register,))


def _arguments(p):
    p.add_argument("run_a", metavar="RUN_A", help="a run folder written by `run`")
    p.add_argument("run_b", metavar="RUN_B", help="the reference run folder")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="also write compare_*.png and comparison.json into DIR")
    p.add_argument("--dpi", type=int, default=120, help="resolution of the PNGs")
    p.add_argument("--force", action="store_true",
                   help="replace a folder mol_drum wrote in DIR (only its own files)")


if __name__ == "__main__":
    sys.exit(main())
