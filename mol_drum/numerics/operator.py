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
from typing import TYPE_CHECKING, Callable

import numpy as np
import scipy.sparse as sp

from .grid import Mesh
from .schemes import DEFAULT_SCHEME, AdvectionScheme, get_scheme, limited_increment, mirror_extend

if TYPE_CHECKING:
    from ..model.scene import Scene

try:        # scipy's own CSR kernel, the one ``A @ v`` calls, without its per-call checks
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:     # pragma: no cover - a scipy that moved it: fall back to ``A @ v``
    _csr_matvec = None

__all__ = ["Operator", "assemble", "face_fluxes", "conductances", "face_stencil",
           "stencil_matrix"]


@dataclass(frozen=True)
class Operator:
    """The assembled spatial operator of a scene on a mesh.

    Attributes
    ----------
    A : scipy.sparse.csr_matrix, shape (n, n)
        dphi/dt = A @ phi (1/h); int32 index arrays (SUNDIALS' sparse solver needs them).
    volumes : ndarray, shape (n,)
        Cell volumes (mm^3) in state order; ``volumes @ A == 0``.
    lband, uband : int
        Lower/upper half-bandwidths of A, read off its structure.
    mesh : Mesh
    scheme : str
    correction : callable or None
        For a flux-limited scheme, ``correction(y) -> (n,)``, the limited anti-diffusive
        part of dphi/dt; A is then the upwind part (and the approximate Jacobian).
    Qr, Gr : ndarray, shape (n_r - 1, n_x)
        Volume fluxes (:func:`face_fluxes`) and diffusive conductances (mm^3/h) of the
        interior radial faces, kept for the integrators' radial-line preconditioner
        (:mod:`mol_drum.numerics.integrators.preconditioners`).
    """

    A: sp.csr_matrix
    volumes: np.ndarray
    lband: int
    uband: int
    mesh: Mesh
    scheme: str
    Qr: np.ndarray
    Gr: np.ndarray
    correction: Callable | None = None

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def is_linear(self) -> bool:
        """True when dphi/dt = A phi exactly (A is then the exact Jacobian)."""
        return self.correction is None

    def stencil(self):
        """A as a 4-d pydata ``sparse.COO`` over (k, j, k', j'): row cell (j, k), column cell
        (j', k'); ``stencil().coords`` give the axial and radial reach of every coupling
        directly (e.g. ``coords[2] - coords[0]`` is the axial offset).

        Built from the CSR matrix by a reshape, which is where the r-fastest order
        index = k * n_r + j is undone. (Assembly itself goes through scipy: pydata sparse's
        COO constructor and indexing compile numba kernels, about 1 s and 4 s in every new
        process, more than a whole default 5 h solve.)
        """
        import sparse

        m = self.mesh
        return sparse.COO.from_scipy_sparse(self.A).reshape((m.n_x, m.n_r, m.n_x, m.n_r))

    def matvec(self, v: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out`` with ``A @ v`` (in place), bit for bit what ``A @ v`` gives.

        The integrators call this hundreds of times per run; at fit-grade sizes (860
        unknowns) scipy's checks and the new array of ``A @ v`` cost more than the product,
        so scipy's kernel is called directly on a zeroed ``out`` (float64, contiguous).
        """
        A = self.A
        if _csr_matvec is None or v.dtype != np.float64 or out.dtype != np.float64:
            out[:] = A @ v
            return
        out.fill(0.0)
        _csr_matvec(A.shape[0], A.shape[1], A.indptr, A.indices, A.data, v, out)

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out`` with dphi/dt at state ``y`` (in place)."""
        self.matvec(y, out)
        if self.correction is not None:
            out += self.correction(y)


def assemble(mesh: Mesh, scene: Scene, scheme: str = DEFAULT_SCHEME) -> Operator:
    """Assemble the operator of ``scene`` on ``mesh`` with the advection ``scheme``.

    Terms that are zero in the scene (no flow, no diffusion in a layer) produce no entries.
    """
    adv = get_scheme(scheme)
    Qx, Qr = face_fluxes(mesh, scene)
    Gx, Gr = conductances(mesh, scene)
    # Axial faces: lines are the radial rows j; cells along a line are k = 0..nx-1.
    # Radial faces: lines are the axial columns k; cells along a line are j = 0..nr-1.
    A = stencil_matrix(mesh, face_stencil(adv, Qx.T, Gx.T, mesh.x_faces, None),
                       face_stencil(adv, Qr, Gr, mesh.r_faces, mesh.n_inner - 1))
    lband, uband = _bandwidth(A)
    correction = None
    if not adv.is_linear and (np.any(Qx) or np.any(Qr)):
        correction = _LimitedCorrection(mesh, Qx, Qr, adv.limiter)
    return Operator(A=A, volumes=mesh.volume_vector, lband=lband, uband=uband, mesh=mesh,
                    scheme=adv.name, Qr=Qr, Gr=np.ascontiguousarray(Gr), correction=correction)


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


def conductances(mesh: Mesh, scene: Scene):
    """Diffusive conductances G (mm^3/h) of the interior faces, shapes as in face_fluxes.

    Axial: D_x A_f / Delta x. Radial: D_f A_f / (h_m + h_p) with D_f from
    :meth:`Diffusion.face_diffusivity` (the interface rule; D A_f / Delta r inside a layer).
    """
    d = scene.diffusion
    Dx, Dr = d.per_row(mesh.is_surface)
    Gx = (Dx * mesh.area_x)[:, None] / np.diff(mesh.x_centres)[None, :]
    rf = mesh.r_faces[1:-1]
    h_m = (rf - mesh.r_centres[:-1])[:, None]
    h_p = (mesh.r_centres[1:] - rf)[:, None]
    D_m, D_p = Dr[:-1, None], Dr[1:, None]
    area = mesh.area_r[1:-1]
    Gr = area * d.face_diffusivity(D_m, D_p, h_m, h_p) / (h_m + h_p)
    return Gx, np.broadcast_to(Gr, (mesh.n_r - 1, mesh.n_x))


def face_stencil(adv: AdvectionScheme, Q, G, faces, interface) -> dict:
    """The weights ``{offset: w}`` of F_f = sum_s w_s phi_{f + s} on the faces along lines.

    ``Q`` and ``G`` (mm^3/h) have shape (n - 1, m): n cells per line, m lines; ``faces``
    (n + 1,) the face coordinates (mm); ``interface`` the index of the face on r_b, or None.
    The advective weights are the scheme's (``AdvectionScheme.weights``); diffusion,
    F = -G (phi_p - phi_m), adds +G on the minus cell and -G on the plus cell.
    """
    n_f = Q.shape[0]
    stencil = dict(adv.weights(Q, faces, interface)) if n_f and np.any(Q) else {}
    stencil[0] = stencil.get(0, 0.0) + G
    stencil[1] = stencil.get(1, 0.0) - G
    return stencil


def stencil_matrix(mesh: Mesh, axial: dict, radial: dict) -> sp.csr_matrix:
    """The operator (1/h, CSR with int32 indices) of the face stencils of
    :func:`face_stencil` on the axial faces (lines: radial rows, shape (n_x - 1, n_r)) and
    the radial faces (lines: axial columns, shape (n_r - 1, n_x)): each face flux adds
    -w_s/V_m to row m and +w_s/V_p to row p."""
    vol = mesh.volumes

    def to_matrix(stencil, n, m, along_x):
        f, cell, line, w = _face_triplets(stencil, n - 1, m)
        if along_x:   # (position along line, line) = (k, j)
            km, kp, kc = f, f + 1, cell
            jm = jp = jc = line
        else:         # (position along line, line) = (j, k)
            jm, jp, jc = f, f + 1, cell
            km = kp = kc = line
        rows = mesh.index(np.concatenate([jm, jp]), np.concatenate([km, kp]))
        cols = mesh.index(np.concatenate([jc, jc]), np.concatenate([kc, kc]))
        vals = np.concatenate([-w / vol[jm, km], w / vol[jp, kp]])
        # Repeated (row, col) pairs (every face adds to two diagonals) are summed by the
        # CSR conversion in _csr32.
        return _csr32(sp.coo_matrix((vals, (rows, cols)), shape=(mesh.n, mesh.n)))

    return _csr32(to_matrix(axial, mesh.n_x, mesh.n_r, True)
                  + to_matrix(radial, mesh.n_r, mesh.n_x, False))


def _face_triplets(stencil: dict, n_f: int, m: int):
    """(face, cell, line, weight) of a face stencil over ``n_f`` faces on ``m`` lines.

    A stencil cell one past a wall is mapped to its mirror image, the wall cell itself.
    """
    n = n_f + 1
    f_idx, line = np.meshgrid(np.arange(n_f), np.arange(m), indexing="ij")
    out = [[], [], [], []]
    for offset, w in stencil.items():
        w = np.broadcast_to(w, (n_f, m))
        cell = f_idx + offset
        if np.any((w != 0) & ((cell < -1) | (cell > n))):
            raise AssertionError("the scheme reaches more than one cell past a wall")
        cell = np.clip(cell, 0, n - 1)          # mirror ghosts: -1 -> 0, n -> n - 1
        keep = w != 0
        for lst, arr in zip(out, (f_idx, cell, line, w)):
            lst.append(arr[keep])
    return tuple(np.concatenate(a) if a else np.empty(0) for a in out)


class _LimitedCorrection:
    r"""The anti-diffusive part of a flux-limited scheme: gathers, a limiter, one scatter.

    On every interior face (axial and radial together), with U, UU upstream and D downstream
    of the face (by the sign of Q), a the distance from U's centre to the face and d+, d-
    the centre distances U-D and UU-U,

    .. math:: F - F_{upwind} = Q \frac{a}{d_+} \min\left(\psi(\hat r), \frac{d_+}{a}\right)
              (\phi_D - \phi_U), \quad
              \hat r = \frac{(\phi_U - \phi_{UU})/d_-}{(\phi_D - \phi_U)/d_+}

    which is exact for linear data on any spacing (second order across the cell-size jump
    at r_b), reduces to 1/2 psi(r) (phi_D - phi_U) on uniform lines, and keeps phi_f
    between phi_U and phi_D. The flux is divided into the two cells like any face flux
    (-F/V_m, +F/V_p, a precomputed sparse scatter), so it conserves the tracer exactly.
    Cells past a wall are the wall cell's mirror image.
    """

    def __init__(self, mesh: Mesh, Qx, Qr, limiter):
        self.limiter = limiter
        self.keep = (Qx.T != 0, Qr != 0)            # the faces kept, in the order of self.Q
        nr, nx = mesh.n_r, mesh.n_x
        parts = [_limited_faces(Qx.T, mesh.x_faces, lambda pos, line: mesh.index(line, pos)),
                 _limited_faces(Qr, mesh.r_faces, lambda pos, line: mesh.index(pos, line))]
        cat = lambda i: np.concatenate([p[i] for p in parts])  # noqa: E731
        self.Q, self.uu, self.u, self.d, self.g_a, self.g_r, m, p = (cat(i) for i in range(8))
        vol = mesh.volume_vector
        faces = np.arange(self.Q.size)
        self.scatter = sp.csr_matrix(
            (np.r_[-1.0 / vol[m], 1.0 / vol[p]], (np.r_[m, p], np.r_[faces, faces])),
            shape=(nr * nx, self.Q.size))

    def __call__(self, y):
        return self.scatter @ (self.Q * self.increments(y))

    def increments(self, y):
        """phi_f - phi_U of the limited reconstruction on every kept face, at state ``y``."""
        return limited_increment(y[self.uu], y[self.u], y[self.d], self.limiter,
                                 self.g_a, self.g_r)

    def on_faces(self, Qx, Qr):
        """Face arrays shaped like :func:`face_fluxes`' (e.g. their derivative in a
        parameter) taken on the kept faces, in the order of ``self.Q``."""
        return np.concatenate([Qx.T[self.keep[0]], Qr[self.keep[1]]])


def _limited_faces(Q, faces, flat):
    """Per interior face along lines: Q, flat indices of UU, U, D, a/d+, d+/d-, minus, plus.

    ``Q`` (n - 1, m) along m lines of n cells with face coordinates ``faces`` (n + 1);
    ``flat(position, line)`` gives the state index. Faces with Q = 0 are dropped.
    """
    n = faces.size - 1
    ext = mirror_extend(faces)
    c = 0.5 * (ext[1:] + ext[:-1])                  # centres, ghosts at 0 and n + 1
    i = np.arange(n - 1)                           # face i between cells i and i + 1
    f = faces[1:-1]
    pos = Q > 0
    # positive flow: UU = i-1, U = i, D = i+1; negative: UU = i+2, U = i+1, D = i
    a = np.where(pos, (f - c[i + 1])[:, None], (c[i + 2] - f)[:, None])
    d_plus = (c[i + 2] - c[i + 1])[:, None]
    d_minus = np.where(pos, (c[i + 1] - c[i])[:, None], (c[i + 3] - c[i + 2])[:, None])
    uu = np.where(pos, (i - 1)[:, None], (i + 2)[:, None])
    u = np.where(pos, i[:, None], (i + 1)[:, None])
    d = np.where(pos, (i + 1)[:, None], i[:, None])
    line = np.broadcast_to(np.arange(Q.shape[1]), Q.shape)
    keep = Q != 0
    to_flat = lambda k: flat(np.clip(np.broadcast_to(k, Q.shape), 0, n - 1), line)[keep]  # noqa: E731
    return (Q[keep], to_flat(uu), to_flat(u), to_flat(d),
            np.broadcast_to(a / d_plus, Q.shape)[keep],
            np.broadcast_to(d_plus / d_minus, Q.shape)[keep],
            to_flat(i[:, None]), to_flat(i[:, None] + 1))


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
