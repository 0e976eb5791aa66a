"""Per-parameter metadata: unit, meaning, label, range, type and fit settings of every
parameter, kept once, on the fields of the parameter dataclasses.

A parameter is declared with :func:`param`::

    surface_axial: float = param(30.0, kind="float", unit="mm^2/h", label="D_x^s",
                                 meaning="D_x^s, surface layer, axial",
                                 bounds=Range(0, MAX_DIFFUSIVITY), fit_step=(0.02, 0.1),
                                 fit_bounds=(0, math.inf), alias="D")

and read as a :class:`ParamInfo`: :func:`param_info` for a scene path (``"duration"``,
``"diffusion.surface_axial"``, ``"flow.A[0]"``; the dotted paths of
:mod:`mol_drum.model.paths`), :func:`infos` for every field of a class (also
:class:`~mol_drum.numerics.grid.Grid` and :class:`~mol_drum.numerics.method.Solver`).

Each class's ``__post_init__`` calls :func:`validate`, so the range a value is checked against
is the range that the scene-file reader, its generated documentation (docs/scene-files.md),
figure titles (:mod:`mol_drum.model.differences`), a fit's default bounds and steps
(:mod:`mol_drum.inverse.parameters`) and the fit command's short names all read. Relations
between fields (``r_outer > r_inner``) are checked by the class itself and described by
``constraint``; both kinds of refusal are a :class:`ParameterError` that carries the field.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._checks import require_choice, require_number
from . import paths

__all__ = ["KINDS", "Range", "ParamInfo", "ParameterError", "Table", "param", "info_of",
           "infos", "param_info", "axis_label", "scene_params", "validate"]

#: The value types a parameter may have ("optional" ones also take None; a "table" is a
#: :class:`Table` of keyword -> value, e.g. an integrator's options).
KINDS = ("float", "int", "str", "bool", "tuple[float]",
         "optional float", "optional tuple[float]", "optional str", "table")

#: Metadata every parameter field carries (:func:`param` fills the optional ones with None).
REQUIRED = ("kind", "unit", "meaning", "label", "bounds")


class ParameterError(ValueError):
    """A ``ValueError`` about one parameter.

    Attributes
    ----------
    key : str
        The field, relative to the object that raised (``"r_outer"`` from a Geometry,
        ``"observe.snapshots"`` from a Scene), so that a caller can prefix its own path.
    """

    def __init__(self, message: str, key: str):
        super().__init__(message)
        self.key = key

    def __reduce__(self):           # pickles across process pools with its key
        return type(self), (str(self), self.key)


class Table(Mapping):
    """A read-only, hashable mapping of names to values, sorted by name: the value of a
    parameter of kind ``"table"`` (so that the frozen dataclass holding it stays hashable).

    ``Table({"krylov_dim": 10}) == {"krylov_dim": 10}``; values must be hashable.
    """

    __slots__ = ("_items",)

    def __init__(self, items=()):
        self._items = dict(sorted(dict(items).items()))

    def __getitem__(self, key):
        return self._items[key]

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)

    def __hash__(self):
        return hash(tuple(self._items.items()))

    def __eq__(self, other):
        return isinstance(other, Mapping) and self._items == dict(other.items())

    def __repr__(self):
        return repr(self._items)

    def __reduce__(self):
        return type(self), (self._items,)

    def to_dict(self) -> dict:
        """A plain (mutable) dict copy."""
        return dict(self._items)


@dataclass(frozen=True)
class Range:
    """The values a number may take: ``lo``/``hi`` (None = unbounded), inclusive unless open."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def text(self) -> str:
        """Interval notation, ``(0, 1e+06]``; ``""`` when unbounded."""
        if self.lo is None and self.hi is None:
            return ""
        lo = "(-inf" if self.lo is None else ("(" if self.lo_open else "[") + f"{self.lo:g}"
        hi = "inf)" if self.hi is None else f"{self.hi:g}" + (")" if self.hi_open else "]")
        return f"{lo}, {hi}"


def param(default: Any, *, kind: str, unit: str, meaning: str, label: str,
          bounds: Range = Range(), choices=None, constraint: str = "",
          title: str | None = None, fit_step: tuple | None = None,
          fit_bounds: tuple | Callable | None = None, alias: str | None = None):
    """A dataclass field holding a parameter's metadata.

    Parameters
    ----------
    default
        The field's default value.
    kind : str
        One of :data:`KINDS`.
    unit : str
        ``"mm"``, ``"h"``, ``"mm/h"``, ``"mm^2/h"``; ``""`` for a pure number or a name.
    meaning : str
        One line, as the scene-file comments and docs show it.
    label : str
        Short name in figure titles and axes (``"D_x^s"``, ``"surface layer"``).
    bounds : Range
        The range :func:`validate` checks (for tuples: each entry).
    choices : collection of str, optional
        The allowed strings (a live mapping such as a registry is fine).
    constraint : str
        A relation to other fields that the class checks itself, e.g. ``"> r_inner"``.
    title : str, optional
        Format of the figure-title item, ``"{}"`` standing for the value; default
        ``"<label> = {} <unit>"``.
    fit_step : (relative, minimum), optional
        A fit's finite-difference step, ``max(relative * |value|, minimum)``.
    fit_bounds : (low, high) or callable(scene) -> (low, high), optional
        A fit's default bounds when they differ from ``bounds``.
    alias : str, optional
        Short name on the command line (``fit --free D``).
    """
    require_choice("kind", kind, KINDS)
    return dataclasses.field(default=default, metadata={
        "kind": kind, "unit": unit, "meaning": meaning, "label": label, "bounds": bounds,
        "choices": choices, "constraint": constraint, "title": title, "fit_step": fit_step,
        "fit_bounds": fit_bounds, "alias": alias})


