"""Scene parameters addressed by dotted path: the one implementation behind
:meth:`Scene.replace`, the scene files' ``table.key`` names, a fit's ``free`` and a sweep's
``vary``.

A path is ``"duration"``, ``"<part>.<field>"`` (``"diffusion.surface_axial"``,
``"geometry.surface_thickness"``, ``"flow.A"``) or one entry of a tuple field,
``"<part>.<field>[k]"`` (``"flow.A[0]"``, zero-based). The parts are the fields of
:class:`~mol_drum.model.scene.Scene`; ``initial.*`` exists only while ``initial`` is a
:class:`~mol_drum.model.params.Pulses`. Values are validated by the parameter classes
themselves, so an out-of-range value raises their ``ValueError``.
"""

from __future__ import annotations

import dataclasses
import re
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .scene import Scene

__all__ = ["PARTS", "paths", "numeric_paths", "scalar_paths", "get", "replace", "split",
           "check_ties", "apply_ties"]

#: The parameter parts of a Scene that paths reach into (``observe`` holds no physics, but
#: its fields are addressable too so that scene files and sweeps can vary them).
PARTS = ("geometry", "flow", "diffusion", "initial", "observe")

_PATH = re.compile(r"^(?:(?P<part>[a-z_]+)\.)?(?P<field>[A-Za-z_]\w*)(?:\[(?P<index>-?\d+)\])?$")


def split(path: str) -> tuple[str | None, str, int | None]:
    """``(part, field, index)`` of a path; ``part`` None for top-level fields."""
    m = _PATH.match(path) if isinstance(path, str) else None
    if m is None:
        raise ValueError(f"parameter path {path!r} is not of the form 'part.field' or "
                         "'part.field[k]' (e.g. 'diffusion.surface_axial', 'flow.A[0]')")
    index = m["index"]
    return m["part"], m["field"], None if index is None else int(index)


def paths(scene: "Scene") -> list[str]:
    """Every addressable path of ``scene`` (whole fields; tuple entries add ``[k]``)."""
    out = ["duration"]
    for part in PARTS:
        obj = getattr(scene, part)
        if not dataclasses.is_dataclass(obj):
            continue
        for f in dataclasses.fields(obj):
            out.append(f"{part}.{f.name}")
            value = getattr(obj, f.name)
            if isinstance(value, tuple):
                out.extend(f"{part}.{f.name}[{k}]" for k in range(len(value)))
    return out


def numeric_paths(scene: "Scene") -> list[str]:
    """The paths whose value is a real number or a tuple of them: what a fit can free."""
    return [p for p in paths(scene) if _is_numeric(get(scene, p))]


def scalar_paths(scene: "Scene", names, *, what: str = "a fit can free") -> list[str]:
    """The scalar paths of ``names`` (a path or a sequence of them): a tuple field given
    whole (``"flow.A"``) becomes its entries ``flow.A[k]``. ``what`` says in the message
    who needs numbers.

    Raises
    ------
    ValueError
        An unknown path (listing the allowed ones), a path that is not numeric, or a
        repeated one.
    """
    if isinstance(names, str):
        names = (names,)
    out = []
    for name in names:
        value = get(scene, name)            # unknown path -> ValueError naming it
        if isinstance(value, tuple) and _is_numeric(value):
            out.extend(f"{name}[{k}]" for k in range(len(value)))
        elif _is_numeric(value):
            out.append(name)
        else:
            raise ValueError(f"parameter path {name!r} is not numeric ({value!r}): {what} "
                             f"only numbers; numeric paths: {', '.join(numeric_paths(scene))}")
    if len(set(out)) != len(out):
        raise ValueError(f"parameters repeat: {out}")
    return out


def get(scene: "Scene", path: str) -> Any:
    """The value at ``path`` (a float, a tuple for a whole tuple field, ...)."""
    part, field, index = _resolve(scene, path)
    value = getattr(scene, field) if part is None else getattr(getattr(scene, part), field)
    return value if index is None else value[index]


