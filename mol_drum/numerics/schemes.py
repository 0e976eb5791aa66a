"""Advection schemes: the rule for the face value phi_f of the advective flux Q_f phi_f.

Each scheme is one frozen :class:`AdvectionScheme` whose docstring is the contract; the
registry :data:`SCHEMES` maps names to them. Assembly (:mod:`mol_drum.numerics.operator`)
reads only the contract.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._checks import require_choice

__all__ = ["AdvectionScheme", "SCHEMES", "DEFAULT_SCHEME", "get_scheme", "limited_increment",
           "limited_linearisation", "mirror_extend"]


@dataclass(frozen=True)
class AdvectionScheme:
    """A rule for the advective face value phi_f.

    Attributes
    ----------
    name : str
    order : int
        Formal order of the whole two-dimensional scheme on smooth solutions, what the
        grid-refinement tests measure. Face fluxes are Q_f times one face value (midpoint
        quadrature across the face), so no scheme here exceeds 2.
    reconstruction_order : int
        Order of the one-dimensional face reconstruction from cell averages on a uniform
        line (kappa: 3).
    bounded : bool
        True when the scheme cannot create new extrema (phi stays in [0, 1]).
    weights : callable
        The linear part: ``weights(Q, faces, interface) -> {offset: w}``. Along a line of n
        cells with face coordinates ``faces`` (n + 1, mm) and n - 1 interior faces (face i
        between cells i and i + 1), the advective flux is ``Q phi_f = sum(w[offset] *
        phi[i + offset])``, so ``w`` carries Q (shape (n - 1, m) for m parallel lines).
        ``interface`` is the index of the face on r_b (radial lines) or None (axial lines).
        A stencil reaching one cell past a wall takes the wall cell's mirror image
        (phi_ghost = phi of the wall cell), which is also exact at a symmetry plane.
    limiter : callable or None
        For a nonlinear (flux-limited) scheme: ``limiter(ratio) -> psi`` and the flux is
        upwind + 1/2 Q psi(ratio) (phi_D - phi_U) with ratio = (phi_U - phi_UU) /
        (phi_D - phi_U); ``weights`` is then the upwind part, which also serves as the
        approximate (conservative) Jacobian.
    limiter_slope : callable or None
        ``limiter_slope(ratio) -> dpsi/dratio`` of ``limiter``, the differentiated flux
        of a forward sensitivity (:func:`limited_linearisation`); at a kink (ratio 0, the
        corners of koren and mc) the mean of the two one-sided slopes.
    reach : int
        Cells on each side of a face that the linear stencil uses (1: two-point schemes,
        half-bandwidth n_r; 2: kappa, half-bandwidth 2 n_r).
    """

    name: str
    order: int
    reconstruction_order: int
    bounded: bool
    weights: Callable
    limiter: Callable | None = None
    reach: int = 1
    limiter_slope: Callable | None = None

    @property
    def is_linear(self) -> bool:
        return self.limiter is None


def _upwind_weights(Q, faces, interface=None):
    """First-order upwind: phi_f = phi_m if Q > 0 else phi_p."""
    return {0: np.maximum(Q, 0.0), 1: np.minimum(Q, 0.0)}


def _central_weights(Q, faces, interface=None):
    """Second-order central: phi_f linear between the two centres, on every face.

    phi_f = (1 - theta) phi_m + theta phi_p with theta = (f - c_m) / (c_p - c_m) for the face
    f between the centres c_m < c_p. Inside a uniform layer theta = 1/2; on r_b, between an
    inner cell of width dr_i and a surface cell of width dr_s, theta = dr_i / (dr_i + dr_s)
    (0.77 on the default grid): linear interpolation in the unequal cells, not the mean.
    """
    centres = 0.5 * (faces[1:] + faces[:-1])
    inner = faces[1:-1]
    theta = ((inner - centres[:-1]) / (centres[1:] - centres[:-1]))[:, None]
    return {0: (1 - theta) * Q, 1: theta * Q}


def _kappa_weights(Q, faces, interface=None):
    """Third-order upwind-biased kappa = 1/3 scheme, upwind next to the layer interface.

    phi_f = -1/6 phi_UU + 5/6 phi_U + 1/3 phi_D: the face value of the quadratic matching
    three cell averages on a uniform line, which every stencil here is, because the three
    faces whose stencils would cross r_b take the upwind value instead. The exact solution
    jumps at r_b where tracer wells up from the diffusion-free inner layer, and a quadratic
    across that jump oscillated: on 345 x (16 + 12) a spacing-aware quadratic there gave phi
    in [-0.50, 2.08] and 6.1 % diagram error, upwind at the interface [-0.08, 1.05] and
    0.49 % (paper scene against the benchmark reference). Half-bandwidth 2 n_r.
    """
    pos, neg = np.maximum(Q, 0.0), np.minimum(Q, 0.0)
    w = {-1: -pos / 6, 0: 5 * pos / 6 + neg / 3, 1: pos / 3 + 5 * neg / 6, 2: -neg / 6}
    if interface is not None:
        near = np.abs(np.arange(Q.shape[0]) - interface) <= 1
        up = _upwind_weights(Q, faces)
        w = {k: np.where(near[:, None], up.get(k, 0.0), v) for k, v in w.items()}
    return w


def mirror_extend(faces):
    """Face coordinates with one mirrored ghost cell added beyond each wall."""
    return np.concatenate([[2 * faces[0] - faces[1]], faces, [2 * faces[-1] - faces[-2]]])


def _van_leer(ratio):
    """van Leer's limiter psi(r) = (r + |r|) / (1 + |r|): smooth, TVD, psi(1) = 1."""
    return (ratio + np.abs(ratio)) / (1.0 + np.abs(ratio))


