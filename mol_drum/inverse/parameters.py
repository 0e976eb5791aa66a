"""Free, tied and bounded scene parameters of a fit, by dotted path (:mod:`mol_drum.model.paths`).

A fit's unknowns are scalar entries of the scene: ``"diffusion.surface_axial"``,
``"flow.A[2]"``, ``"geometry.surface_thickness"``, ... A tuple field given whole
(``"flow.A"``) stands for all its entries. A *tie* ``{target: source}`` keeps ``target``
equal to ``source`` (the paper's D_r^s = D_x^s). Each free entry has bounds (physical ranges
by default) and an absolute finite-difference step (per kind of parameter: relative steps
would shrink to nothing for a B_k near 0); both defaults are the parameter's metadata
(:mod:`mol_drum.model.meta`, ``fit_bounds`` and ``fit_step``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_interval, require_number
from ..model import paths
from ..model.meta import param_info
from ..model.scene import Scene

__all__ = ["ParameterSpec", "expand", "default_step", "default_bounds"]


def expand(scene: Scene, names) -> list[str]:
    """The scalar paths of ``names``: a tuple field becomes its entries ``field[k]``.

    Raises
    ------
    ValueError
        An unknown path (listing the allowed ones), or a path that is not numeric.
    """
    try:
        return paths.scalar_paths(scene, names)
    except ValueError as exc:
        if str(exc).startswith("parameters repeat"):
            raise ValueError(f"free {exc}") from None
        raise


def default_step(name: str, value: float) -> float:
    """Absolute forward-difference step of the scene parameter ``name`` at ``value``: its
    metadata's ``fit_step`` (:meth:`mol_drum.model.meta.ParamInfo.step`)."""
    return param_info(name).step(value)


def default_bounds(scene: Scene, name: str) -> tuple[float, float]:
    """Default (low, high) of the scene parameter ``name`` in ``scene``: its metadata's
    ``fit_bounds``, else its validity range (:meth:`mol_drum.model.meta.ParamInfo.fit_range`)."""
    return param_info(name).fit_range(scene)


@dataclass(frozen=True)
class ParameterSpec:
    """The scalar unknowns of a fit and how to put them into a scene.

    Attributes
    ----------
    names : tuple of str
        Scalar paths, in the order of the parameter vector.
    tie : dict
        target path -> source path, applied after every change.
    lower, upper, steps : ndarray
        Bounds and absolute finite-difference steps per name.
    """

    names: tuple
    tie: dict
    lower: np.ndarray
    upper: np.ndarray
    steps: np.ndarray

    @classmethod
    def build(cls, scene: Scene, free, tie=None, bounds=None, steps=None) -> "ParameterSpec":
        names = tuple(expand(scene, free))
        if not names:
            raise ValueError("free must name at least one parameter")
        tie = paths.check_ties(scene, tie, varied=names, what="free")
        lo, hi = zip(*(default_bounds(scene, n) for n in names))
        lower, upper = np.array(lo, float), np.array(hi, float)
        for key, pair in (bounds or {}).items():
            targets = expand(scene, key)
            a, b = require_interval(f"bounds[{key!r}]", pair)
            for t in targets:
                if t not in names:
                    raise ValueError(f"bounds given for {t!r}, which is not free")
                valid = param_info(t).bounds
                if not (_inside(a, valid) and _inside(b, valid)):
                    raise ValueError(f"bounds[{key!r}] = {pair!r} leave the valid range "
                                     f"{valid.text()} of {t!r}")
                i = names.index(t)
                lower[i], upper[i] = a, b
        for target, source in tie.items():      # a free source stays where its target is valid
            if source in names:
                i, (a, b) = names.index(source), param_info(target).fit_range(scene)
                lower[i], upper[i] = max(lower[i], a), min(upper[i], b)
        start = [float(paths.get(scene, n)) for n in names]
        step = np.array([default_step(n, v) for n, v in zip(names, start)])
        for key, h in (steps or {}).items():
            for t in expand(scene, key):
                if t not in names:
                    raise ValueError(f"steps given for {t!r}, which is not free")
                step[names.index(t)] = require_number(f"steps[{key!r}]", h, 0, lo_open=True)
        return cls(names, tie, lower, upper, step)

    def values(self, scene: Scene) -> np.ndarray:
        """The parameter vector of ``scene``; ValueError naming a non-finite start."""
        v = np.array([float(paths.get(scene, n)) for n in self.names])
        for n, x, a, b in zip(self.names, v, self.lower, self.upper):
            if not np.isfinite(x):
                raise ValueError(f"free parameter {n!r} has no finite start value ({x!r})")
            if not a <= x <= b:
                raise ValueError(f"start value of {n!r} = {x!r} is out of its bounds "
                                 f"[{a:g}, {b:g}]")
        return v

    def apply(self, scene: Scene, theta) -> Scene:
        """``scene`` with the parameter vector ``theta`` and the ties applied."""
        out = scene.replace(**{n: float(v) for n, v in zip(self.names, theta)})
        return paths.apply_ties(out, self.tie)

    def fd_steps(self, theta) -> np.ndarray:
        """Signed steps: forward, or backward where a forward step would leave the bounds."""
        h = self.steps.copy()
        back = np.asarray(theta) + h > self.upper
        h[back] = -h[back]
        return h


def _inside(v: float, r) -> bool:
    """``v`` within the Range ``r`` (an open end excludes its value)."""
    lo_ok = r.lo is None or (v > r.lo if r.lo_open else v >= r.lo)
    hi_ok = r.hi is None or (v < r.hi if r.hi_open else v <= r.hi)
    return lo_ok and hi_ok
