"""Scene files: a :class:`~mol_drum.model.scene.Scene` (plus an optional grid and solver) as
TOML.

The format mirrors the dataclasses one to one, so there is nothing to learn twice:

* each table is a field of :class:`Scene` (``[geometry]``, ``[flow]``, ``[diffusion]``,
  ``[initial]``, ``[observe]``), each key is a field of its parameter class, with the same
  name; ``duration`` is a top-level key;
* the units are those of the whole package, millimetres and hours, and the writer puts the
  unit, meaning and allowed range of every key in a comment beside it; all three come from
  the parameter metadata (:mod:`mol_drum.model.meta`), as do :data:`KEYS` and the generated
  table docs/scene-files.md (:func:`scene_keys_markdown`);
* two optional tables say how to solve: ``[grid]`` (:class:`~mol_drum.numerics.grid.Grid`)
  and ``[solver]`` (:class:`~mol_drum.numerics.method.Solver`); an optional top-level
  ``name`` labels figures;
* a key left out takes its default, so a file holding only the changes is a valid scene;
* ``None`` has no TOML spelling: a key whose default is ``None`` is left out (the writer
  shows it as a comment), and ``diagram_every = false`` means "no diagram".

Reading is strict: an unknown table or key, a value of the wrong TOML type or a value out of
range is a ``ValueError`` naming the file, the key (``table.key``) and what is allowed. The
TOML type of a key is its metadata ``kind``; the range checks are those of the parameter
classes, whose errors carry the field they are about. Floats are written with ``repr`` so
that ``read_scene(write_scene_file(...))`` returns an equal scene, bit for bit.

``python -m mol_drum.io.scenefile --markdown docs/scene-files.md`` regenerates the table.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..model.meta import ParameterError, ParamInfo, info_of, infos, param
from ..model.params import Diffusion, Geometry, Observe, Pulses, SurfaceFlow
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..numerics.method import Solver

__all__ = ["SceneFile", "KEYS", "read_scene", "read_scene_file", "write_scene_file",
           "parse_scene_text", "scene_file_text", "scene_keys_markdown"]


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
    name: str | None = param(None, kind="optional str", unit="", label="name",
                             meaning="label used in figure titles; left out: the file name")


#: Tables of a scene file: table name -> parameter class (the scene's own tables first).
TABLES = {"geometry": Geometry, "flow": SurfaceFlow, "diffusion": Diffusion,
          "initial": Pulses, "observe": Observe, "grid": Grid, "solver": Solver}



def _keys() -> dict[str, ParamInfo]:
    """Every key of a scene file -> its metadata, read from the fields now."""
    top = [info_of(f) for f in dataclasses.fields(SceneFile) if f.name == "name"] \
        + [info_of(f) for f in dataclasses.fields(Scene) if f.name == "duration"]
    return {i.path: i for i in top + [i for table, cls in TABLES.items()
                                      for i in infos(cls, table + ".")]}


#: Every key of a scene file: ``"table.key"`` -> its :class:`~mol_drum.model.meta.ParamInfo`
#: (top-level keys have no table prefix), in file order; built from the field metadata.
KEYS: dict[str, ParamInfo] = _keys()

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


def read_scene(path) -> SceneFile:
    """Read and validate a scene file: the scene, and its grid, solver and name.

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


#: The former name of :func:`read_scene`.
read_scene_file = read_scene


