"""Scene files: a :class:`~mol_drum.scene.Scene` (plus an optional grid and solver) as TOML.

The format mirrors the dataclasses one to one, so there is nothing to learn twice:

* each table is a field of :class:`Scene` (``[geometry]``, ``[flow]``, ``[diffusion]``,
  ``[initial]``, ``[observe]``), each key is a field of its parameter class, with the same
  name; ``duration`` is a top-level key;
* the units are those of the whole package, millimetres and hours, and the writer puts the
  unit of every key in a comment beside it (:data:`KEYS` is that documentation);
* two optional tables say how to solve: ``[grid]`` (:class:`~mol_drum.grid.Grid`) and
  ``[solver]`` (:class:`Solver`); an optional top-level ``name`` labels figures;
* a key left out takes its default, so a file holding only the changes is a valid scene;
* ``None`` has no TOML spelling: a key whose default is ``None`` is left out (the writer
  shows it as a comment), and ``diagram_every = false`` means "no diagram".

Reading is strict: an unknown table or key, a value of the wrong TOML type or a value out of
range is a ``ValueError`` naming the file, the key (``table.key``) and what is allowed. Range
checks are those of the parameter classes (:mod:`mol_drum.params`); this module adds only
the type checks that TOML needs. Floats are written with ``repr`` so that
``read_scene_file(write_scene_file(...))`` returns an equal scene, bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..numerics.grid import Grid
from ..numerics.integrators import INTEGRATORS
from ..numerics.method import Solver
from ..numerics.schemes import SCHEMES
from ..model.params import (INTERFACE_RULES, Diffusion, Geometry, Observe, Pulses, SurfaceFlow,
                     _DictRoundTrip)
from ..model.scene import Scene

__all__ = ["SceneFile", "KEYS", "read_scene", "read_scene_file", "write_scene_file",
           "parse_scene_text", "scene_file_text"]



@dataclass(frozen=True)
class SceneFile:
    """The content of a scene file.

    Attributes
    ----------
    scene : Scene
    grid : Grid or None
        The ``[grid]`` table, None when the file has none.
    solver : Solver or None
        The ``[solver]`` table, None when the file has none.
    name : str or None
        The top-level ``name`` (a label for figures), None when absent.
    """

    scene: Scene
    grid: Grid | None = None
    solver: Solver | None = None
    name: str | None = None


#: Tables of a scene file: table name -> parameter class (the scene's own tables first).
TABLES = {"geometry": Geometry, "flow": SurfaceFlow, "diffusion": Diffusion,
          "initial": Pulses, "observe": Observe, "grid": Grid, "solver": Solver}

#: Every key of a scene file: ``"table.key"`` -> (unit, meaning). The writer's comments and
#: the README's table come from here. Top-level keys have no table prefix; "" = no unit.
KEYS = {
    "name": ("", "label used in figure titles (optional; default: the file name)"),
    "duration": ("h", "simulated time (> 0)"),
    "geometry.r_inner": ("mm", "inner cylinder radius r_i (> 0)"),
    "geometry.r_outer": ("mm", "outer (transparent) cylinder radius r_s (> r_inner)"),
    "geometry.length": ("mm", "drum length L (> 0)"),
    "geometry.surface_thickness": ("mm", "surface-layer thickness r_s - r_b "
                                         "(0 < value < r_outer - r_inner)"),
    "flow.A": ("mm/h", "sine coefficients A_k of v_x^s, Eq. (3); defaults are illustrative"),
    "flow.B": ("mm/h", "cosine coefficients B_k of v_x^s, Eq. (3)"),
    "diffusion.surface_axial": ("mm^2/h", "D_x^s, surface layer, axial (>= 0)"),
    "diffusion.surface_radial": ("mm^2/h", "D_r^s, surface layer, radial (>= 0)"),
    "diffusion.inner_axial": ("mm^2/h", "D_x^i, inner layer, axial (>= 0)"),
    "diffusion.inner_radial": ("mm^2/h", "D_r^i, inner layer, radial (>= 0)"),
    "diffusion.interface": ("", "face diffusivity rule at r_b: "
                                + " or ".join(f'"{r}"' for r in INTERFACE_RULES)),
    "initial.count": ("", "number of coloured pulses (integer >= 1)"),
    "initial.centres": ("mm", "pulse centres, one per pulse; leave out for k L/(count+1)"),
    "initial.width": ("mm", "pulse width (> 0)"),
    "initial.edge": ("mm", "edge smoothing delta (>= 0; 0 = sharp top-hats)"),
    "observe.diagram_every": ("h", "interval of the surface diagram (1/120 h = 30 s, as the "
                                   "camera); false = no diagram"),
    "observe.snapshots": ("h", "times of the kept cross-sections phi(r, x); leave out for "
                               "the end of the run, [] for none"),
    "observe.mass": ("", "true/false: record the total tracer (mm^3)"),
    "grid.nx": ("", "axial cells over the length (integer >= 1)"),
    "grid.n_inner": ("", "radial cells across the inner layer r_i..r_b (integer >= 1)"),
    "grid.n_surface": ("", "radial cells across the surface layer r_b..r_s (integer >= 1)"),
    "solver.scheme": ("", "advection scheme: " + ", ".join(f'"{s}"' for s in sorted(SCHEMES))),
    "solver.integrator": ("", "time integrator: "
                              + ", ".join(f'"{s}"' for s in sorted(INTEGRATORS))),
    "solver.rtol": ("", "relative tolerance of the integrator (0 < rtol < 1)"),
    "solver.atol": ("", "absolute tolerance of the integrator; phi is dimensionless "
                        "(0 < atol < 1)"),
}

_TITLES = {
    "geometry": "Drum geometry (mm).",
    "flow": "Surface axial velocity v_x^s(x) = sum_k A_k sin(2k pi x~) + B_k cos((2k-1) pi x~),"
            "\n# x~ = x/L - 1/2 (mm/h); any number of harmonics.",
    "diffusion": "Diffusivities per layer and direction (mm^2/h).",
    "initial": "Initial tracer: coloured pulses spanning r_i..r_s (Fig. 1a).",
    "observe": "What the run keeps.",
    "grid": "Finite-volume grid (optional; CLI --grid overrides).",
    "solver": "Numerical method (optional; CLI --scheme/--integrator override).",
}


def read_scene_file(path) -> SceneFile:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    SceneFile

    Raises
    ------
    ValueError
        The file is missing or not TOML, or a table or key is unknown, of the wrong type or
        out of range; the message names the file and the key (``table.key``).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")      # a BOM (Windows Notepad) is fine
    except OSError as exc:
        raise ValueError(f"cannot read scene file {str(path)!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text (UTF-8) file") from None
    return parse_scene_text(text, source=str(path))


def parse_scene_text(text: str, source: str = "<string>") -> SceneFile:
    """Parse scene-file TOML ``text``; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: not valid TOML: {exc}") from None
    top_keys = {"name", "duration"}
    for key in data:
        if key not in TABLES and key not in top_keys:
            raise ValueError(f"{source}: unknown key {key!r}; allowed at the top level: "
                             f"{sorted(top_keys)} and the tables "
                             f"{['[' + t + ']' for t in TABLES]}")
    parts = {}
    for table, cls in TABLES.items():
        if table in data:
            parts[table] = _build_table(source, table, cls, data[table])
    name = data.get("name")
    if name is not None and not isinstance(name, str):
        raise ValueError(f"{source}: name: must be a string, got {_describe(name)}")
    scene_args = {t: parts[t] for t in ("geometry", "flow", "diffusion", "initial", "observe")
                  if t in parts}
    if "duration" in data:
        scene_args["duration"] = _check_value(source, "duration", data["duration"], "float")
    try:
        scene = Scene(**scene_args)
    except ValueError as exc:
        raise ValueError(f"{source}: {_scene_key(str(exc))}: {exc}") from None
    return SceneFile(scene=scene, grid=parts.get("grid"), solver=parts.get("solver"),
                     name=name)


