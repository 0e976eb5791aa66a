r"""The derivatives a forward-sensitivity run needs: dF/dp of the right-hand side, dphi0/dp.

The semi-discrete system is dphi/dt = F(phi; p) = A(p) phi + c(phi; p), with c the limited
(anti-diffusive) part of a flux-limited scheme (zero for a linear one). The sensitivity
s_p = dphi/dp obeys

.. math:: \frac{ds_p}{dt} = \frac{\partial F}{\partial \phi} s_p
          + \frac{\partial F}{\partial p}, \qquad
          s_p(0) = \frac{\partial \phi_0}{\partial p}

(the derivative of Eq. 1's discretisation). What this module gives per parameter:

- **flow and diffusion** (``flow.A[k]``, ``flow.B[k]``, ``diffusion.*``; the mesh does not
  move): dQ/dp and dG/dp of the face fluxes (:func:`~.operator.face_fluxes`, from psi) and
  conductances by a central difference of those arrays, exact to round-off where they are
  affine in p (Q in A_k and B_k, G in D inside a layer); then dA/dp assembled from the
  scheme's weights differentiated face by face. Every weight is linear in Q on each side of
  Q = 0 (upwind, central, kappa), so the difference of the weights at Q +- tau dQ with
  tau = |Q| / (2 |dQ|) is their exact derivative; on a face where Q = 0 (a symmetry plane)
  it is the mean of the two one-sided derivatives, what a central difference of two solves
  sees. A limited scheme's c = S (Q inc(phi)) is linear in Q for a fixed upwind side, so
  dc/dp = S (dQ/dp inc(phi)) exactly, faces with Q = 0 left out.
- **geometry** (``geometry.surface_thickness``, ...: the mesh moves): a central difference
  of two operators assembled on the meshes of p +- h, h = 1e-4 |p| (its error is
  O(h^2) where the faces' upwind sides do not switch between the two).
- **initial** (``initial.centres[k]``, ``initial.width``, ``initial.edge``): a central
  difference of the exact cell averages (:func:`~.initial.pulses`), h = 1e-4 of the scale.

The state part dF/dphi s of a limited scheme is its exact directional derivative
(:func:`~.schemes.limited_linearisation`, with the limiter's slope psi'), computed for all
sensitivities at once from one evaluation of the limiter per right-hand side
(:class:`~.blocks.LimitedSensitivity`): exact wherever the limiter is smooth (rational3 and vanleer
everywhere but at ratio 0, i.e. at extrema; koren and mc also at their corners), the mean
of the one-sided slopes at a kink. So limited schemes are supported, with derivatives of
the discrete scheme as it is, not of a frozen limiter (freezing psi at the state, what a
Jacobian of the upwind part plus psi would give, is 4-11 % off the true sensitivity on the
fit-grade grid with vanleer). See docs/method.md.

**What it costs.** The sensitivity equation of a limited scheme has a right-hand side that
jumps wherever a face's limiter passes a kink (an extremum forms or vanishes: psi' jumps
from 0 to 2) or its jump phi_D - phi_U changes sign (psi jumps between 0 and 2 for
vanleer and rational3). CVODE, controlling the sensitivities' error as the state's,
retries and shortens its steps at such switches somewhere on the grid. With 11
sensitivities, 5 h, rtol 1e-3 (validation/benchmark/limited_sensitivities.py, CPU ratios to
the plain solve of the same round, load 8-14): on 345 x (16 + 12) vanleer 3670 steps
against 278 and 151 plain solves; on the fit-grade grid with kappa (linear) 134 steps
against 113 and 5.3 plain solves. Out of the error test (``sensitivity_error_control=False``
of :func:`~mol_drum.run.solve.solve`: their atol x 1e3, as close to CVODES'
``errconS = False`` as one weight vector allows) the state chooses the steps: vanleer 329
steps and 11.7 plain solves, the sensitivities' error against central differences of tight
solves 0.9e-3 - 7e-3 instead of 0.7e-3 - 1.9e-3 (fit-grade grid; the polish's forward
differences: 1.6e-2 - 5e-2). docs/performance.md has the profile and the figures.

Every derivative is scaled by the parameter's scale p_bar (:func:`parameter_scale`): the
integrated quantity is p_bar s_p, of the size of phi, so one absolute tolerance serves the
state and every sensitivity (CVODES' ``pbar``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp

from .._checks import require_choice
from ..model import paths
from ..model.meta import param_info
from ..model.params import Pulses
from .initial import initial_field, pulses
from .operator import (
    Operator,
    _LimitedCorrection,
    assemble,
    conductances,
    face_fluxes,
    stencil_matrix,
)
from .schemes import get_scheme

__all__ = ["SENSITIVITY_PARTS", "ParameterDerivative", "parameter_scale", "derivative",
           "directional_correction"]

#: The scene parts whose parameters have sensitivities.
SENSITIVITY_PARTS = ("flow", "diffusion", "geometry", "initial")

#: Relative step of the central differences of this module (of the parameter's scale).
RELATIVE_STEP = 1e-4


@dataclass(frozen=True)
class ParameterDerivative:
    """dF/dp and dphi0/dp of one scalar parameter, times its scale.

    Attributes
    ----------
    path : str
        The scalar path (``"flow.A[0]"``).
    scale : float
        p_bar, in the parameter's unit: the sensitivity integrated is p_bar ds/dp.
    dA : scipy.sparse.csr_matrix, shape (n, n)
        p_bar dA/dp of the linear part of the operator (1/h).
    dcorrection : callable or None
        ``dcorrection(phi) -> (n,)``: p_bar dc/dp of a limited scheme's correction at phi,
        but for the part carried by ``dflux``.
    ds0 : ndarray, shape (n,)
        p_bar dphi0/dp.
    dflux : ndarray or None
        p_bar dQ/dp on the faces of the operator's correction (its ``Q`` order): that part
        of dc/dp is ``scatter (dflux inc(phi))``, the increments at phi shared with the
        state's correction (:class:`~.blocks.LimitedSensitivity`).
    """

    path: str
    scale: float
    dA: sp.csr_matrix
    dcorrection: Callable | None
    ds0: np.ndarray
    dflux: np.ndarray | None = None

    def forcing(self, y: np.ndarray, correction=None) -> np.ndarray:
        """p_bar dF/dp at state ``y`` (1/h); ``correction``, the operator's, is needed
        when :attr:`dflux` is set."""
        out = self.dA @ y
        if self.dflux is not None:
            if correction is None:
                raise ValueError(f"forcing of {self.path!r}: a limited scheme's dF/dp needs "
                                 "the operator's correction (correction=op.correction)")
            out += correction.scatter @ (self.dflux * correction.increments(y))
        if self.dcorrection is not None:
            out += self.dcorrection(y)
        return out


def parameter_scale(path: str, value: float) -> float:
    """p_bar: |value|, or for a zero value the parameter's fit step over its relative step
    (the size below which the fit treats it as zero), else 1."""
    if value != 0:
        return abs(float(value))
    try:
        info = param_info(path)
    except (KeyError, ValueError):
        return 1.0
    if info.fit_step is None:
        return 1.0
    relative, minimum = info.fit_step
    return float(minimum / relative) if relative > 0 else float(minimum)


def derivative(op: Operator, scene, path: str, build_mesh: Callable) -> ParameterDerivative:
    """The :class:`ParameterDerivative` of ``scene`` in the scalar ``path`` on ``op``.

    Parameters
    ----------
    op : Operator
        The operator of ``scene`` (its mesh and scheme are used).
    scene : Scene
    path : str
        A scalar path of :data:`SENSITIVITY_PARTS` (``"diffusion.surface_axial"``,
        ``"flow.B[1]"``, ``"geometry.surface_thickness"``, ``"initial.centres[2]"``).
    build_mesh : callable
        ``build_mesh(geometry) -> Mesh``, the mesh ``op`` was assembled on for another
        geometry (the same grid and x range).

    Raises
    ------
    ValueError
        A path outside :data:`SENSITIVITY_PARTS`, or not a scalar number.
    """
    part = paths.split(path)[0]
    require_choice("sensitivity parameter part", part, SENSITIVITY_PARTS)
    value = paths.get(scene, path)
    if isinstance(value, (tuple, bool)) or not isinstance(value, (int, float)):
        raise ValueError(f"sensitivity parameter {path!r} must be one number, got {value!r}")
    if part == "initial" and not isinstance(scene.initial, Pulses):
        raise ValueError(f"sensitivity parameter {path!r} needs initial Pulses")
    scale = parameter_scale(path, value)
    lo, hi, step = _pair(scene, path, float(value), RELATIVE_STEP * scale)
    zero = sp.csr_matrix(op.A.shape)
    ds0 = np.zeros(op.n)
    if part == "initial":
        L = scene.geometry.length
        row = _pulse_derivative(op.mesh, scene.initial, L, path)
        if row is None:
            diff = pulses(op.mesh, hi.initial, L) - pulses(op.mesh, lo.initial, L)
            ds0 = op.mesh.flatten(diff) * (scale / step)
        else:
            ds0 = op.mesh.flatten(np.broadcast_to(row * scale, (op.mesh.n_r, op.mesh.n_x)))
        return ParameterDerivative(path, scale, zero, None, ds0)
    if part == "geometry":
        return _moving_mesh(op, lo, hi, scale / step, path, scale, build_mesh)
    return _fixed_mesh(op, scene, lo, hi, scale / step, path, scale)


def _pulse_derivative(mesh, p: Pulses, length: float, path: str):
    """d/dp of the exact cell averages of :func:`~.initial.pulses` for a pulse centre or the
    width, shape (n_x,), analytic (the derivative of the log cosh antiderivative); None for
    top-hat edges or another parameter (a central difference serves there).

    With a = c - w/2, b = c + w/2 and the antiderivative
    F(x) = d/2 [log cosh((x - a)/d) - log cosh((x - b)/d)]: dF/dc = -(1/2) [tanh((x - a)/d) -
    tanh((x - b)/d)] and dF/dw = (1/4) [tanh((x - a)/d) + tanh((x - b)/d)]; a cell's average
    changes by the difference of dF over its faces divided by its length. Where overlapping
    pulses are clipped to 1 the derivative is 0.
    """
    _, field, index = paths.split(path)
    xf = mesh.x_faces
    dx = np.diff(xf)
    if field not in ("centres", "width") or p.edge < 1e-9 * dx.min():
        return None
    d, half = p.edge, 0.5 * p.width
    centres = p.centres_mm(length)
    chosen = centres if field == "width" else centres[[index]]
    dF = np.zeros_like(xf)
    for c in chosen:
        ta, tb = np.tanh((xf - (c - half)) / d), np.tanh((xf - (c + half)) / d)
        dF += -0.5 * (ta - tb) if field == "centres" else 0.25 * (ta + tb)
    row = np.diff(dF) / dx
    total = pulses(mesh, p, length)[0]
    return np.where(total >= 1.0, 0.0, row)


def _pair(scene, path, value, h):
    """(scene at p - h, scene at p + h, their distance): central, or one-sided where the
    value p - h (or p + h) is not allowed."""
    try:
        lo = scene.replace(**{path: value - h})
    except ValueError:
        return scene, scene.replace(**{path: value + h}), h
    try:
        hi = scene.replace(**{path: value + h})
    except ValueError:
        return lo, scene, h
    return lo, hi, 2 * h


def _fixed_mesh(op, scene, lo, hi, factor, path, scale):
    """dA/dp exact in the weights, from the differences of Q and G (see the module)."""
    mesh = op.mesh
    adv = get_scheme(op.scheme)
    Qx, Qr = face_fluxes(mesh, scene)
    (qx_lo, qr_lo), (qx_hi, qr_hi) = face_fluxes(mesh, lo), face_fluxes(mesh, hi)
    (gx_lo, gr_lo), (gx_hi, gr_hi) = conductances(mesh, lo), conductances(mesh, hi)
    dQx, dQr = (qx_hi - qx_lo) * factor, (qr_hi - qr_lo) * factor
    dGx, dGr = (gx_hi - gx_lo) * factor, (gr_hi - gr_lo) * factor
    axial = _stencil_derivative(adv, Qx.T, dQx.T, dGx.T, mesh.x_faces, None)
    radial = _stencil_derivative(adv, Qr, dQr, dGr, mesh.r_faces, mesh.n_inner - 1)
    dA = stencil_matrix(mesh, axial, radial)
    dcorr = dflux = None
    if not adv.is_linear and (np.any(dQx) or np.any(dQr)):
        if op.correction is not None:
            dflux = op.correction.on_faces(dQx, dQr)
        dcorr = _zero_flux_derivative(op, adv, Qx, Qr, dQx, dQr)
    return ParameterDerivative(path, scale, dA, dcorr, np.zeros(op.n), dflux)


def _zero_flux_derivative(op, adv, Qx, Qr, dQx, dQr):
    """dc/dp of a limited scheme on the faces with Q = 0 (None if none moves): the mean of
    the two one-sided derivatives, from the corrections of the flux dQ and of -dQ there.
    On the faces with Q != 0 (their upwind side fixed) dc/dp = S (dQ inc), the ``dflux``
    of :class:`ParameterDerivative`."""
    zx, zr = np.where(Qx == 0, dQx, 0.0), np.where(Qr == 0, dQr, 0.0)
    if not (np.any(zx) or np.any(zr)):
        return None
    up = _LimitedCorrection(op.mesh, zx, zr, adv.limiter)
    down = _LimitedCorrection(op.mesh, -zx, -zr, adv.limiter)
    return lambda y: 0.5 * (up(y) - down(y))


def _stencil_derivative(adv, Q, dQ, dG, faces, interface) -> dict:
    """The derivative of :func:`~.operator.face_stencil` for dQ/dp and dG/dp (exact for
    weights linear in Q on each side of Q = 0)."""
    out = {0: dG, 1: -dG}
    if not (Q.shape[0] and (np.any(Q) or np.any(dQ))):
        return out
    live = (Q != 0) & (dQ != 0)
    tau = np.ones_like(Q)
    tau[live] = 0.5 * np.abs(Q[live]) / np.abs(dQ[live])
    plus = adv.weights(Q + tau * dQ, faces, interface)
    minus = adv.weights(Q - tau * dQ, faces, interface)
    for k in set(plus) | set(minus):
        out[k] = out.get(k, 0.0) + (plus.get(k, 0.0) - minus.get(k, 0.0)) / (2 * tau)
    return out


def _moving_mesh(op, lo, hi, factor, path, scale, build_mesh):
    """A central difference of two assembled operators (and initial fields) on the meshes
    of p - h and p + h."""
    ops = []
    fields = []
    for s in (lo, hi):
        mesh = build_mesh(s.geometry)
        if mesh.n != op.n:
            raise ValueError(f"sensitivity to {path!r}: the grid changes its number of cells "
                             f"with it ({op.n} -> {mesh.n})")
        ops.append(assemble(mesh, s, op.scheme))
        fields.append(initial_field(mesh, s.initial, s.geometry.length))
    dA = ((ops[1].A - ops[0].A) * factor).tocsr()
    dcorr = None
    if ops[0].correction is not None or ops[1].correction is not None:
        c_lo, c_hi = (o.correction or (lambda y: 0.0) for o in ops)

        def dcorr(y):
            return (c_hi(y) - c_lo(y)) * factor
    return ParameterDerivative(path, scale, dA, dcorr, (fields[1] - fields[0]) * factor)


def directional_correction(correction: Callable, y: np.ndarray, s: np.ndarray) -> np.ndarray:
    """dc/dphi (y) s, the directional derivative of a limited scheme's correction (1/h),
    by a central difference along ``s`` with step 1e-7 |y|_inf / |s|_inf (see the module)."""
    ns = float(np.max(np.abs(s)))
    if ns == 0.0:
        return np.zeros_like(s)
    h = 1e-7 * max(float(np.max(np.abs(y))), 1e-300) / ns
    return (correction(y + h * s) - correction(y - h * s)) / (2 * h)

