"""A Result as plain files: CSV tables, PNG figures, and a folder that loads back.

Files written into a run folder (all floats with ``repr``, so they re-read exactly):

==========================  ==========================================================
``diagram.csv``             phi at the outer wall: first column ``time_h``, header of x (mm)
``cross_section_<t>h.csv``  phi(r, x) at snapshot t (h): first column ``r_mm``, header of x (mm)
``velocity.csv``            ``x_mm``, v_x^s, v_x^i and v_r^i at r_b (mm/h) at the cell centres
``mass.csv``                ``time_h``, ``total_tracer_mm3``
``result.npz``              every array of the Result (:func:`save`)
``scene.toml``              the scene, grid and solver of the run: ``python -m mol_drum run
                            scene.toml`` repeats it
``run.json``                grid, solver statistics, wall time (the solver is scene.toml's)
``*.png``                   the paper's figures (:func:`write_png`, :mod:`mol_drum.io.plot`)
``provenance.json``         command, versions, inputs, timing, and the manifest of the files
                            written (:mod:`mol_drum.io.provenance`), which decides what
                            ``--force`` may replace
==========================  =========================================================="""

from __future__ import annotations

import functools
import logging
import warnings
from pathlib import Path

import numpy as np

from ..model.velocity import velocity_profiles
from ..numerics.integrators import canonical_name
from ..numerics.method import Solver
from ..run.result import Result
from .provenance import Provenance, clean_text, write_json
from .reading import ARRAYS
from .runfolder import OutputFolder
from .scenefile import write_scene_file
from .tables import write_array

log = logging.getLogger(__name__)

__all__ = ["write_run", "write_run_files", "write_csv", "write_csv_files", "write_png", "save",
           "save_files", "snapshot_filenames", "run_info"]


def write_run(result: Result, folder, *, overwrite: bool = False, figures: bool = True,
              name: str | None = None, integrator: str | None = None,
              provenance: Provenance | None = None) -> list[Path]:
    """Write everything about a run into ``folder``, all or nothing.

    :func:`write_run_files` through :func:`mol_drum.io.runfolder.write_folder`: a hidden
    sibling folder is renamed to ``folder`` at the end, so a failure or an interruption
    leaves no partial output; a previous run is replaced only then, and only what mol_drum
    wrote there (its ``provenance.json`` lists it). A link to a run folder is kept and its
    target receives the new run.

    Parameters
    ----------
    result : Result
    folder : str or path-like
        The run folder; its parent folders are created.
    overwrite : bool
        Replace a previous mol_drum folder (``--force``).
    figures : bool
        Also draw the PNG figures (default True).
    name, integrator
        As for :func:`save` (``integrator`` is deprecated).
    provenance : Provenance, optional
        The record for provenance.json (default: the Python API's).

    Returns
    -------
    list of pathlib.Path
        The files written, under ``folder``.

    Raises
    ------
    ValueError
        The destination is refused (:class:`~mol_drum.io.runfolder.OutputFolder`).
    OSError
        Writing failed; the message names ``folder`` and the reason. Nothing is left.
    """
    out = OutputFolder(folder, force=overwrite, what="run", provenance=provenance)
    files = out.write(functools.partial(write_run_files, result, figures=figures, name=name,
                                        integrator=integrator))
    for note in out.notes:
        log.warning("%s", note)
    return files


def write_run_files(result: Result, folder, *, figures: bool = True, name: str | None = None,
                    integrator: str | None = None) -> list[Path]:
    """Write the files of a run (:func:`save`, :func:`write_csv`, :func:`write_png`) into
    the existing ``folder``; the files written. :func:`write_run` is the safe way to make a
    run folder; this is what it (and the ``run`` command) writes inside it."""
    files = save_files(result, folder, name=name, integrator=integrator)
    files += write_csv_files(result, folder)
    if figures:
        files += write_png(result, folder, name=name)
    return files