def scene_file_text(scene: Scene, grid: Grid | None = None, solver: Solver | None = None,
                    name: str | None = None) -> str:
    """The commented TOML text of ``scene`` (and ``grid``, ``solver`` when given).

    Raises
    ------
    ValueError
        ``scene.initial`` is a callable, which a file cannot hold.
    """
    if not isinstance(scene.initial, Pulses):
        raise ValueError("this scene's initial condition is a Python callable phi0(r, x), "
                         "which cannot be written to a scene file; only Pulses can")
    lines = ["# mol_drum scene file (units: mm and h). Run it: python -m mol_drum run FILE",
             "# Every key may be left out to take its default; an unknown key is an error.",
             ""]
    if name is not None:
        lines.append(_line("name", name, KEYS["name"]))
    lines.append(_line("duration", scene.duration, KEYS["duration"]))
    tables = [("geometry", scene.geometry), ("flow", scene.flow),
              ("diffusion", scene.diffusion), ("initial", scene.initial),
              ("observe", scene.observe)]
    tables += [("grid", grid)] if grid is not None else []
    tables += [("solver", solver)] if solver is not None else []
    for table, obj in tables:
        lines += ["", f"# {_TITLES[table]}", f"[{table}]"]
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            comment = KEYS[f"{table}.{f.name}"]
            if value is None and f.default is None:
                lines.append(f"# {f.name} = ...  # {_comment(comment)}")
            else:
                lines.append(_line(f.name, False if value is None else value, comment))
    return "\n".join(lines) + "\n"


