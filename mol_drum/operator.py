"""Conservative finite-volume operator: dphi/dt = A phi (MODEL.md, Eq. 1 in conservative form).

For every cell c with volume V_c,

.. math:: V_c \\frac{d\\phi_c}{dt} = -\\sum_{f \\in \\partial c} \\pm F_f,
          \\qquad F_f = Q_f \\phi_f - G_f (\\phi_{p(f)} - \\phi_{m(f)})

where each interior face f separates a minus cell m(f) from a plus cell p(f) (lower x or
lower r), Q_f is its volume flux (mm^3/h) from the stream function at its two corners,
2 pi Delta psi, phi_f the face value given by the advection scheme and G_f the diffusive
conductance (mm^3/h). Walls carry no face: no advective and no diffusive flux. Every face
flux is a linear combination of cell values, F_f = sum_s w_s phi_s, which adds -w_s/V_m to
row m and +w_s/V_p to row p of A; so ``volumes @ A == 0`` column by column (the tracer is
conserved by construction) and ``A @ 1 == 0`` because sum_c Q_f out of every cell is zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp
import sparse

from .grid import Mesh
from .scene import Scene

__all__ = ["AdvectionScheme", "Operator", "SCHEMES", "assemble", "face_fluxes",
           "get_scheme"]


@dataclass(frozen=True)
class AdvectionScheme:
    """A linear face-value rule for advection.

    Attributes
    ----------
    name : str
    order : int
        Formal order of accuracy on smooth solutions (measured by the convergence tests).
    bounded : bool
        True when the scheme cannot create new extrema (phi stays in [0, 1]).
    weights : callable
        ``weights(Q, centres, faces) -> {offset: w}``: along a line of n cells with n - 1
        interior faces (face i between cells i and i + 1), the face value is
        ``phi_f = sum(w[offset] * phi[i + offset]) / Q``, i.e. ``w`` already carries the
        flux Q (shape (n - 1, m) for m parallel lines). Weights that would reach outside the
        line must be zero (the scheme handles its own wall stencils).
    """

    name: str
    order: int
    bounded: bool
    weights: Callable

    @property
    def reach(self) -> int:
        """How many cells beyond the face the stencil reaches (1 for two-point schemes)."""
        return 1


@dataclass(frozen=True)
class Operator:
    """The assembled spatial operator of a scene on a mesh.

    Attributes
    ----------
    A : scipy.sparse.csr_matrix, shape (n, n)
        dphi/dt = A @ phi (1/h); int32 index arrays (SUNDIALS' sparse solver needs them).
    radial : scipy.sparse.csr_matrix, shape (n, n)
        The radial-face part of A (tridiagonal in the r-fastest order): each radial line's
        block, used as an exactly conservative preconditioner.
    volumes : ndarray, shape (n,)
        Cell volumes (mm^3) in state order; ``volumes @ A == 0``.
    lband, uband : int
        Lower/upper half-bandwidths of A, read off its structure.
    mesh : Mesh
    scheme : str
    """

    A: sp.csr_matrix
    radial: sp.csr_matrix
    volumes: np.ndarray
    lband: int
    uband: int
    mesh: Mesh
    scheme: str

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out`` with dphi/dt at state ``y`` (in place)."""
        out[:] = self.A @ y


def assemble(mesh: Mesh, scene: Scene, scheme: str = "upwind") -> Operator:
    """Assemble the operator of ``scene`` on ``mesh`` with the advection ``scheme``.

    Terms that are zero in the scene (no flow, no diffusion in a layer) produce no entries.
    """
    adv = get_scheme(scheme)
    Qx, Qr = face_fluxes(mesh, scene)
    Gx, Gr = _conductances(mesh, scene)
    nr, nx = mesh.n_r, mesh.n_x
    # Axial faces: lines are the radial rows j; cells along a line are k = 0..nx-1.
    axial = _face_triplets(adv, Qx.T, Gx.T, mesh.x_centres, mesh.x_faces[1:-1])
    # Radial faces: lines are the axial columns k; cells along a line are j = 0..nr-1.
    radial = _face_triplets(adv, Qr, Gr, mesh.r_centres, mesh.r_faces[1:-1])
    vol = mesh.volumes

    def to_matrix(trip, along_x):
        f, cell, line, w = trip
        if along_x:   # (position along line, line) = (k, j)
            km, kp, kc = f, f + 1, cell
            jm = jp = jc = line
        else:         # (position along line, line) = (j, k)
            jm, jp, jc = f, f + 1, cell
            km = kp = kc = line
        rows_k = np.concatenate([km, kp])
        rows_j = np.concatenate([jm, jp])
        cols_k = np.concatenate([kc, kc])
        cols_j = np.concatenate([jc, jc])
        vals = np.concatenate([-w / vol[jm, km], w / vol[jp, kp]])
        # The stencil as a 4-d COO over (k, j, k', j'): duplicates are summed, and the
        # reshape to (n, n) is where the r-fastest order index = k * n_r + j is fixed.
        coo = sparse.COO(np.array([rows_k, rows_j, cols_k, cols_j]), vals,
                         shape=(nx, nr, nx, nr))
        return _csr32(coo.reshape((mesh.n, mesh.n)).to_scipy_sparse())

    A_ax = to_matrix(axial, True)
    A_rad = to_matrix(radial, False)
    A = _csr32(A_ax + A_rad)
    lband, uband = _bandwidth(A)
    return Operator(A=A, radial=A_rad, volumes=mesh.volume_vector, lband=lband, uband=uband,
                    mesh=mesh, scheme=adv.name)


def face_fluxes(mesh: Mesh, scene: Scene):
    """Volume fluxes (mm^3/h) through the interior faces, from psi at the cell corners.

    Returns
    -------
    Qx : ndarray, shape (n_r, n_x - 1)
        Through axial faces, positive towards +x: 2 pi [psi(r_{j+1}, x_f) - psi(r_j, x_f)].
    Qr : ndarray, shape (n_r - 1, n_x)
        Through radial faces, positive towards +r: -2 pi [psi(r_f, x_{k+1}) - psi(r_f, x_k)].

    Fluxes from corner values of one psi are divergence-free cell by cell to round-off, and
    zero on every wall since psi vanishes there.
    """
    psi = scene.velocity.psi(mesh.r_faces[:, None], mesh.x_faces[None, :])
    Qx = 2 * np.pi * np.diff(psi[:, 1:-1], axis=0)
    Qr = -2 * np.pi * np.diff(psi[1:-1, :], axis=1)
    return Qx, Qr


def _conductances(mesh: Mesh, scene: Scene):
    """Diffusive conductances G (mm^3/h) of the interior faces, shapes as in face_fluxes.

    Axial: D_x A_f / Delta x. Radial: the half-cell resistances in series,
    G = A_f / (h_m / D_m + h_p / D_p) ("harmonic", zero if either side is zero) or
    A_f (D_m + D_p) / 2 / (h_m + h_p) ("arithmetic"); both are D A_f / Delta r inside a layer.
    """
    d = scene.diffusion
    Dx = np.where(mesh.is_surface, d.surface_axial, d.inner_axial)
    Dr = np.where(mesh.is_surface, d.surface_radial, d.inner_radial)
    Gx = (Dx * mesh.area_x)[:, None] / np.diff(mesh.x_centres)[None, :]
    rf = mesh.r_faces[1:-1]
    h_m = (rf - mesh.r_centres[:-1])[:, None]
    h_p = (mesh.r_centres[1:] - rf)[:, None]
    D_m, D_p = Dr[:-1, None], Dr[1:, None]
    area = mesh.area_r[1:-1]
    if d.interface == "harmonic":
        with np.errstate(divide="ignore"):
            resistance = np.where(D_m > 0, h_m / np.where(D_m > 0, D_m, 1), np.inf) \
                + np.where(D_p > 0, h_p / np.where(D_p > 0, D_p, 1), np.inf)
        Gr = area / resistance
    else:
        Gr = area * (0.5 * (D_m + D_p) / (h_m + h_p))
    return Gx, np.broadcast_to(Gr, (mesh.n_r - 1, mesh.n_x))


def _face_triplets(adv: AdvectionScheme, Q, G, centres, faces):
    """(face, cell, line, weight) of F_f = sum_s w_s phi_s along lines of cells.

    ``Q`` and ``G`` have shape (n - 1, m): n cells per line, m lines.
    """
    n_f, m = Q.shape
    stencil = dict(adv.weights(Q, centres, faces)) if np.any(Q) else {}
    # Diffusion: F = -G (phi_p - phi_m) -> +G on the minus cell, -G on the plus cell.
    stencil[0] = stencil.get(0, 0.0) + G
    stencil[1] = stencil.get(1, 0.0) - G
    f_idx, line = np.meshgrid(np.arange(n_f), np.arange(m), indexing="ij")
    out = [[], [], [], []]
    for offset, w in stencil.items():
        w = np.broadcast_to(w, (n_f, m))
        cell = f_idx + offset
        keep = (w != 0) & (cell >= 0) & (cell <= n_f)
        if np.any((w != 0) & ~((cell >= 0) & (cell <= n_f))):
            raise AssertionError(f"scheme {adv.name} reaches outside the line")
        for lst, arr in zip(out, (f_idx, cell, line, w)):
            lst.append(arr[keep])
    return tuple(np.concatenate(a) if a else np.empty(0) for a in out)


def _upwind_weights(Q, centres, faces):
    """First-order upwind: phi_f = phi_m if Q > 0 else phi_p."""
    return {0: np.maximum(Q, 0.0), 1: np.minimum(Q, 0.0)}


def _central_weights(Q, centres, faces):
    """Second-order central: linear interpolation between the two centres."""
    theta = ((faces - centres[:-1]) / (centres[1:] - centres[:-1]))[:, None]
    return {0: (1 - theta) * Q, 1: theta * Q}


def _csr32(M) -> sp.csr_matrix:
    """CSR with sorted, summed entries and int32 indices (SUNDIALS SuperLU_MT needs int32)."""
    A = sp.csr_matrix(M)
    A.sum_duplicates()
    A.eliminate_zeros()
    A.indices = A.indices.astype(np.int32)
    A.indptr = A.indptr.astype(np.int32)
    return A


def _bandwidth(A) -> tuple[int, int]:
    coo = A.tocoo()
    if coo.nnz == 0:
        return 0, 0
    d = coo.row.astype(np.int64) - coo.col
    return int(max(d.max(), 0)), int(max(-d.min(), 0))


#: Advection schemes by name.
SCHEMES = {
    s.name: s for s in (
        AdvectionScheme("upwind", order=1, bounded=True, weights=_upwind_weights),
        AdvectionScheme("central", order=2, bounded=False, weights=_central_weights),
    )
}


def get_scheme(name: str) -> AdvectionScheme:
    """The advection scheme registered as ``name``; ValueError listing the choices."""
    try:
        return SCHEMES[name]
    except (KeyError, TypeError):
        raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {name!r}") from None
