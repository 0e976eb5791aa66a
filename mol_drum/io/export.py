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
``run.json``                grid, scheme, integrator, tolerances, solver statistics, wall
                            time, package and dependency versions
``*.png``                   the paper's figures (:func:`write_png`, :mod:`mol_drum.plot`)
==========================  ==========================================================
"""

from __future__ import annotations

import datetime
import json
import logging
import platform
from importlib import metadata
from pathlib import Path

import numpy as np

from ..model.velocity import velocity_profiles
from ..run.result import Result
from .runfolder import (check_destination, real_destination, remove_run_folder,
                        remove_stale, sibling, signals_deferred, swap_in)
from .reading import ARRAYS, load
from .tables import write_array
from .scenefile import Solver, write_scene_file

log = logging.getLogger(__name__)

__all__ = ["write_run", "check_destination", "write_csv", "write_png", "save", "load",
           "snapshot_filenames", "run_info", "FIGURES", "DEPENDENCIES"]

#: Distributions whose versions run.json records.
DEPENDENCIES = ("mol_drum", "numpy", "scipy", "scikit-sundae", "sparse", "matplotlib")

#: PNG file name -> (plot function name in mol_drum.plot, what the paper calls it).
FIGURES = {
    "velocity_profiles.png": ("velocity_profiles", "Fig. 2c: v_x^s and v_x^i against x"),
    "radial_velocity.png": ("radial_velocity", "Fig. 3a: v_r^i at r = r_b against x"),
    "streamlines.png": ("streamlines", "Fig. 3b: streamlines of psi over the speed"),
    "diagram.png": ("diagram", "Figs. 1b/4a: spatio-temporal diagram of the surface"),
    "cross_section.png": ("cross_section", "Figs. 1c/4b: cross-section at the end"),
    "tracer_drift.png": ("tracer_drift", "total tracer drift against time"),
}

def write_run(result: Result, folder, *, overwrite: bool = False, figures: bool = True,
              name: str | None = None, integrator: str | None = None,
              command: list | None = None) -> list[Path]:
    """Write everything about a run into ``folder``, all or nothing.

    The files (:func:`save`, :func:`write_csv`, :func:`write_png`) are written into a hidden
    sibling folder that is renamed to ``folder`` at the end, so a failure or an interruption
    leaves no partial output; a previous run in ``folder`` is replaced only then, and only
    when it holds nothing but a run's own files (:mod:`mol_drum.io.runfolder`). A link to a
    run folder is kept and its target receives the new run.

    Parameters
    ----------
    result : Result
    folder : str or path-like
        The run folder; its parent folders are created.
    overwrite : bool
        Replace a previous run (a folder holding run.json); see :func:`check_destination`.
    figures : bool
        Also draw the PNG figures (default True).
    name, integrator, command
        As for :func:`save`.

    Returns
    -------
    list of pathlib.Path
        The files written, under ``folder``.

    Raises
    ------
    ValueError
        The destination is refused (:func:`check_destination`).
    OSError
        Writing failed; the message names ``folder`` and the reason. Nothing is left.
    """
    shown = Path(folder)
    check_destination(shown, overwrite)
    target = real_destination(shown)
    for note in remove_stale(shown):
        log.warning("%s", note)
    partial = sibling(target, "partial")
    swapped = False
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        partial.mkdir()       # not mkdtemp: the folder keeps the user's umask permissions
        files = save(result, partial, name=name, integrator=integrator, command=command)
        files += write_csv(result, partial)
        if figures:
            files += write_png(result, partial, name=name)
        check_destination(shown, overwrite)
        with signals_deferred():
            kept = swap_in(partial, target)
            swapped = True
        for path in kept:
            log.warning("kept %s, which appeared in %s while the run was written", path, shown)
    except BaseException as exc:
        if not swapped:
            remove_run_folder(partial)
            if isinstance(exc, OSError):
                raise OSError(f"could not write the run into {shown}: "
                              f"{exc.strerror or exc}") from exc
        else:
            exc.add_note(f"mol_drum: the run was written to {shown}")
        raise
    return [shown / f.name for f in files]


def write_csv(result: Result, folder) -> list[Path]:
    """Write the CSV tables of ``result`` into ``folder`` (created if missing).

    Parameters
    ----------
    result : Result
    folder : str or path-like

    Returns
    -------
    list of pathlib.Path
        The files written: diagram.csv (when the run kept a diagram), one
        cross_section_<t>h.csv per snapshot, velocity.csv, mass.csv (when kept).
    """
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


def save(result: Result, folder, *, name: str | None = None, integrator: str | None = None,
         command: list | None = None) -> list[Path]:
    """Save ``result`` to ``folder`` so that :func:`load` gives it back.

    Writes result.npz (all arrays), scene.toml (scene, grid, solver: a scene file that
    repeats the run) and run.json (:func:`run_info`).

    Parameters
    ----------
    result : Result
    folder : str or path-like
        Created if missing.
    name : str, optional
        Scene name, stored in scene.toml.
    integrator : str, optional
        The registry name of the integrator used (:data:`mol_drum.integrators.INTEGRATORS`),
        e.g. the alias the user typed; checked by :meth:`Result.repeatable_integrator`,
        whose name is the default.
    command : list of str, optional
        The command line that made the run, recorded in run.json.

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    ValueError
        The scene has a callable initial condition, or the integrator cannot be named in
        scene.toml (:meth:`Result.repeatable_integrator`); nothing is written.
    """
    from .scenefile import scene_file_text

    integrator = result.repeatable_integrator(integrator)
    solver = Solver(scheme=result.scheme, rtol=result.rtol, atol=result.atol,
                    integrator=integrator)
    scene_file_text(result.scene, result.grid, solver, name)    # fails before any write
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    times = np.array(sorted(result.snapshots), dtype=float)
    shape = (0, result.r.size, result.x.size)
    stack = np.array([result.snapshots[t] for t in times]) if times.size else np.empty(shape)
    np.savez_compressed(folder / "result.npz", snapshot_times=times, snapshots=stack,
                        **{k: getattr(result, k) for k in ARRAYS})
    write_scene_file(folder / "scene.toml", result.scene, result.grid, solver, name)
    info = run_info(result, integrator=integrator, command=command)
    (folder / "run.json").write_text(json.dumps(info, indent=2, default=_jsonable) + "\n",
                                     encoding="utf-8")
    return [folder / "result.npz", folder / "scene.toml", folder / "run.json"]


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


def run_info(result: Result, integrator: str | None = None, command: list | None = None
             ) -> dict:
    """What run.json records: how the run was made and what it cost.

    Returns
    -------
    dict
        ``grid``, ``unknowns``, ``scheme``, ``integrator`` (registry name), ``method`` (the
        integrator and its options), ``rtol``, ``atol``, ``duration_h``, ``wall_s``,
        ``stats``, ``tracer_drift``, ``success``, ``message``, ``versions``, ``python``,
        ``platform``, ``created`` (UTC) and ``command``.
    """
    return {
        "grid": result.grid.to_dict(),
        "unknowns": result.stats.get("n", result.grid.n),
        "scheme": result.scheme,
        "integrator": integrator or result.integrator or None,
        "method": result.method,
        "rtol": result.rtol,
        "atol": result.atol,
        "duration_h": result.scene.duration,
        "wall_s": result.stats.get("wall_s"),
        "stats": result.stats,
        "tracer_drift": result.mass_drift,
        "success": result.success,
        "message": result.message,
        "versions": _versions(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": command,
    }


def _versions() -> dict:
    out = {}
    for dist in DEPENDENCIES:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