def write_scene_file(path, scene: Scene, grid: Grid | None = None,
                     solver: Solver | None = None, name: str | None = None) -> Path:
    """Write ``scene`` (and ``grid``, ``solver``) to ``path`` as a commented scene file.

    Nothing is written when the scene cannot be stored (callable initial condition).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    text = scene_file_text(scene, grid, solver, name)
    path = Path(path)
    path.write_text(text, encoding="utf-8")
    return path


def _build_table(source, table, cls, data):
    if not isinstance(data, dict):
        raise ValueError(f"{source}: {table}: must be a table [{table}], got "
                         f"{_describe(data)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            raise ValueError(f"{source}: unknown key {table}.{key}; allowed in [{table}]: "
                             f"{list(fields)}")
    values = {}
    for key, value in data.items():
        f = fields[key]
        optional = "None" in str(f.type)
        if optional and f.default is not None and value is False:
            values[key] = None      # diagram_every = false: no diagram
            continue
        spelling = "" if not optional else (" (or leave the key out)" if f.default is None
                                            else " or false")
        values[key] = _check_value(source, f"{table}.{key}", value, str(f.type), spelling)
    try:
        return cls.from_dict(values)
    except ValueError as exc:
        word = str(exc).split(" ", 1)[0]
        key = f"{table}.{word}" if word in fields else f"[{table}]"
        raise ValueError(f"{source}: {key}: {exc}") from None


def _check_value(source, key, value, annotation, none_spelling=""):
    """The TOML type check of ``value`` against a dataclass annotation string."""
    kind = annotation.replace("| None", "").strip()
    ok = {"float": _is_number(value),
          "int": isinstance(value, int) and not isinstance(value, bool),
          "str": isinstance(value, str),
          "bool": isinstance(value, bool),
          "tuple": isinstance(value, list) and all(_is_number(v) for v in value)}[kind]
    if not ok:
        want = {"float": "a number", "int": "an integer", "str": "a string",
                "bool": "true or false", "tuple": "an array of numbers"}[kind]
        unit = KEYS.get(key, ("", ""))[0]
        unit = f" in {unit}" if unit else ""
        raise ValueError(f"{source}: {key}: must be {want}{unit}{none_spelling}, "
                         f"got {_describe(value)}")
    return value


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _describe(value):
    kind = {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)
    return f"{kind} {_toml_value(value) if not isinstance(value, dict) else '{...}'}"


def _scene_key(message):
    """The file key that a Scene-level ValueError is about."""
    word = message.split(" ", 1)[0]
    return {"duration": "duration", "snapshots": "observe.snapshots",
            "diagram_every": "observe.diagram_every", "pulse": "initial.centres"
            }.get(word, "scene")


def _line(key, value, doc):
    return f"{key} = {_toml_value(value)}  # {_comment(doc)}"


def _comment(doc):
    unit, meaning = doc
    return f"{unit}, {meaning}" if unit else meaning


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ValueError(f"cannot write {value!r} ({type(value).__name__}) to a scene file")


read_scene = read_scene_file      # the front door's name (mol_drum.read_scene)