@dataclass(frozen=True)
class ParamInfo:
    """The metadata of one parameter (see :func:`param` for the meaning of each entry).

    ``path`` is the dotted path of the field (``"diffusion.surface_axial"``; a tuple entry's
    path ``"flow.A[0]"`` gives the info of ``"flow.A"``), ``default`` its default value.
    """

    path: str
    kind: str
    unit: str
    meaning: str
    label: str
    default: Any
    bounds: Range
    choices: Any = None
    constraint: str = ""
    title: str | None = None
    fit_step: tuple | None = None
    fit_bounds: Any = None
    alias: str | None = None

    @property
    def name(self) -> str:
        """The field name, the last part of the path."""
        return self.path.rsplit(".", 1)[-1]

    @property
    def optional(self) -> bool:
        """True when None is allowed."""
        return self.kind.startswith("optional ")

    @property
    def base_kind(self) -> str:
        """The kind without ``optional``: float, int, str, bool or tuple[float]."""
        return self.kind.removeprefix("optional ")

    @property
    def numeric(self) -> bool:
        """True for numbers and tuples of numbers (what a fit can free)."""
        return self.base_kind in ("float", "int", "tuple[float]")

    @property
    def allowed(self) -> tuple | None:
        """The allowed strings in display order (sorted for a registry), or None."""
        return None if self.choices is None else _display(self.choices)

    @property
    def pretty_unit(self) -> str:
        """The unit as figures print it (``mm²/h``)."""
        return self.unit.replace("^2", "²").replace("^3", "³")

    @property
    def axis_label(self) -> str:
        """``"D_x^s (mm²/h)"``: the label with its unit, for axes and table headers."""
        return f"{self.label} ({self.pretty_unit})" if self.unit else self.label

    def title_text(self, value: str) -> str:
        """The figure-title item for ``value`` (already formatted): ``"D_x^s = 82 mm²/h"``."""
        fmt = self.title or (f"{self.label} = {{}}" + (f" {self.pretty_unit}" if self.unit
                                                      else ""))
        return fmt.format(value)

    def range_text(self) -> str:
        """What is allowed, in words: the range, the choices and the constraint."""
        parts = [self.bounds.text()]
        if self.allowed is not None:
            parts.append("one of " + ", ".join(f'"{c}"' for c in self.allowed))
        parts.append(self.constraint)
        return "; ".join(p for p in parts if p)

    def check(self, value, name: str | None = None):
        """``value`` validated and normalised (floats, ints, tuples of floats).

        Raises
        ------
        ParameterError
            Naming ``name`` (default: the field name) and what is allowed.
        """
        return _check(self.kind, self.bounds, self.choices, self.unit,
                      self.name if name is None else name, value)

    def step(self, value: float) -> float:
        """A fit's absolute finite-difference step at ``value``."""
        if self.fit_step is None:
            raise ValueError(f"parameter {self.path!r} has no fit step: it cannot be fitted")
        relative, minimum = self.fit_step
        return max(relative * abs(value), minimum)

    def fit_range(self, scene) -> tuple[float, float]:
        """A fit's default (low, high) in ``scene``: ``fit_bounds``, else ``bounds``."""
        fb = self.fit_bounds
        if callable(fb):
            return tuple(float(v) for v in fb(scene))
        if fb is not None:
            return float(fb[0]), float(fb[1])
        b = self.bounds
        return (-math.inf if b.lo is None else b.lo), (math.inf if b.hi is None else b.hi)


def info_of(f: dataclasses.Field, prefix: str = "") -> ParamInfo:
    """The :class:`ParamInfo` of a dataclass field; ``prefix`` (``"diffusion."``) starts its
    path. A field declared without :func:`param` is a ``TypeError`` (a programming error)."""
    meta = f.metadata
    missing = [k for k in REQUIRED if k not in meta]
    if missing:
        raise TypeError(f"field {prefix}{f.name} has no parameter metadata {missing}: "
                        "declare it with mol_drum.model.meta.param(...)")
    default = None if f.default is dataclasses.MISSING else f.default
    return ParamInfo(path=prefix + f.name, default=default,
                     **{k: meta.get(k) for k in ("kind", "unit", "meaning", "label",
                                                 "bounds", "choices", "title", "fit_step",
                                                 "fit_bounds", "alias")},
                     constraint=meta.get("constraint") or "")


