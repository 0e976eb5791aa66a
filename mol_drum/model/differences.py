"""What differs between two scenes, by dotted path (:mod:`mol_drum.model.paths`), and a short
physical label of a scene for figure titles ("D = 82 mm²/h, surface layer 5 mm").

Used by the figure titles (:mod:`mol_drum.io.plot`) and by run comparison
(:mod:`mol_drum.analysis.compare`), so that both name a parameter the way a scene file does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from . import paths

if TYPE_CHECKING:
    from .scene import Scene

__all__ = ["differences", "describe", "format_value"]


def differences(a: "Scene", b: "Scene", physical_only: bool = False) -> dict[str, tuple]:
    """The parameters whose values differ between ``a`` and ``b``: ``{path: (a_value, b_value)}``.

    Whole fields are compared (``"flow.A"``, not ``"flow.A[0]"``). An initial condition given
    as a function is compared as a whole under the path ``"initial"``.

    Parameters
    ----------
    a, b : Scene
    physical_only : bool
        Leave out ``observe.*`` (what is kept, not the physics).

    Returns
    -------
    dict
        In the order of :func:`mol_drum.model.paths.paths` of ``a``.
    """
    import dataclasses

    out: dict[str, tuple] = {}
    keys_a = [p for p in paths.paths(a) if "[" not in p]
    keys_b = {p for p in paths.paths(b) if "[" not in p}
    if not (dataclasses.is_dataclass(a.initial) and type(a.initial) is type(b.initial)):
        if a.initial != b.initial:
            out["initial"] = (a.initial, b.initial)
        keys_a = [p for p in keys_a if not p.startswith("initial.")]
    for path in keys_a:
        if physical_only and path.startswith("observe."):
            continue
        if path not in keys_b:
            continue
        va, vb = paths.get(a, path), paths.get(b, path)
        if not _equal(va, vb):
            out[path] = (va, vb)
    return out


def describe(scene: "Scene", reference: "Scene | None" = None, max_items: int = 4,
             parts: tuple | None = None) -> str:
    """Short label of the physical parameters of ``scene`` that differ from ``reference``.

    ``reference`` defaults to ``Scene.paper()``; an equal scene gives ``"paper scene"``.
    The surface diffusivity is written ``D = 82 mm²/h`` when axial and radial are equal,
    the thickness as ``surface layer 5 mm`` and flow coefficients as ``A = (25, 6, 3, 1.5)
    mm/h``; other paths as ``path = value``. Beyond ``max_items`` entries a count is added.
    ``parts`` (e.g. ``("geometry", "flow")`` for a figure of the flow alone) limits the label
    to those parts; nothing differing there gives ``"paper geometry and flow"``.

    Returns
    -------
    str
    """
    from .scene import Scene

    reference = Scene.paper() if reference is None else reference
    diff = differences(scene, reference, physical_only=True)
    if parts is not None:
        diff = {p: v for p, v in diff.items() if p.split(".")[0] in parts}
        if not diff:
            return ("paper " if reference == Scene.paper() else "reference ") + \
                " and ".join(parts)
    if "duration" in diff:
        diff["duration"] = diff.pop("duration")      # least interesting last
    if not diff:
        return "paper scene" if reference == Scene.paper() else "reference scene"
    items = []
    sa, sr = "diffusion.surface_axial", "diffusion.surface_radial"
    d = scene.diffusion
    if sa in diff and sr in diff and d.surface_axial == d.surface_radial:
        del diff[sa], diff[sr]
        items.append(f"D = {d.surface_axial:g} mm²/h")
    for path, (value, _) in diff.items():
        items.append(_label(path, value))
    if len(items) > max_items:
        items = items[:max_items] + [f"+{len(items) - max_items} more"]
    return ", ".join(items)


_LABELS = {
    "duration": ("{} h", "duration "),
    "geometry.surface_thickness": ("{} mm", "surface layer "),
    "geometry.r_inner": ("{} mm", "r_i = "),
    "geometry.r_outer": ("{} mm", "r_s = "),
    "geometry.length": ("{} mm", "L = "),
    "flow.A": ("{} mm/h", "A = "),
    "flow.B": ("{} mm/h", "B = "),
    "diffusion.surface_axial": ("{} mm²/h", "D_x^s = "),
    "diffusion.surface_radial": ("{} mm²/h", "D_r^s = "),
    "diffusion.inner_axial": ("{} mm²/h", "D_x^i = "),
    "diffusion.inner_radial": ("{} mm²/h", "D_r^i = "),
    "diffusion.interface": ("{}", "interface "),
    "initial.width": ("{} mm", "pulse width "),
    "initial.edge": ("{} mm", "pulse edge "),
    "initial.count": ("{}", "pulses: "),
    "initial.centres": ("{} mm", "centres "),
}


def _label(path: str, value: Any) -> str:
    unit, prefix = _LABELS.get(path, ("{}", f"{path} = "))
    if path == "initial":
        return "initial: " + (type(value).__name__ if not callable(value) else "function")
    return prefix + unit.format(format_value(value))


def format_value(value: Any) -> str:
    """A value as short text: floats with ``:g``, tuples as ``(a, b, ...)``."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(format_value(v) for v in value) + ")"
    return str(value)


def _equal(a, b) -> bool:
    try:
        return bool(a == b)
    except ValueError:          # arrays
        import numpy as np
        return bool(np.array_equal(a, b))