def replace(scene: "Scene", changes: dict[str, Any]) -> "Scene":
    """A copy of ``scene`` with every ``path: value`` of ``changes`` applied.

    Changes to one part are applied together (so ``flow.A[0]`` and ``flow.A[1]`` may both be
    given); a whole-part key (``"geometry"``: a Geometry) replaces that part first. Unknown
    paths raise ``ValueError`` listing the allowed ones.
    """
    top: dict[str, Any] = {}
    per_part: dict[str, dict[str, Any]] = {}
    for path, value in changes.items():
        if path in PARTS or path == "duration":
            top[path] = value
    for path, value in changes.items():
        if path in top:
            continue
        part, field, index = _resolve(scene, path)
        if part is None:
            top[field] = value
            continue
        fields = per_part.setdefault(part, {})
        if index is None:
            fields[field] = value
        else:
            current = list(fields.get(field, getattr(getattr(scene, part), field)))
            current[index] = value
            fields[field] = tuple(current)
    base = dataclasses.replace(scene, **top) if top else scene
    parts = {part: dataclasses.replace(getattr(base, part), **fields)
             for part, fields in per_part.items()}
    return dataclasses.replace(base, **parts) if parts else base


def _resolve(scene, path):
    part, field, index = split(path)
    if part is None:
        if field != "duration" or index is not None:
            _unknown(scene, path)
        return None, field, None
    obj = getattr(scene, part, None) if part in PARTS else None
    if obj is None or not dataclasses.is_dataclass(obj) \
            or field not in {f.name for f in dataclasses.fields(obj)}:
        _unknown(scene, path)
    if index is not None:
        value = getattr(obj, field)
        if not isinstance(value, tuple) or not -len(value) <= index < len(value):
            n = len(value) if isinstance(value, tuple) else 0
            raise ValueError(f"parameter path {path!r}: index {index} is out of range: "
                             f"{part}.{field} has {n} entries")
    return part, field, index


def _unknown(scene, path):
    allowed = [p for p in paths(scene) if "[" not in p]
    raise ValueError(f"unknown parameter path {path!r}; allowed: {', '.join(allowed)} "
                     "(tuple fields also take [k])")


def _is_numeric(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    return isinstance(value, tuple) and len(value) > 0 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)


def check_ties(scene: "Scene", tie: dict | None, varied=(), *, what: str = "varied") -> dict:
    """``tie`` ``{target: source}`` checked on ``scene``: both numeric paths, no target
    among ``varied`` (a target follows its source; it cannot be set as well, nor can one of
    its entries, nor can a whole tuple of which it is an entry), no chains or cycles, and
    ``scene`` with the ties applied valid (a tie that sets a thickness to a diffusivity's
    value is refused here, not at the first trial scene). ``what`` names the ``varied``
    paths in the message: "varied" (a sweep) or "free" (a fit).

    Raises
    ------
    ValueError
        Naming every bad entry.
    """
    if tie is None:
        return {}
    if not isinstance(tie, dict):
        raise ValueError(f"tie must be a dict {{target path: source path}}, got {tie!r}")
    problems = []
    for target, source in tie.items():
        for p in (target, source):
            try:
                if not _is_numeric(get(scene, p)):
                    problems.append(f"{p!r} is not a numeric parameter")
            except ValueError as exc:
                problems.append(str(exc))
        if any(v == target or v.startswith(target + "[") or target.startswith(v + "[")
               for v in varied):
            verb = {"varied": "vary", "free": "free"}.get(what, "set")
            problems.append(f"{target!r} is {what} and tied at once; {verb} it or tie it, "
                            "not both")
        if target == source:
            problems.append(f"{target!r} is tied to itself")
        elif target in tie.values():
            problems.append(f"{target!r} is a target and a source; tie each to the path it "
                            "follows")
    if not problems:
        try:
            apply_ties(scene, tie)
        except ValueError as exc:
            problems.append(f"with the ties applied, {exc}")
    if problems:
        raise ValueError("bad tie: " + "; ".join(problems))
    return dict(tie)


def apply_ties(scene: "Scene", tie: dict) -> "Scene":
    """``scene`` with every tied target set to its source's value (the paper's
    D_r^s = D_x^s is ``{"diffusion.surface_radial": "diffusion.surface_axial"}``)."""
    if not tie:
        return scene
    return replace(scene, {t: get(scene, s) for t, s in tie.items()})