def parse_scene_text(text: str, source: str = "<string>") -> SceneFile:
    """Parse scene-file TOML ``text``; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:      # tomllib recurses into nested arrays and inline tables
        raise ValueError(f"{source}: arrays or inline tables nested too deeply (thousands "
                         "of levels); a scene file needs at most two") from None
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
    keys = _keys()
    name = _check_value(source, keys["name"], data["name"]) if "name" in data else None
    scene_args = {t: parts[t] for t in ("geometry", "flow", "diffusion", "initial", "observe")
                  if t in parts}
    if "duration" in data:
        scene_args["duration"] = _check_value(source, keys["duration"], data["duration"])
    try:
        scene = Scene(**scene_args)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc.key}: {exc}", exc.key) from None
    except ValueError as exc:
        raise ValueError(f"{source}: scene: {exc}") from None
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
    keys = _keys()
    if name is not None:
        lines.append(_line("name", name, keys["name"]))
    lines.append(_line("duration", scene.duration, keys["duration"]))
    tables = [("geometry", scene.geometry), ("flow", scene.flow),
              ("diffusion", scene.diffusion), ("initial", scene.initial),
              ("observe", scene.observe)]
    tables += [("grid", grid)] if grid is not None else []
    tables += [("solver", solver)] if solver is not None else []
    for table, obj in tables:
        lines += ["", f"# {_TITLES[table]}", f"[{table}]"]
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            comment = keys[f"{table}.{f.name}"]
            if value is None and comment.default is None:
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
    keys = {i.name: i for i in infos(cls, table + ".")}
    for key in data:
        if key not in keys:
            raise ValueError(f"{source}: unknown key {table}.{key}; allowed in [{table}]: "
                             f"{list(keys)}")
    values = {}
    for key, value in data.items():
        info = keys[key]
        if info.optional and info.default is not None and value is False:
            values[key] = None      # diagram_every = false: no diagram
        else:
            values[key] = _check_value(source, info, value)
    try:
        return cls.from_dict(values)
    except ParameterError as exc:
        key = f"{table}.{exc.key}"
        raise ParameterError(f"{source}: {key}: {exc}", key) from None
    except ValueError as exc:
        raise ValueError(f"{source}: [{table}]: {exc}") from None


#: TOML type of each metadata kind: (test, what the message asks for).
_TOML_TYPES = {
    "float": (lambda v: _is_number(v), "a number"),
    "int": (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
    "str": (lambda v: isinstance(v, str), "a string"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "tuple[float]": (lambda v: isinstance(v, list) and all(_is_number(x) for x in v),
                     "an array of numbers"),
    "table": (lambda v: isinstance(v, dict), "a table (options = {name = value})"),
}


def _check_value(source, info: ParamInfo, value):
    """The TOML type check of ``value`` against the ``kind`` of its key."""
    ok, want = _TOML_TYPES[info.base_kind]
    if not ok(value):
        unit = f" in {info.unit}" if info.unit else ""
        allowed = info.range_text()
        allowed = f" ({allowed})" if allowed else ""
        raise ParameterError(f"{source}: {info.path}: must be {want}{unit}{allowed}"
                             f"{_none_spelling(info)}, got {_describe(value)}", info.path)
    return value


def _none_spelling(info):
    if not info.optional:
        return ""
    return " (or leave the key out)" if info.default is None else " or false"


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _describe(value, limit: int = 120):
    """``value`` as the file spelled it, for a message (at most about ``limit`` characters)."""
    kind = {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), None)
    if kind is None:                # TOML dates and times: read fine, but never a parameter
        return f"a date/time {value}"
    try:
        text = _toml_value(value) if not isinstance(value, dict) else "{...}"
    except (ValueError, RecursionError):
        text = "[...]"
    if len(text) > limit:
        count = f" ({len(value)} entries)" if isinstance(value, list) else ""
        text = f"{text[:limit - 20]} ...{count}"
    return f"{kind} {text}"


def _line(key, value, info):
    return f"{key} = {_toml_value(value)}  # {_comment(info)}"


def _comment(info: ParamInfo):
    allowed = info.range_text()
    return ", ".join(p for p in (info.unit, info.meaning) if p) + \
        (f"; allowed: {allowed}" if allowed else "")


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
    if isinstance(value, Mapping):          # an inline table, e.g. [solver] options
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise ValueError(f"cannot write {value!r} ({type(value).__name__}) to a scene file")


def _toml_key(key: str) -> str:
    return key if key.replace("_", "").replace("-", "").isalnum() and key.isascii() \
        else json.dumps(key, ensure_ascii=False)


#: The TOML type of each metadata kind, in the words of the documentation.
_TYPE_WORDS = {"float": "number", "int": "integer", "str": "string", "bool": "true/false",
               "tuple[float]": "array of numbers", "table": "table"}

_DOC_INTRO = """\
# Scene files

A scene file is TOML. Each table is a part of the `Scene`, each key is a field of that part,
and units are mm and h. Any key may be left out to take its default, so a file holding only
your changes is valid (e.g. `[diffusion]` / `surface_axial = 82.0`). An unknown key, a value
of the wrong type or out of range is an error that names the file, the key and what is
allowed. [`examples/paper.toml`](../examples/paper.toml) is the paper scene with every key
written out and commented. `[grid]` and `[solver]` are optional and say how to solve.

Read a file with `mol_drum.io.scenefile.read_scene(path)`, which returns the scene, the grid,
the solver and the name; `Scene.from_toml(path)` returns the scene alone (and warns when the
file has a `[grid]` or `[solver]` table). `scene.to_toml(path)` and
`mol_drum.io.scenefile.write_scene_file(path, scene, grid, solver)` write one; a written file
reads back to an equal scene. An initial condition given as a Python function φ0(r, x)
cannot be stored in a scene file.

In the *allowed* column, `(a, b]` is an interval (for an array: each entry); a relation to
another key is checked too. A `false` for `observe.diagram_every` means no diagram.
"""


def scene_keys_markdown() -> str:
    """The page docs/scene-files.md: every key of a scene file with its type, unit, default,
    allowed values and meaning, all from the parameter metadata."""
    rows = ["| key | type | unit | default | allowed | meaning |",
            "|---|---|---|---|---|---|"]
    for key, info in _keys().items():
        kind = _TYPE_WORDS[info.base_kind] + _none_spelling(info).replace(
            " (or leave the key out)", " (optional)")
        default = "left out" if info.default is None else f"`{_toml_value(info.default)}`"
        cells = [f"`{key}`", kind, info.pretty_unit or "–", default, info.range_text(),
                 info.meaning]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return ("<!-- Generated from the parameter metadata (mol_drum/model/meta.py) by\n"
            "     python -m mol_drum.io.scenefile --markdown docs/scene-files.md\n"
            "     Do not edit: tests/io/test_scenefile.py fails when it is out of date. -->\n"
            + _DOC_INTRO + "\n" + "\n".join(rows) + "\n")


def main(argv=None) -> int:
    """``python -m mol_drum.io.scenefile --markdown [PATH]``: print or write the key table."""
    parser = argparse.ArgumentParser(prog="python -m mol_drum.io.scenefile",
                                     description=main.__doc__)
    parser.add_argument("--markdown", nargs="?", const="-", required=True, metavar="PATH",
                        help="write docs/scene-files.md to PATH ('-' or nothing: stdout)")
    args = parser.parse_args(argv)
    text = scene_keys_markdown()
    if args.markdown == "-":
        print(text, end="")
    else:
        Path(args.markdown).write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
