"""A Scene: everything a run needs except the grid and the numerical method."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Callable, Union

from .._checks import require_number
from . import paths
from .meta import ParameterError, Range, param, validate
from .params import Diffusion, Geometry, Observe, Pulses, SurfaceFlow
from .velocity import VelocityField

__all__ = ["Scene", "PAPER_DURATION_H"]

#: Longest run accepted (h), 114 years: beyond it the times themselves lose meaning.
MAX_DURATION_H = 1e6

#: Duration of the experiment and of the paper's simulation (h).
PAPER_DURATION_H = 5.0

Initial = Union[Pulses, Callable]


@dataclass(frozen=True)
class Scene:
    """The physical problem: drum, flow, diffusion, initial tracer, duration, observables.

    Parameters
    ----------
    geometry : Geometry
    flow : SurfaceFlow
    diffusion : Diffusion
    initial : Pulses or callable
        The seven smoothed pulses of Fig. 1a by default, or any ``phi0(r, x)`` taking
        broadcastable arrays (mm) and returning real, finite phi, normally in [0, 1]. Values
        outside [0, 1] are allowed, since Eq. (1) is linear (phi may be any multiple of a
        concentration), but :func:`mol_drum.solve` warns about them; complex or non-finite
        values are refused.
    duration : float
        Simulated time (h), default 5.
    observe : Observe
        What the run keeps (the 30 s surface diagram, the final cross-section, the tracer).
    """

    geometry: Geometry = field(default_factory=Geometry)
    flow: SurfaceFlow = field(default_factory=SurfaceFlow)
    diffusion: Diffusion = field(default_factory=Diffusion)
    initial: Initial = field(default_factory=Pulses)
    duration: float = param(PAPER_DURATION_H, kind="float", unit="h", label="duration",
                            title="duration {} h", meaning="simulated time",
                            bounds=Range(0.0, MAX_DURATION_H, lo_open=True),
                            fit_step=(0.01, 0.01), fit_bounds=(1e-6, float("inf")))
    observe: Observe = field(default_factory=Observe)

    def __post_init__(self):
        for name, cls in (("geometry", Geometry), ("flow", SurfaceFlow),
                          ("diffusion", Diffusion), ("observe", Observe)):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f"{name} must be a {cls.__name__}, "
                                     f"got {type(getattr(self, name)).__name__}", name)
        if not (isinstance(self.initial, Pulses) or callable(self.initial)):
            raise ParameterError("initial must be a Pulses or a callable phi0(r, x), "
                                 f"got {type(self.initial).__name__}", "initial")
        validate(self, ("duration",))
        duration = self.duration
        snaps = self.observe.snapshot_times(duration)
        if snaps.size and (snaps.min() < 0 or snaps.max() > duration * (1 + 1e-12)):
            raise ParameterError(f"snapshots {snaps.tolist()} are out of range: need times "
                                 f"in [0, duration = {duration}] h", "observe.snapshots")
        if self.observe.diagram_every is not None:
            try:        # its own range (> 0) is Observe's; here: at most the duration
                require_number("diagram_every", self.observe.diagram_every, 0, duration,
                               lo_open=True, unit="h")
            except ValueError as exc:
                raise ParameterError(f"{exc} (the duration)", "observe.diagram_every") from None
        if isinstance(self.initial, Pulses):
            c = self.initial.centres_mm(self.geometry.length)
            if c.min() < 0 or c.max() > self.geometry.length:
                raise ParameterError(f"pulse centres {c.tolist()} are out of range: need "
                                     f"0 <= centre <= length = {self.geometry.length} mm",
                                     "initial.centres")

    @classmethod
    def paper(cls) -> "Scene":
        """The default scene of MODEL.md: the paper's drum, illustrative flow, 5 h."""
        return cls()

    @classmethod
    def from_toml(cls, path) -> "Scene":
        """The scene of a scene file: a thin alias of
        :func:`mol_drum.io.scenefile.read_scene`, which also returns the file's grid, solver
        and name. Warns when the file has a ``[grid]`` or ``[solver]`` table, which this
        drops. ValueError names the file and key."""
        from ..io.scenefile import read_scene
        spec = read_scene(path)
        dropped = [f"[{t}]" for t in ("grid", "solver") if getattr(spec, t) is not None]
        if dropped:
            warnings.warn(f"{path}: Scene.from_toml drops the file's {' and '.join(dropped)}; "
                          "mol_drum.io.scenefile.read_scene(path) returns them",
                          UserWarning, stacklevel=2)
        return spec.scene

    def to_toml(self, path) -> None:
        """Write this scene to ``path`` as a commented scene file; ValueError when the
        initial condition is a callable (see :func:`mol_drum.io.scenefile.write_scene_file`)."""
        from ..io.scenefile import write_scene_file
        write_scene_file(path, self)

    @property
    def velocity(self) -> VelocityField:
        """The convection field of this scene."""
        return VelocityField(self.geometry, self.flow)

    @property
    def is_mirror_symmetric(self) -> bool:
        """B = 0 and pulses symmetric about L/2: the solution is mirror-symmetric."""
        return (self.flow.is_mirror_symmetric and isinstance(self.initial, Pulses)
                and self.initial.is_mirror_symmetric(self.geometry.length))

    def replace(self, **changes) -> "Scene":
        """A copy with ``changes``: whole parts (``geometry=Geometry(...)``) or dotted paths
        of :mod:`mol_drum.model.paths` (``**{"diffusion.surface_axial": 82, "flow.A[0]": 25}``).

        Unknown paths raise ``ValueError`` listing the allowed ones; values are validated by
        the parameter classes.
        """
        return paths.replace(self, changes)
