"""The paper's explicit finite-difference method: the reference the method of lines is checked
against.

A separate code path written from Eq. (1) in its *advective* form (MODEL.md, "The paper's
numerical method"); it shares with the method-of-lines solver only the model (scene,
velocity field) and the infrastructure (grid node positions, observers, Result), never the
operator.

Nodes sit at the cell centres (r_j, x_k) of the :class:`~mol_drum.numerics.grid.Mesh`;
phi^n_{j,k} is the point value there. With v_x, v_r evaluated at the nodes from Eqs. (3), (5), (6),

.. math::

    \\frac{\\phi^{n+1}_{j,k} - \\phi^n_{j,k}}{\\Delta t}
      = - v_x\\, \\delta^{\\mathrm{up}}_x \\phi - v_r\\, \\delta^{\\mathrm{up}}_r \\phi
        + \\frac{1}{r_j} \\frac{1}{\\bar h_j}\\left[(D_r r)_{j+\\frac12}
          \\frac{\\phi_{j+1} - \\phi_j}{h_{j+\\frac12}}
          - (D_r r)_{j-\\frac12} \\frac{\\phi_j - \\phi_{j-1}}{h_{j-\\frac12}}\\right]
        + D_x \\frac{1}{\\Delta x}\\left[\\frac{\\phi_{k+1} - \\phi_k}{\\Delta x}
          - \\frac{\\phi_k - \\phi_{k-1}}{\\Delta x}\\right]

(Eq. 1): first-order upwind differences ``delta^up`` (the backward difference where the
velocity is positive, the forward one where it is negative), second-order central
diffusion with the 1/r term, h_{j+1/2} = r_{j+1} - r_j the node spacing, \\bar h_j the mean
of the two spacings at node j, r_{j+1/2} the midpoint of two nodes, and forward Euler in
time. Each layer has its own D; between the last inner and the first surface node the
diffusivity follows ``Diffusion.interface`` (the distance-weighted harmonic or arithmetic
mean, :meth:`Diffusion.face_diffusivity`). The walls are no-flux: mirror (ghost) nodes copy
the wall node, so every difference reaching through a wall vanishes.

Written as dphi/dt = sum_nb c_nb (phi_nb - phi), every c_nb is >= 0, so a step is a
convex combination (phi stays within its initial bounds) exactly when

.. math:: \\Delta t \\le \\Delta t_{\\max} = 1 / \\max_{j,k} \\sum_{nb} c_{nb},

the positivity (and von Neumann) limit of forward Euler for upwind advection plus central
diffusion. Its advective part alone is the CFL limit 1/max(|v_x|/Δx + |v_r|/h), its
diffusive part alone the diffusive limit 1/max(2 D_x/Δx² + ...); both are reported, and the
step is ``safety`` times the combined limit, which is at most the smaller of the two (the
rule "min(CFL, diffusive)" alone would overshoot it where both terms matter).

The advective form does not conserve the tracer: the drift of sum V phi is reported, not
corrected. It is first order in the spacing where phi is smooth, but not across r_b where
tracer wells up from the non-diffusive inner layer into the diffusive surface layer: the
exact solution jumps there (the surface side obeys v_r phi^+ - D_r dphi/dr = v_r phi^-), and
the upwind difference across the jump injects the inflow with weight 2 h_s / (h_i + h_s)
(h_i, h_s the node spacings either side), not 1. With unequal spacings in the two layers the
drift, and the difference from the conservative solution, therefore stall at a level set by
h_i / h_s instead of vanishing; with equal spacings (e.g. 41 : 9 or, to 1 %, 9 : 2 inner :
surface cells on the paper's drum) the scheme is consistent. The validation suite uses
such grids for the comparison and reports the stall on the 16 : 12 shape of the
paper-like 1 mm grid 345 x (16 + 12) (h_i / h_s = 3.4).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from .._checks import require_number
from ..model.params import Pulses
from ..model.scene import Scene
from ..numerics.grid import Grid, Mesh
from ..numerics.initial import from_function
from ..numerics.integrators.base import sample
from ..run.observers import Observers
from ..run.progress import Progress, as_progress
from ..run.result import Result
from ..run.solve import scene_and_grid

__all__ = ["Stencil", "stencil", "stability_limits", "solve", "DEFAULT_SAFETY",
           "DEFAULT_MAX_STEPS"]

#: Fraction of the stability limit used when no step is given.
DEFAULT_SAFETY = 0.9

#: Refuse runs needing more forward-Euler steps than this (raise, never hang).
DEFAULT_MAX_STEPS = 5_000_000


@dataclass(frozen=True)
class Stencil:
    """Five-point coefficients of dphi/dt = sum_nb c_nb (phi_nb - phi) at the nodes (1/h).

    All arrays have shape (n_x, n_r), indexed [k, j] (x, r), C-ordered so that their
    flattening is the solver's state order (r fastest). ``west``/``east`` couple to
    k -/+ 1, ``down``/``up`` to j -/+ 1; coefficients through a wall are zero (mirror nodes).

    Attributes
    ----------
    west, east, down, up : ndarray, shape (n_x, n_r)
        Advective plus diffusive coefficients, each >= 0 (1/h).
    advective_rate, diffusive_rate : ndarray, shape (n_x, n_r)
        The sums of the advective and of the diffusive parts of the four coefficients (1/h).
    """

    west: np.ndarray
    east: np.ndarray
    down: np.ndarray
    up: np.ndarray
    advective_rate: np.ndarray
    diffusive_rate: np.ndarray

    @property
    def total_rate(self) -> np.ndarray:
        """sum_nb c_nb at each node (1/h): the diagonal of the explicit operator, negated."""
        return self.west + self.east + self.down + self.up


def stencil(mesh: Mesh, scene: Scene) -> Stencil:
    """The finite-difference coefficients of Eq. (1) (advective form) on the nodes of ``mesh``.

    Parameters
    ----------
    mesh : Mesh
        Its cell centres are the nodes (mm).
    scene : Scene
        Velocity field (Eqs. 3, 5, 6; mm/h) and diffusivities (mm^2/h).

    Returns
    -------
    Stencil
    """
    r = mesh.r_centres
    x = mesh.x_centres
    g = scene.geometry
    v = scene.velocity
    vx = v.vx(r[None, :], x[:, None])           # (n_x, n_r), mm/h
    vr = v.vr(r[None, :], x[:, None])

    # Node spacings with the mirror nodes beyond each wall (mm).
    hx = _spacings(x, 0.0, g.length)             # (n_x + 1,): hx[k] between k-1 and k
    hr = _spacings(r, g.r_inner, g.r_outer)      # (n_r + 1,)
    hx_mean = 0.5 * (hx[:-1] + hx[1:])           # (n_x,)
    hr_mean = 0.5 * (hr[:-1] + hr[1:])           # (n_r,)

    # Upwind advection: -v dphi/dx ~ max(v,0)/h_- (phi_W - phi) + max(-v,0)/h_+ (phi_E - phi).
    adv = {"west": np.maximum(vx, 0.0) / hx[:-1, None],
           "east": np.maximum(-vx, 0.0) / hx[1:, None],
           "down": np.maximum(vr, 0.0) / hr[None, :-1],
           "up": np.maximum(-vr, 0.0) / hr[None, 1:]}

    # Central diffusion. Axial: D_x / (h_{k+-1/2} hbar_k);
    # radial: (D_r r)_{j+-1/2} / (r_j h hbar_j).
    Dx, Dr = scene.diffusion.per_row(r > g.r_boundary)       # (n_r,) each, at the nodes
    Dr_half = _half_node_radial_diffusivity(mesh, scene, Dr)   # (n_r + 1,), walls at the ends
    r_half = np.concatenate([[g.r_inner], 0.5 * (r[1:] + r[:-1]), [g.r_outer]])
    dif = {"west": Dx[None, :] / (hx[:-1] * hx_mean)[:, None],
           "east": Dx[None, :] / (hx[1:] * hx_mean)[:, None],
           "down": (Dr_half[:-1] * r_half[:-1] / (r * hr[:-1] * hr_mean))[None, :],
           "up": (Dr_half[1:] * r_half[1:] / (r * hr[1:] * hr_mean))[None, :]}

    shape = (mesh.n_x, mesh.n_r)
    adv = {k: _through_walls_removed(a, k, shape) for k, a in adv.items()}
    dif = {k: _through_walls_removed(a, k, shape) for k, a in dif.items()}
    return Stencil(**{k: adv[k] + dif[k] for k in adv},
                   advective_rate=sum(adv.values()), diffusive_rate=sum(dif.values()))


def stability_limits(coef: Stencil) -> dict:
    """Forward-Euler step limits (h) of a stencil.

    Returns
    -------
    dict
        ``"cfl"``: 1/max(advective rate), ``"diffusive"``: 1/max(diffusive rate) and
        ``"combined"``: 1/max(total rate), the actual limit (<= both). A limit is ``inf``
        when its term is absent.
    """
    return {name: _inverse_max(rate) for name, rate in (
        ("cfl", coef.advective_rate), ("diffusive", coef.diffusive_rate),
        ("combined", coef.total_rate))}


@dataclass(frozen=True)
class ExplicitMethod:
    """``Result.solver`` of a baseline run: the attributes of a Solver, with no error
    control (the scheme is the paper's upwind finite differences); not a Solver, so such a
    run cannot be saved as a scene file."""

    scheme: str = "upwind-fd"
    integrator: str = ""
    rtol: float = float("nan")
    atol: float = float("nan")
    options: tuple = ()
    description: str = "explicit finite differences, forward Euler"


EXPLICIT = ExplicitMethod()


def solve(scene: Scene | None = None, grid: Grid | None = None, *, dt: float | None = None,
          safety: float = DEFAULT_SAFETY, max_steps: int = DEFAULT_MAX_STEPS,
          progress: Progress | None = None) -> Result:
    """Solve Eq. (1) of ``scene`` by the paper's explicit finite-difference method.

    Parameters
    ----------
    scene : Scene, optional
        Default :meth:`Scene.paper`.
    grid : Grid, optional
        Nodes at its cell centres; default :data:`mol_drum.numerics.grid.DEFAULT_GRID`.
    dt : float, optional
        Time step (h). Default ``safety`` times the stability limit. A step above the limit
        raises ``ValueError`` giving the limit.
    safety : float
        Fraction of the limit used when ``dt`` is None, in (0, 1]; default 0.9.
    max_steps : int
        Largest number of steps allowed (default 5,000,000); a run needing more raises
        ``ValueError`` before it starts.
    progress : Progress, optional
        As for :func:`mol_drum.solve`: updated at every sample time and closed at the end,
        also when the run fails; silent by default.

    Returns
    -------
    Result
        Same fields as :func:`mol_drum.solve`. ``scheme`` is "upwind-fd", ``rtol``/``atol``
        are nan (no error control). ``stats``: ``n`` nodes, ``dt_h`` (the step, h; the last
        step before each sample time is shortened to hit it exactly), ``dt_limit_h``
        ({"cfl", "diffusive", "combined"}, h), ``safety``, ``steps``, ``nfev`` (= steps),
        ``njev`` (0), ``mass_drift`` (relative, the advective form does not conserve),
        ``setup_s`` and ``wall_s``.

    Raises
    ------
    ValueError
        Bad scene, grid, ``dt``, ``safety`` or ``max_steps``, or more steps than ``max_steps``.
    mol_drum.numerics.integrators.IntegrationError
        Non-finite values (which a step within the stability limit cannot produce).
    """
    scene, grid = scene_and_grid(scene, grid)
    require_number("safety", safety, 0, 1, lo_open=True)
    require_number("max_steps", max_steps, 1, integer=True)
    progress = as_progress(progress)

    start = time.perf_counter()
    mesh = grid.build(scene.geometry)
    coef = stencil(mesh, scene)
    limits = stability_limits(coef)
    dt = _choose_step(dt, limits, safety, scene.duration)
    obs = Observers(mesh, scene.observe, scene.duration)
    n_steps = _count_steps(obs.times, dt)
    if n_steps > max_steps:
        raise ValueError(f"the run needs {n_steps} forward-Euler steps of dt = {dt:.3e} h, "
                         f"more than max_steps = {max_steps}; coarsen the grid, shorten the "
                         "run or raise max_steps")
    u = _node_values(mesh, scene)                # (n_x, n_r), state order when flattened
    setup = time.perf_counter()

    stepper = _Stepper(coef)
    state = u.reshape(-1)                        # a view: what the observers see
    previous = dict(zip(obs.times[1:].tolist(), obs.times[:-1].tolist()))

    def advance(t):
        stepper.march(u, t - previous[t], dt)
        return state

    try:
        sample(obs.times, state, advance, obs.record, progress, "the explicit scheme")
    finally:
        progress.close()
    steps = n_steps

    stats = {"n": mesh.n, "dt_h": dt, "dt_limit_h": limits, "safety": float(safety),
             "steps": steps, "nfev": steps, "njev": 0, "setup_s": setup - start}
    method = replace(EXPLICIT, description=f"{EXPLICIT.description}, dt = {dt:.4g} h")
    res = obs.result(scene, grid, solver=method, stats=stats)
    stats.update(mass_drift=res.mass_drift, wall_s=time.perf_counter() - start)
    return res


class _Stepper:
    """phi <- phi + dt * sum_nb c_nb (phi_nb - phi), in place, with preallocated work arrays.

    The neighbour terms are kept as c_nb * phi_nb minus (sum c_nb) * phi; every array is
    (n_x, n_r) and the shifted neighbours are slices, so a step is ten vector operations.
    """

    def __init__(self, coef: Stencil):
        self.w = coef.west[1:, :]
        self.e = coef.east[:-1, :]
        self.d = coef.down[:, 1:]
        self.u = coef.up[:, :-1]
        self.diag = coef.total_rate
        self.rate = np.empty_like(coef.west)
        self.tmp = np.empty_like(coef.west)

    def march(self, phi: np.ndarray, interval: float, dt: float) -> None:
        """Advance ``phi`` over ``interval`` (h) by :func:`_steps_in` steps of at most ``dt``,
        the last one shortened to end exactly there (as :func:`_count_steps` counts them)."""
        m = _steps_in(interval, dt)
        for _ in range(m - 1):
            self.step(phi, dt)
        self.step(phi, interval - (m - 1) * dt)

    def step(self, phi: np.ndarray, dt: float) -> None:
        rate, tmp = self.rate, self.tmp
        np.multiply(self.diag, phi, out=rate)
        np.negative(rate, out=rate)
        np.multiply(self.w, phi[:-1, :], out=tmp[1:, :])
        rate[1:, :] += tmp[1:, :]
        np.multiply(self.e, phi[1:, :], out=tmp[:-1, :])
        rate[:-1, :] += tmp[:-1, :]
        np.multiply(self.d, phi[:, :-1], out=tmp[:, 1:])
        rate[:, 1:] += tmp[:, 1:]
        np.multiply(self.u, phi[:, 1:], out=tmp[:, :-1])
        rate[:, :-1] += tmp[:, :-1]
        rate *= dt
        phi += rate


def _through_walls_removed(coef, direction, shape):
    """``coef`` broadcast to ``shape`` with the coefficients that reach a mirror node zeroed.

    The mirror node beyond a wall carries the wall node's value, so its difference vanishes:
    this is the no-flux condition (no diffusive flux; the normal velocity is zero anyway).
    """
    out = np.broadcast_to(coef, shape).astype(float, copy=True)
    wall = {"west": (0, slice(None)), "east": (-1, slice(None)),
            "down": (slice(None), 0), "up": (slice(None), -1)}[direction]
    out[wall] = 0.0
    return out


def _spacings(nodes, lo, hi):
    """Distances between successive nodes, with mirror nodes beyond ``lo`` and ``hi`` (mm)."""
    return np.concatenate([[2 * (nodes[0] - lo)], np.diff(nodes), [2 * (hi - nodes[-1])]])


def _half_node_radial_diffusivity(mesh: Mesh, scene: Scene, Dr):
    """D_r (mm^2/h) midway between radial nodes, shape (n_r + 1,) with the walls at the ends.

    Inside a layer it is that layer's D_r. Between two nodes on either side of r_b it is
    :meth:`Diffusion.face_diffusivity` with the nodes' distances d_m, d_p from r_b:
    ``"harmonic"`` (d_m + d_p) / (d_m / D_m + d_p / D_p), zero when either side is zero;
    ``"arithmetic"`` (d_m D_m + d_p D_p) / (d_m + d_p). The wall values do not matter
    (mirror nodes).
    """
    rb = scene.geometry.r_boundary
    r = mesh.r_centres
    D_m, D_p = Dr[:-1], Dr[1:]
    half = D_m.astype(float).copy()
    across = (r[:-1] < rb) & (r[1:] > rb)
    if np.any(across):
        half[across] = scene.diffusion.face_diffusivity(
            D_m[across], D_p[across], rb - r[:-1][across], r[1:][across] - rb)
    return np.concatenate([[Dr[0]], half, [Dr[-1]]])


def _node_values(mesh: Mesh, scene: Scene) -> np.ndarray:
    """phi_0 at the nodes (point values, the finite-difference way), shape (n_x, n_r)."""
    if isinstance(scene.initial, Pulses):
        row = scene.initial.profile(mesh.x_centres, scene.geometry.length)
        u = np.repeat(row[:, None], mesh.n_r, axis=1)
    else:
        u = from_function(mesh, scene.initial).T      # point values at the nodes, checked
    return np.ascontiguousarray(u, dtype=float)


def _choose_step(dt, limits, safety, duration):
    limit = limits["combined"]
    if dt is None:
        return min(safety * limit, duration)
    dt = require_number("dt", dt, 0, lo_open=True, unit="h")
    if dt > limit:
        raise ValueError(f"dt = {dt:.6g} h is above the stability limit {limit:.6g} h of "
                         f"advection and diffusion together (CFL alone {limits['cfl']:.6g} h, "
                         f"diffusive alone {limits['diffusive']:.6g} h); need 0 < dt <= "
                         f"{limit:.6g} h")
    return float(dt)


def _steps_in(interval, dt):
    """Steps of at most ``dt`` covering ``interval`` (h); a final sliver < 1e-9 dt is absorbed."""
    return max(1, math.ceil(interval / dt - 1e-9))


def _count_steps(times, dt):
    return sum(_steps_in(float(b) - float(a), dt) for a, b in zip(times[:-1], times[1:]))


def _inverse_max(rate):
    m = float(np.max(rate)) if rate.size else 0.0
    return 1.0 / m if m > 0 else float("inf")

