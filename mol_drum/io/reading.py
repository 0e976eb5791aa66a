"""Reading a saved run back, trusting nothing: :func:`load`.

A run folder may have been truncated (a full disk, a killed copy), edited by hand or written
by something else. Every file is read defensively and every array is checked against the
scene and grid the folder records, so a damaged folder is one ``ValueError`` naming the file
and what is wrong, never a ``BadZipFile``, ``KeyError`` or a silently inconsistent Result.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..numerics.grid import Grid
from ..run.result import Result
from .scenefile import read_scene_file

__all__ = ["load", "ARRAYS"]

#: The arrays of result.npz besides ``snapshot_times`` and ``snapshots``.
ARRAYS = ("x", "r", "diagram_times", "diagram", "mass_times", "mass")

#: run.json keys that load needs -> (check, what it must be). The method is scene.toml's
#: ``[solver]``; the flat scheme/integrator/rtol/atol/method/success/message of folders
#: written before 2026-12-24 are not read.
_INFO = {
    "stats": (lambda v: isinstance(v, dict), "a table of solver statistics"),
}


def load(folder) -> Result:
    """The Result saved in ``folder`` by :func:`mol_drum.io.export.save` (or ``python -m
    mol_drum run``).

    Checks: the three files exist and parse (scene.toml as a scene file with its
    ``[grid]`` and ``[solver]``, the method of the run, checked as every scene file is;
    run.json as JSON with the keys a run writes; result.npz as an uncorrupted archive of
    finite float arrays without pickles); the shapes match the grid in scene.toml (and
    run.json), and the diagram, snapshot and tracer times match the duration and observe
    table of scene.toml.

    Raises
    ------
    ValueError
        ``<folder>/<file> is damaged or not a mol_drum run file: <what is wrong>``, or names
        the missing file.
    """
    folder = Path(folder)
    for needed in ("result.npz", "scene.toml", "run.json"):
        if not (folder / needed).is_file():
            raise ValueError(f"{folder} does not hold a saved mol_drum run: "
                             f"{needed} is missing")
    spec = read_scene_file(folder / "scene.toml")
    for table in ("grid", "solver"):
        if getattr(spec, table) is None:
            raise _damaged(folder / "scene.toml", f"it has no [{table}] table")
    info = _read_info(folder / "run.json", spec.grid, spec.scene.duration)
    arrays, times, stack = _read_arrays(folder / "result.npz")
    _check_shapes(folder / "result.npz", spec, arrays, times, stack)
    stats = {k: tuple(v) if isinstance(v, list) else v for k, v in info["stats"].items()}
    return Result(**arrays, snapshots={float(t): s for t, s in zip(times, stack)},
                  scene=spec.scene, grid=spec.grid, solver=spec.solver, stats=stats)


def _damaged(path: Path, what: str) -> ValueError:
    return ValueError(f"{path} is damaged or not a mol_drum run file: {what}")


def _read_info(path: Path, grid: Grid, duration: float) -> dict:
    try:
        info = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise _damaged(path, "not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise _damaged(path, f"not valid JSON ({exc})") from None
    except RecursionError:
        raise _damaged(path, "JSON nested too deeply") from None
    if not isinstance(info, dict):
        raise _damaged(path, f"expected a JSON object, got {type(info).__name__}")
    for key, (ok, want) in _INFO.items():
        if key not in info:
            raise _damaged(path, f"the key {key!r} is missing")
        if not ok(info[key]):
            raise _damaged(path, f"{key} must be {want}, got {info[key]!r}")
    if "grid" in info and info["grid"] != grid.to_dict():
        raise _damaged(path, f"its grid {info['grid']} differs from scene.toml's "
                             f"{grid.to_dict()}")
    if "duration_h" in info and info["duration_h"] != duration:
        raise _damaged(path, f"its duration_h = {info['duration_h']!r} differs from "
                             f"scene.toml's duration = {duration!r} h")
    return info


def _read_arrays(path: Path):
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in (*ARRAYS, "snapshot_times", "snapshots")
                       if k not in data.files]
            if missing:
                raise _damaged(path, f"the array(s) {missing} are missing")
            arrays = {k: data[k] for k in ARRAYS}
            times, stack = data["snapshot_times"], data["snapshots"]
    except ValueError as exc:
        if "damaged" in str(exc):
            raise
        raise _damaged(path, f"unreadable array ({exc})") from None
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, KeyError) as exc:
        reason = str(exc) or type(exc).__name__
        raise _damaged(path, f"the archive is truncated or corrupt ({reason})") from None
    for key, a in {**arrays, "snapshot_times": times, "snapshots": stack}.items():
        if a.dtype.kind not in "fi":
            raise _damaged(path, f"{key} holds {a.dtype} values, not numbers")
        if not np.all(np.isfinite(a)):
            raise _damaged(path, f"{key} holds non-finite values")
    return {k: v.astype(float) for k, v in arrays.items()}, times.astype(float), \
        stack.astype(float)


def _check_shapes(path: Path, spec, arrays: dict, times, stack) -> None:
    grid, scene = spec.grid, spec.scene
    nx, n_r, T = grid.nx, grid.n_r, scene.duration
    want = {"x": (nx,), "r": (n_r,), "diagram": (arrays["diagram_times"].size, nx),
            "mass": arrays["mass_times"].shape, "snapshots": (times.size, n_r, nx)}
    got = {**{k: arrays[k].shape for k in ("x", "r", "diagram", "mass")},
           "snapshots": stack.shape}
    for key, shape in want.items():
        if got[key] != shape:
            raise _damaged(path, f"{key} has shape {got[key]}, but the grid in scene.toml "
                                 f"({grid.nx} x ({grid.n_inner} + {grid.n_surface})) and the "
                                 f"times need {shape}")
    for key in ("diagram_times", "mass_times"):
        if arrays[key].ndim != 1:
            raise _damaged(path, f"{key} must be one-dimensional, got {arrays[key].shape}")
    expected = {"diagram_times": scene.observe.diagram_times(T),
                "snapshot_times": scene.observe.snapshot_times(T)}
    kept = {"diagram_times": arrays["diagram_times"], "snapshot_times": times}
    for key, t in kept.items():
        if t.size and (t.shape != expected[key].shape
                       or not np.allclose(t, expected[key], rtol=0, atol=1e-9 * T)):
            raise _damaged(path, f"{key} ({t.size} values, {t.min():g} to {t.max():g} h) do "
                                 f"not match scene.toml's duration = {T:g} h and [observe] "
                                 f"(expected {expected[key].size} values up to "
                                 f"{expected[key].max():g} h)")
    mt = arrays["mass_times"]
    if mt.size and (mt.min() < 0 or mt.max() > T * (1 + 1e-9)):
        raise _damaged(path, f"mass_times run from {mt.min():g} to {mt.max():g} h, outside "
                             f"the duration 0..{T:g} h of scene.toml")
    L = scene.geometry.length
    if nx and (np.any(np.diff(arrays["x"]) <= 0) or arrays["x"].min() < 0
               or arrays["x"].max() > L):
        raise _damaged(path, f"x must increase within the drum length 0..{L:g} mm")