def infos(cls, prefix: str = "") -> list[ParamInfo]:
    """The :class:`ParamInfo` of every field of the dataclass ``cls``, in field order."""
    return [info_of(f, prefix) for f in dataclasses.fields(cls)]


def validate(obj, names=None) -> None:
    """Check and normalise the fields ``names`` (default: all) of a frozen dataclass
    instance against their metadata; :class:`ParameterError` naming the first bad one."""
    for f in dataclasses.fields(obj):
        if names is None or f.name in names:
            m = f.metadata
            if "kind" not in m:
                info_of(f)                  # the TypeError naming the field
            value = _check(m["kind"], m["bounds"], m.get("choices"), m["unit"], f.name,
                           getattr(obj, f.name))
            object.__setattr__(obj, f.name, value)


def _check(kind, bounds, choices, unit, name, value):
    """The check of :meth:`ParamInfo.check`, on the metadata entries themselves (it runs on
    every construction of a parameter class)."""
    if value is None and kind.startswith("optional "):
        return None
    kind, b = kind.removeprefix("optional "), bounds
    try:
        if kind in ("float", "int"):
            return require_number(name, value, b.lo, b.hi, integer=kind == "int",
                                  lo_open=b.lo_open, hi_open=b.hi_open, unit=unit)
        if kind == "tuple[float]":
            return _numbers(name, value, b, unit)
    except ValueError as exc:
        raise ParameterError(str(exc), name) from None
    if kind == "table":
        return _table(name, value)
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise ParameterError(f"{name} must be True or False, got {value!r}", name)
        return bool(value)
    if not isinstance(value, str) or (choices is not None and value not in choices):
        want = ("one of " + ", ".join(repr(c) for c in _display(choices))
                if choices is not None else "a string")
        raise ParameterError(f"{name} must be {want}, got {value!r}", name)
    return value


def _table(name, value) -> Table:
    """A mapping with string keys and hashable values as a :class:`Table`."""
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise ParameterError(f"{name} must be a table of name = value, got {value!r}", name)
    try:
        out = Table(value)
        hash(out)
    except TypeError:
        raise ParameterError(f"{name} must hold numbers, strings or booleans, got "
                             f"{value!r}", name) from None
    return out


def _scene_classes() -> dict:
    """Path part -> class: None -> Scene (its ``duration``), then the parts of a Scene."""
    from .scene import Scene

    out = {None: Scene}
    out.update({f.name: f.default_factory for f in dataclasses.fields(Scene)
                if f.name in paths.PARTS})
    return out


def param_info(path: str) -> ParamInfo:
    """The metadata of the scene parameter at the dotted ``path``.

    ``"flow.A[0]"`` gives the info of ``"flow.A"``; ``initial.*`` is that of
    :class:`~mol_drum.model.params.Pulses`.

    Raises
    ------
    ValueError
        ``path`` is not a scene parameter (the message lists the allowed ones).
    """
    part, name, index = paths.split(path)
    cls = _scene_classes()[part] if part in paths.PARTS or part is None else None
    fields = {} if cls is None else {f.name: f for f in dataclasses.fields(cls)}
    f = fields.get(name)
    if f is None or "kind" not in f.metadata or (
            index is not None and "tuple" not in f.metadata["kind"]):
        raise ValueError(f"unknown parameter path {path!r}; allowed: "
                         f"{', '.join(i.path for i in scene_params())} "
                         "(tuple fields also take [k])")
    return info_of(f, "" if part is None else part + ".")


def axis_label(path: str) -> str:
    """The axis label of a scene path with its unit: ``"D_x^s (mm²/h)"``, ``"A[0] (mm/h)"``
    (a tuple entry keeps its index)."""
    info = param_info(path)
    _, _, index = paths.split(path)
    label = info.label if index is None else f"{info.label}[{index}]"
    return f"{label} ({info.pretty_unit})" if info.unit else label


def scene_params() -> list[ParamInfo]:
    """Every scene parameter: ``duration``, then the fields of each part in order."""
    classes = _scene_classes()
    out = [info_of(f) for f in dataclasses.fields(classes[None]) if "kind" in f.metadata]
    for part in paths.PARTS:
        out += infos(classes[part], part + ".")
    return out


def _display(choices) -> tuple:
    """Choices in display order: a registry (mapping) sorted, a tuple as given."""
    return tuple(sorted(choices)) if isinstance(choices, Mapping) else tuple(choices)


def _numbers(name, values, bounds: Range, unit: str) -> tuple:
    """A number or a flat sequence of numbers as a tuple of floats (each checked)."""
    if isinstance(values, np.ndarray) and values.ndim > 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {values.shape}")
    if isinstance(values, (str, bytes, dict)) or not np.iterable(values):
        values = (values,)
    return tuple(require_number(name, v, bounds.lo, bounds.hi, lo_open=bounds.lo_open,
                                hi_open=bounds.hi_open, unit=unit) for v in values)
