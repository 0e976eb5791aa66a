"""The radial-line preconditioner of CVODE's GMRES, built from the operator's radial faces.

P = I - gamma A_r, with A_r the radial-face part of the operator: every radial face f
between cells m = (j, k) and p = (j + 1, k) carries F_f = w_m phi_m + w_p phi_p (advection
by the scheme's two-point weights, plus diffusion -G_f (phi_p - phi_m)), which adds
-w/V_m to row m and +w/V_p to row p. In the r-fastest order A_r is tridiagonal, one block
per radial line, which is where the stiffness of the thin surface layer lives; it conserves
(volumes @ A_r == 0), so the preconditioned Newton update does too, and it is factorised
exactly (LAPACK gttrf) whenever gamma changes. For a scheme whose stencil reaches two cells
(kappa) the block uses upwind advection instead, so that it stays tridiagonal and
conservative; a flux-limited scheme's weights are already its upwind part.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack as lapack
import scipy.sparse as sp
import sksundae

from ..schemes import SCHEMES, get_scheme

__all__ = ["radial_diagonals", "radial_matrix", "worth_preconditioning",
           "radial_preconditioner", "block_preconditioner"]


def radial_diagonals(op) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, diag, upper) of A_r (1/h) in state order: shapes (n - 1,), (n,), (n - 1,).

    Entries that would couple the last cell of one radial line to the first of the next are
    zero.
    """
    mesh = op.mesh
    adv = get_scheme(op.scheme)
    if adv.reach > 1:
        adv = SCHEMES["upwind"]
    Q, G = op.Qr, op.Gr                              # (n_r - 1, n_x), face f: cells f, f + 1
    w = adv.weights(Q, mesh.r_faces, mesh.n_inner - 1) if np.any(Q) else {}
    w_m = w.get(0, 0.0) + G                          # F_f = w_m phi_m + w_p phi_p
    w_p = w.get(1, 0.0) - G
    V = mesh.volumes                                 # (n_r, n_x)
    diag = np.zeros_like(V)
    lower = np.zeros_like(V)                         # lower[j]: row j, column j - 1
    upper = np.zeros_like(V)                         # upper[j]: row j, column j + 1
    diag[:-1] -= w_m / V[:-1]
    upper[:-1] -= w_p / V[:-1]
    diag[1:] += w_p / V[1:]
    lower[1:] += w_m / V[1:]
    flat = mesh.flatten
    return flat(lower)[1:], flat(diag), flat(upper)[:-1]


def radial_matrix(op) -> sp.csr_matrix:
    """A_r as a sparse matrix (n, n), 1/h: for inspection and tests."""
    lower, diag, upper = radial_diagonals(op)
    R = sp.diags([lower, diag, upper], [-1, 0, 1], format="csr")
    R.eliminate_zeros()
    return R


def worth_preconditioning(op) -> bool:
    """Whether the radial block holds any diffusion: without it A_r is advection only, not
    stiff, and its factorisations cost more than they save."""
    return bool(np.any(op.Gr))


def radial_preconditioner(op, counts: dict):
    """The left preconditioner P = I - gamma A_r for ``sksundae.cvode.CVODE``.

    ``counts["npsetup"]`` and ``counts["npsolve"]`` count the factorisations and solves.
    A block system (:class:`~mol_drum.numerics.blocks.BlockOperator`) gets the same
    preconditioner per block (:func:`block_preconditioner`).
    """
    if hasattr(op, "blocks"):
        return block_preconditioner(op, counts)
    lower, diag, upper = radial_diagonals(op)
    state = {"gamma": None, "lu": None}

    def setupfn(t, y, yp, jok, jnew, gamma):
        jnew[0] = 1
        if gamma != state["gamma"]:
            counts["npsetup"] += 1
            dl, d, du, du2, ipiv, info = lapack.dgttrf(-gamma * lower, 1.0 - gamma * diag,
                                                       -gamma * upper)
            if info != 0:
                raise np.linalg.LinAlgError(f"radial preconditioner singular (info={info})")
            state["gamma"], state["lu"] = gamma, (dl, d, du, du2, ipiv)

    def solvefn(t, y, yp, rvec, zvec, gamma, delta, lr):
        counts["npsolve"] += 1
        if gamma != state["gamma"]:
            setupfn(t, y, yp, 0, [0], gamma)
        zvec[:] = rvec              # solved in place where f2py can: no new array per call
        z, info = lapack.dgttrs(*state["lu"], zvec, overwrite_b=True)
        if z is not zvec:
            zvec[:] = z

    return sksundae.cvode.CVODEPrecond(setupfn, solvefn, side="left")


def block_preconditioner(op, counts: dict):
    """P = I - gamma A_r of every block of a block system, by the inverses of its radial
    lines (``n_r`` x ``n_r`` each: the tridiagonal A_r couples no two lines).

    The lines' inverses are computed when gamma changes; a solve is one batched matrix
    product, with the blocks as its columns when they are one operator (a sensitivity
    system). 12 blocks of 172 x 10 cells: 60 us a solve, against 560 us for LAPACK's
    tridiagonal solve of all 20,640 unknowns (this machine, 2026-12-24).
    """
    n_r = op.mesh.n_r
    B, n = op.n_blocks, op.block_n
    shared = getattr(op, "identical_blocks", 1) > 1
    parts = [radial_diagonals(b) for b in (op.blocks[:1] if shared else op.blocks)]
    lines = n // n_r
    idx = np.arange(n_r)

    def dense(gamma):
        P = np.zeros((len(parts) * lines, n_r, n_r))
        for i, (lower, diag, upper) in enumerate(parts):
            Pi = P[i * lines:(i + 1) * lines]
            Pi[:, idx, idx] = 1.0 - gamma * diag.reshape(lines, n_r)
            Pi[:, idx[1:], idx[:-1]] = -gamma * np.r_[0.0, lower].reshape(lines, n_r)[:, 1:]
            Pi[:, idx[:-1], idx[1:]] = -gamma * np.r_[upper, 0.0].reshape(lines, n_r)[:, :-1]
        return np.linalg.inv(P)

    state = {"gamma": None, "inv": None}

    def setupfn(t, y, yp, jok, jnew, gamma):
        jnew[0] = 1
        if gamma != state["gamma"]:
            counts["npsetup"] += 1
            state["gamma"], state["inv"] = gamma, dense(gamma)

    def solvefn(t, y, yp, rvec, zvec, gamma, delta, lr):
        counts["npsolve"] += 1
        if gamma != state["gamma"]:
            setupfn(t, y, yp, 0, [0], gamma)
        inv = state["inv"]
        if shared:          # (lines, n_r, n_r) @ (lines, n_r, B)
            z = inv @ rvec.reshape(B, lines, n_r).transpose(1, 2, 0)
            zvec.reshape(B, lines, n_r)[:] = z.transpose(2, 0, 1)
        else:               # (B lines, n_r, n_r) @ (B lines, n_r, 1)
            z = inv @ rvec.reshape(B * lines, n_r, 1)
            zvec[:] = z.ravel()

    return sksundae.cvode.CVODEPrecond(setupfn, solvefn, side="left")