def _koren(ratio):
    """Koren's limiter psi(r) = max(0, min(2r, (2 + r)/3, 2)): TVD, and the kappa = 1/3
    face value (third-order reconstruction) wherever 0.4 <= r <= 4."""
    return np.maximum(0.0, np.minimum(np.minimum(2.0 * ratio, (2.0 + ratio) / 3.0), 2.0))


def _monotonized_central(ratio):
    """van Leer's monotonized central limiter psi(r) = max(0, min(2r, (1 + r)/2, 2)): TVD,
    the central (Fromm, kappa = 0) slope wherever 1/3 <= r <= 3."""
    return np.maximum(0.0, np.minimum(np.minimum(2.0 * ratio, 0.5 * (1.0 + ratio)), 2.0))


def _rational3(ratio):
    """A smooth bounded third-order limiter, psi(r) = 2r (2r^2 + 1) / (2r^3 + 3r^2 + 1), r > 0.

    Rational like van Leer's (no kinks but the one at r = 0, so CVODE's error test is not
    tripped by the switches of piecewise limiters), with psi(1) = 1 and psi'(1) = 1/3, the
    kappa = 1/3 face value to second order in r - 1 (third-order reconstruction), and inside
    the TVD region: psi <= 2r (since 3r^2 - r + 1 > 0) and psi <= 2 (6r^2 - 2r + 2 > 0).
    """
    r = np.clip(ratio, 0.0, 1e6)                    # psi = 0 for r <= 0; r^3 stays finite
    return 2.0 * r * (2.0 * r * r + 1.0) / ((2.0 * r + 3.0) * r * r + 1.0)


def _weno3(ratio):
    """Third-order WENO (Jiang-Shu weights, scale-free: no epsilon) as a slope ratio rule.

    Candidates phi_U + (phi_U - phi_UU)/2 and (phi_U + phi_D)/2 with linear weights 1/3 and
    2/3 and smoothness (phi_U - phi_UU)^2 and (phi_D - phi_U)^2 give phi_f = phi_U +
    1/2 psi(r) (phi_D - phi_U) with psi = (r + 2 r^4)/(1 + 2 r^4) = 1 - (1 - r)/(1 + 2 r^4):
    kappa = 1/3 near r = 1 (psi(1) = 1, psi'(1) = 1/3), nearly upwind-downwind at a jump.
    Not bounded: psi < 0 for -0.79 < r < 0, so extrema can grow slightly.
    """
    r = np.clip(ratio, -1e6, 1e6)                   # r^4 stays finite
    return 1.0 - (1.0 - r) / (1.0 + 2.0 * r**4)


def _kinked(ratio, corners, slopes):
    """A piecewise-linear limiter's slope: ``slopes[k]`` between ``corners[k - 1]`` and
    ``corners[k]``, the mean of the two at a corner."""
    out = np.select([ratio < c for c in corners], slopes[:-1], slopes[-1])
    for k, c in enumerate(corners):
        out = np.where(ratio == c, 0.5 * (slopes[k] + slopes[k + 1]), out)
    return out


