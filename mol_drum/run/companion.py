"""The "tracer from below" companion run: only the part of the pulses that starts in the
inner layer (r < r_b), the run behind the paper's blurred trajectories towards the centre.

The surface diagram of a paper run is dominated by the surface-layer tracer that is carried
outwards and washed out; the tracer that starts in the inner layer comes up to the surface
only where v_r(r_b) > 0 (the upwelling zone near the centre, Fig. 3a) and then drifts towards
the centre as faint, blurred trajectories (Figs. 1b, 4a). With the linear schemes the full
run is exactly the sum of a from-above and a from-below run, so this run isolates them.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..model.params import Pulses
from ..model.scene import Scene
from ..numerics.edges import edges_from_centres
from ..numerics.initial import pulses
from .result import Result
from .solve import solve

__all__ = ["InnerOnly", "from_below_scene", "solve_from_below"]


@dataclass(frozen=True)
class InnerOnly:
    """phi0(r, x): the pulses inside the inner layer r < r_b, zero above it.

    Called with a row of uniform cell centres ``x`` (as the solver does), it returns the
    exact cell averages of the pulses (:func:`mol_drum.numerics.initial.pulses`), so the
    companion run starts from exactly the inner-layer part of the full run's field; on any
    other ``x`` the pointwise profile.

    Parameters
    ----------
    pulses : Pulses
    r_b : float
        Layer boundary (mm).
    length : float
        Drum length L (mm).
    """

    pulses: Pulses
    r_b: float
    length: float

    def __call__(self, r, x):
        x = np.asarray(x, dtype=float)
        centres = x.ravel()
        if x.size == x.shape[-1] and centres.size > 1 and np.all(np.diff(centres) > 0):
            # a row of cell centres (how the solver calls it): exact cell averages, the
            # same as the full run's Pulses, so full = from above + from below exactly
            faces = edges_from_centres(centres, 0.0, self.length)
            cells = SimpleNamespace(x_faces=faces, n_x=centres.size, n_r=1)
            row = pulses(cells, self.pulses, self.length)[0].reshape(x.shape)
        else:
            row = self.pulses.profile(x, self.length)
        return row * (np.asarray(r) < self.r_b)


def from_below_scene(scene: Scene, exclude_centre: bool = True) -> Scene:
    """``scene`` with the initial tracer limited to the inner layer.

    Parameters
    ----------
    scene : Scene
        Its initial condition must be :class:`~mol_drum.model.params.Pulses`.
    exclude_centre : bool
        Drop the pulses within 1 mm of L/2: they sit in the upwelling zone, come straight up
        and outshine the trajectories of the off-centre pulses (as in the validation's
        ``paper-blurred-trajectories`` check).

    Returns
    -------
    Scene
        Its initial condition is an :class:`InnerOnly` (a function, so the run is not
        reduced to the half drum and cannot be written to a scene file).
    """
    if not isinstance(scene.initial, Pulses):
        raise ValueError("from_below_scene needs a scene whose initial condition is Pulses, "
                         f"got {type(scene.initial).__name__}")
    g = scene.geometry
    centres = scene.initial.centres_mm(g.length)
    if exclude_centre:
        centres = centres[np.abs(centres - 0.5 * g.length) > 1.0]
    if centres.size == 0:
        raise ValueError("from_below_scene: no pulse left after excluding the centre one; "
                         "use exclude_centre=False")
    pulses = scene.initial.replace(count=int(centres.size), centres=tuple(float(c) for c
                                                                          in centres))
    return scene.replace(initial=InnerOnly(pulses, g.r_boundary, g.length))


def solve_from_below(result: Result, exclude_centre: bool = True, **options) -> Result:
    """The from-below companion of ``result``: same scene, grid, scheme and tolerances.

    Costs about twice the original run (a function initial condition forgoes the half-drum
    symmetry). ``options`` are passed to :func:`~mol_drum.run.solve.solve`.
    """
    options.setdefault("solver", result.solver)
    return solve(from_below_scene(result.scene, exclude_centre), result.grid, **options)