def write_csv(result: Result, folder, *, overwrite: bool = False,
              provenance: Provenance | None = None) -> list[Path]:
    """Write the CSV tables of ``result`` as a folder of kind "tables", all or nothing.

    Through :class:`~mol_drum.io.runfolder.OutputFolder`, like :func:`save`: a folder
    holding files mol_drum did not write is refused, a previous folder of tables is
    replaced only with ``overwrite``, and ``provenance.json`` lists the files.

    Parameters
    ----------
    result : Result
    folder : str or path-like
        New, empty, or (with ``overwrite``) a folder of tables mol_drum wrote.
    overwrite : bool
        Replace a previous folder of tables.
    provenance : Provenance, optional

    Returns
    -------
    list of pathlib.Path
        The files written: diagram.csv (when the run kept a diagram), one
        cross_section_<t>h.csv per snapshot, velocity.csv, mass.csv (when kept), and
        provenance.json.

    Raises
    ------
    ValueError
        The folder is refused (:meth:`~mol_drum.io.runfolder.OutputFolder.check`).
    """
    out = OutputFolder(folder, force=overwrite, what="tables", provenance=provenance)
    return out.write(functools.partial(write_csv_files, result))


def write_csv_files(result: Result, folder) -> list[Path]:
    """Write the CSV tables of ``result`` into the existing ``folder`` (what
    :func:`write_csv` and :func:`write_run_files` write inside their folder)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    x_header = [repr(v) for v in result.x.tolist()]
    written = []
    if result.diagram.size:
        written.append(write_array(folder / "diagram.csv", ["time_h", *x_header],
                                    np.column_stack([result.diagram_times, result.diagram])))
    names = snapshot_filenames(result.snapshots)
    for t in sorted(result.snapshots):
        written.append(write_array(folder / names[t], ["r_mm", *x_header],
                                    np.column_stack([result.r, result.snapshots[t]])))
    v = velocity_profiles(result.scene, result.x)
    written.append(write_array(
        folder / "velocity.csv",
        ["x_mm", "vx_surface_mm_per_h", "vx_inner_mm_per_h", "vr_inner_at_rb_mm_per_h"],
        np.column_stack([v["x"], v["vx_surface"], v["vx_inner"], v["vr_inner_at_rb"]])))
    if result.mass.size:
        written.append(write_array(folder / "mass.csv", ["time_h", "total_tracer_mm3"],
                                    np.column_stack([result.mass_times, result.mass])))
    return written


def write_png(result: Result, folder, name: str | None = None, dpi: int = 150,
              times=None, per_snapshot: bool | None = None) -> list[Path]:
    """Draw the figures of a run (:func:`mol_drum.io.plot.run_figures`) as PNGs in ``folder``.

    Parameters
    ----------
    result : Result
    folder : str or path-like
        Created if missing.
    name : str, optional
        Scene name for the titles (see :func:`mol_drum.plot.scene_label`).
    dpi : int
        Resolution; the pixel size of each figure is its size in inches times ``dpi``.
    times : sequence of float, optional
        Snapshot times (h) to draw; default every kept snapshot.
    per_snapshot : bool, optional
        Also one ``cross_section_<t>h.png`` per drawn snapshot; default when more than one
        snapshot is drawn.

    Returns
    -------
    list of pathlib.Path
        The PNGs written (figures that need a record the run did not keep are skipped).
    """
    from . import plot

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if per_snapshot is None:
        per_snapshot = len(result.snapshots if times is None else times) > 1
    written = []
    for filename, fig in plot.run_figures(result, name=name, times=times,
                                          per_snapshot=per_snapshot).items():
        fig.savefig(folder / filename, dpi=dpi)
        written.append(folder / filename)
    return written


def save(result: Result, folder, *, overwrite: bool = False, name: str | None = None,
         integrator: str | None = None, provenance: Provenance | None = None) -> list[Path]:
    """Save ``result`` to ``folder`` so that :func:`load` gives it back, all or nothing.

    Writes result.npz (all arrays), scene.toml (scene, grid and the whole
    :class:`~mol_drum.numerics.method.Solver`, its integrator options included: a scene file
    that repeats the run), run.json (:func:`run_info`) and provenance.json through
    :class:`~mol_drum.io.runfolder.OutputFolder` (a folder of kind "run", as the ``run``
    command writes, without the tables and figures: :func:`write_run` writes them all).

    Parameters
    ----------
    result : Result
    folder : str or path-like
        New, empty, or (with ``overwrite``) a run folder mol_drum wrote; a folder holding
        files mol_drum did not write is refused.
    overwrite : bool
        Replace a previous run folder (only the files its manifest lists, unchanged).
    name : str, optional
        Scene name, stored in scene.toml.
    integrator : str, optional
        Deprecated (``result.solver`` names the integrator): when given, it must name the
        integrator of ``result.solver`` (an alias of it is fine).
    provenance : Provenance, optional
        The record for provenance.json (default: the Python API's).

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    ValueError
        The folder is refused, the scene has a callable initial condition, the run was not
        made by a :class:`~mol_drum.numerics.method.Solver` (the explicit baseline), or an
        integrator option cannot be written to TOML; nothing is written.
    """
    from .scenefile import scene_file_text

    solver = _saved_solver(result, integrator)
    scene_file_text(result.scene, result.grid, solver,
                    None if name is None else clean_text(name))   # fails before any write
    out = OutputFolder(folder, force=overwrite, what="run", provenance=provenance)
    return out.write(functools.partial(save_files, result, name=name))


def save_files(result: Result, folder, *, name: str | None = None,
               integrator: str | None = None) -> list[Path]:
    """Write result.npz, scene.toml and run.json into the existing ``folder`` (what
    :func:`save` and :func:`write_run_files` write inside their folder); the files."""
    from .scenefile import scene_file_text

    solver = _saved_solver(result, integrator)
    name = None if name is None else clean_text(name)
    scene_file_text(result.scene, result.grid, solver, name)    # fails before any write
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    times = np.array(sorted(result.snapshots), dtype=float)
    shape = (0, result.r.size, result.x.size)
    stack = np.array([result.snapshots[t] for t in times]) if times.size else np.empty(shape)
    np.savez_compressed(folder / "result.npz", snapshot_times=times, snapshots=stack,
                        **{k: getattr(result, k) for k in ARRAYS})
    write_scene_file(folder / "scene.toml", result.scene, result.grid, solver, name)
    write_json(folder / "run.json", run_info(result))
    return [folder / "result.npz", folder / "scene.toml", folder / "run.json"]


def _saved_solver(result: Result, integrator: str | None) -> Solver:
    """``result.solver``, which scene.toml holds; checks the deprecated ``integrator=``."""
    solver = result.solver
    if not isinstance(solver, Solver):
        raise ValueError("this run was not made by a mol_drum.Solver (e.g. the explicit "
                         "baseline), so a saved scene.toml could not repeat it; refusing to "
                         "save")
    if integrator is not None:
        warnings.warn("save(integrator=) is deprecated: Result.solver names the integrator",
                      DeprecationWarning, stacklevel=3)
        if canonical_name(integrator) != solver.integrator:
            raise ValueError(f"integrator {integrator!r} is not the integrator of this run, "
                             f"{solver.integrator!r}; refusing to save it")
    return solver


def snapshot_filenames(times) -> dict:
    """CSV file name of each snapshot time (h): ``cross_section_<t>h.csv``.

    ``<t>`` is the time with 6 significant digits (``5h``, ``0.25h``), or its full ``repr``
    when two times would otherwise share a name.
    """
    times = sorted(float(t) for t in times)
    short = {t: f"cross_section_{t:g}h.csv" for t in times}
    if len(set(short.values())) == len(times):
        return short
    return {t: f"cross_section_{t!r}h.csv" for t in times}


def run_info(result: Result, integrator: str | None = None) -> dict:
    """What run.json records: what the run cost (the method is scene.toml's ``[solver]``,
    written once; the versions and the command are in provenance.json,
    :mod:`mol_drum.io.provenance`). ``integrator`` is ignored (deprecated).

    Returns
    -------
    dict
        ``grid``, ``unknowns``, ``duration_h``, ``wall_s``, ``stats`` and ``tracer_drift``.
    """
    return {
        "grid": result.grid.to_dict(),
        "unknowns": result.stats.get("n", result.grid.n),
        "duration_h": result.scene.duration,
        "wall_s": result.stats.get("wall_s"),
        "stats": result.stats,
        "tracer_drift": result.mass_drift,
    }