def _van_leer_slope(ratio):
    """dpsi/dr of van Leer's limiter: 2 / (1 + r)^2 for r > 0, 0 for r < 0, 1 at r = 0."""
    return np.where(ratio > 0, 2.0 / (1.0 + np.abs(ratio)) ** 2, np.where(ratio == 0, 1.0, 0.0))


def _koren_slope(ratio):
    """dpsi/dr of Koren's limiter: 2, 1/3, 0 on (0, 0.4), (0.4, 4), r > 4; 0 for r < 0."""
    return _kinked(ratio, (0.0, 0.4, 4.0), (0.0, 2.0, 1.0 / 3.0, 0.0))


def _monotonized_central_slope(ratio):
    """dpsi/dr of the monotonized central limiter: 2, 1/2, 0 on (0, 1/3), (1/3, 3), r > 3."""
    return _kinked(ratio, (0.0, 1.0 / 3.0, 3.0), (0.0, 2.0, 0.5, 0.0))


def _rational3_slope(ratio):
    """dpsi/dr of :func:`_rational3`: (12 r^4 - 8 r^3 + 6 r^2 + 2) / (2 r^3 + 3 r^2 + 1)^2 on
    0 < r < 1e6 (its clip), 1 at r = 0 (the mean of 2 and 0), 0 elsewhere."""
    r = np.clip(ratio, 0.0, 1e6)
    den = (2.0 * r + 3.0) * r * r + 1.0
    slope = (((12.0 * r - 8.0) * r + 6.0) * r * r + 2.0) / (den * den)
    return np.where((ratio > 0) & (ratio < 1e6), slope, np.where(ratio == 0, 1.0, 0.0))


def _weno3_slope(ratio):
    """dpsi/dr of :func:`_weno3`: (1 + 8 r^3 - 6 r^4) / (1 + 2 r^4)^2 inside its clip."""
    r = np.clip(ratio, -1e6, 1e6)
    r3 = r**3
    den = 1.0 + 2.0 * r3 * r
    return np.where(np.abs(ratio) < 1e6, (1.0 + 8.0 * r3 - 6.0 * r3 * r) / (den * den), 0.0)


def limited_increment(phi_uu, phi_u, phi_d, limiter, a_over_dplus=0.5, dplus_over_dminus=1.0):
    """phi_f - phi_U of a slope-limited upwind reconstruction (see _LimitedCorrection).

    ``a_over_dplus`` = a/d+ and ``dplus_over_dminus`` = d+/d- carry the spacing (1/2 and 1
    on a uniform line, where this is 1/2 psi(r) (phi_D - phi_U)).
    ``limiter`` maps the slope ratio to psi in [0, 2]; zero where |phi_D - phi_U| <= 1e-30.
    """
    jump = phi_d - phi_u
    # |jump| below 1e-30 contributes at most 2e-30 to the face value: take none, so that
    # the ratio stays finite (a difference-quotient Jacobian perturbs phi by ~1e-8 and made
    # jumps of 1e-300, whose ratio overflowed to inf and the limiter to nan).
    live = np.abs(jump) > 1e-30
    ratio = np.divide(phi_u - phi_uu, jump, out=np.zeros_like(jump), where=live)
    psi = np.minimum(limiter(ratio * dplus_over_dminus), 1.0 / a_over_dplus)
    return np.where(live, a_over_dplus * psi * jump, 0.0)


def limited_linearisation(phi_uu, phi_u, phi_d, limiter, slope, a_over_dplus=0.5,
                          dplus_over_dminus=1.0):
    r"""The increment of :func:`limited_increment` and its derivative in phi.

    With inc = a min(psi(g r), 1/a) (phi_D - phi_U), r = (phi_U - phi_UU) / (phi_D - phi_U),
    a = ``a_over_dplus`` and g = ``dplus_over_dminus``, the derivative along s is

    .. math:: \delta inc = k_U (s_U - s_{UU}) + k_D (s_D - s_U), \quad
              k_U = a g \psi'(g r), \quad k_D = a \min(\psi, 1/a) - k_U r

    (k_U = 0 where the clip at 1/a holds). Exact wherever the limiter is smooth; ``slope``
    gives psi' (the mean of the one-sided slopes at a kink). Differences of phi below
    :data:`KINK_LEVEL` times the local |phi| are taken as zero (round-off: a ratio of
    1e-16 is the kink at 0, not its side). Where phi_D = phi_U so, the ratio is
    +-infinite on the two sides: k_U = 0 and k_D the mean of a psi at +infinity and at
    -infinity. Where phi_UU = phi_U = phi_D too (``flat``) the increment
    is not differentiable but positively homogeneous: its derivative along s is the
    increment of s itself (:func:`limited_increment` of s), which the caller takes.

    Returns
    -------
    inc, k_up, k_down : ndarray
        Shaped like the arguments: the increment at phi and the coefficients k_U, k_D of
        the differences s_U - s_UU and s_D - s_U of a direction s (0 on ``flat`` faces).
    flat : ndarray of bool
        The faces where phi is flat.
    """
    jump = phi_d - phi_u
    live = np.abs(jump) > 1e-30
    rise = phi_u - phi_uu
    ratio = np.divide(rise, jump, out=np.zeros_like(jump), where=live)
    scaled = ratio * dplus_over_dminus
    psi = limiter(scaled)
    cap = 1.0 / a_over_dplus
    # differences at the round-off of phi are zero: the kink, not one of its sides
    level = KINK_LEVEL * np.maximum(np.maximum(np.abs(phi_uu), np.abs(phi_u)), np.abs(phi_d))
    steep = np.abs(jump) <= level          # ratio at +-infinity
    kink = np.abs(rise) <= level           # ratio at 0
    slopes = np.where(kink, slope(np.zeros_like(jump)), slope(scaled))
    k_up = np.where(live & ~steep & (psi < cap),
                    a_over_dplus * dplus_over_dminus * slopes, 0.0)
    psi = np.minimum(psi, cap)
    inc = np.where(live, a_over_dplus * psi * jump, 0.0)
    big = np.full_like(jump, 1e30)
    at_infinity = 0.5 * a_over_dplus * (np.minimum(limiter(big), cap) +
                                        np.minimum(limiter(-big), cap))
    flat = (steep | ~live) & kink
    k_down = np.where(live & ~steep, a_over_dplus * psi - k_up * ratio,
                      np.where(flat, 0.0, at_infinity))
    return inc, k_up, k_down, flat


#: Relative size of a difference of phi below which :func:`limited_linearisation` takes it as
#: zero (round-off, not a side of the limiter's kink).
KINK_LEVEL = 1e-9

#: The default scheme: the fastest to the benchmark's targets (2 % diagram, 20 %
#: cross-section error) whose values stay in [0, 1] to 1e-9 (validation/benchmark/README.md,
#: "Today's defaults").
DEFAULT_SCHEME = "rational3"

#: Advection schemes by name.
SCHEMES = {
    s.name: s for s in (
        AdvectionScheme("upwind", order=1, reconstruction_order=1, bounded=True,
                        weights=_upwind_weights),
        AdvectionScheme("central", order=2, reconstruction_order=2, bounded=False,
                        weights=_central_weights),
        AdvectionScheme("kappa", order=2, reconstruction_order=3, bounded=False,
                        weights=_kappa_weights, reach=2),
        AdvectionScheme("vanleer", order=2, reconstruction_order=2, bounded=True,
                        weights=_upwind_weights, limiter=_van_leer,
                        limiter_slope=_van_leer_slope),
        AdvectionScheme("mc", order=2, reconstruction_order=2, bounded=True,
                        weights=_upwind_weights, limiter=_monotonized_central,
                        limiter_slope=_monotonized_central_slope),
        AdvectionScheme("koren", order=2, reconstruction_order=3, bounded=True,
                        weights=_upwind_weights, limiter=_koren,
                        limiter_slope=_koren_slope),
        AdvectionScheme("rational3", order=2, reconstruction_order=3, bounded=True,
                        weights=_upwind_weights, limiter=_rational3,
                        limiter_slope=_rational3_slope),
        AdvectionScheme("weno3", order=2, reconstruction_order=3, bounded=False,
                        weights=_upwind_weights, limiter=_weno3,
                        limiter_slope=_weno3_slope),
    )
}


def get_scheme(name: str) -> AdvectionScheme:
    """The advection scheme registered as ``name``; ValueError listing the choices."""
    return SCHEMES[require_choice("scheme", name, sorted(SCHEMES))]
