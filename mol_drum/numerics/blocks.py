"""Block systems of many operators integrated in one run: sensitivities and batched scenes.

A :class:`BlockOperator` stacks B vectors of n cells each, Y = (y_0, ..., y_{B-1}), and
behaves as an :class:`~mol_drum.numerics.operator.Operator` of B n unknowns for the
integrators: ``rhs`` (diagonal blocks A_b, the coupling blocks, the nonlinear part),
``matvec`` (the block-diagonal Newton matrix), ``A`` (the whole block matrix, for the
direct solvers), ``volumes``, and the blocks themselves, from which
:func:`~mol_drum.numerics.integrators.preconditioners.block_preconditioner` builds the
radial-line preconditioner of every block. Two uses (:mod:`mol_drum.run.blocks`):

- **forward sensitivities**: every diagonal block is the scene's A, the coupling blocks
  p_bar dA/dp sit in the first block column (d s_p/dt = A s_p + dA/dp phi), and for a
  limited scheme the nonlinear part adds c(phi) to the state and dc/dphi s_p + dc/dp to
  each sensitivity (:mod:`.sensitivity`);
- **batched solves**: one operator per scene on the diagonal, no coupling.

CVODE controls the error of the whole block vector, so every block is integrated to the
tolerances of one solve (CVODES' ``errconS = True``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp

from .integrators.cvode import BLOCK_BYTES
from .operator import Operator, _bandwidth, _csr32, _csr_matvec

try:        # scipy's kernel of A @ (n, k) dense, as operator's csr_matvec
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
except ImportError:     # pragma: no cover
    _csr_matvecs = None
from .schemes import get_scheme, limited_increment, limited_linearisation
from .sensitivity import ParameterDerivative

__all__ = ["BlockOperator", "LimitedSensitivity", "sensitivity_system", "batch_system",
           "initial_blocks"]


class BlockOperator:
    """B blocks of n unknowns as one operator (see the module docstring).

    Parameters
    ----------
    blocks : list of Operator
        The diagonal blocks, all with the same number of cells n.
    coupling : dict, optional
        ``{(row block, column block): csr (n, n)}``, off-diagonal blocks of the linear part.
    nonlinear : callable, optional
        ``nonlinear(Y, out)`` with ``Y`` and ``out`` of shape (B, n): adds the nonlinear
        part of dY/dt to ``out``. None: the system is linear, dY/dt = A Y.
    """

    def __init__(self, blocks: list, coupling: dict | None = None,
                 nonlinear: Callable | None = None):
        n = blocks[0].n
        if any(b.n != n for b in blocks):
            raise ValueError("the blocks of a block system must have the same number of cells")
        B = len(blocks)
        grid = [[blocks[i].A if i == j else None for j in range(B)] for i in range(B)]
        self.diagonal = _csr32(sp.bmat(grid, format="csr"))
        for (i, j), M in (coupling or {}).items():
            grid[i][j] = M
        self.A = _csr32(sp.bmat(grid, format="csr"))
        self.blocks = list(blocks)
        self.n_blocks = B
        self.block_n = n
        #: every diagonal block is the same operator (a sensitivity system): products and
        #: preconditioner solves then treat the blocks as columns of one (n, B) matrix
        self.identical_blocks = B if all(b is blocks[0] for b in blocks) else 1
        # the coupling of the first block column, stacked: rows n.. of dY/dt get C @ y_0
        cols = [(i, M) for (i, j), M in (coupling or {}).items() if j == 0 and i > 0]
        if any(j != 0 for (_, j) in (coupling or {})):
            raise ValueError("a block system couples only to the first block")
        self._column = None
        if cols:
            stacked = [None] * (B - 1)
            for i, M in cols:
                stacked[i - 1] = M
            zero = sp.csr_matrix((n, n))
            self._column = _csr32(sp.vstack([zero if M is None else M for M in stacked]))
        self.nonlinear = nonlinear
        self.volumes = np.concatenate([b.volumes for b in blocks])
        self.lband, self.uband = _bandwidth(self.A)
        self.mesh = blocks[0].mesh
        self.scheme = blocks[0].scheme
        self.Qr = np.concatenate([b.Qr.ravel() for b in blocks])
        self.Gr = np.concatenate([np.ravel(b.Gr) for b in blocks])
        #: the integrators return all samples of a run at once only up to one solve's
        #: size (cvode.BLOCK_BYTES): a larger block of samples cost more in copies than the
        #: Python calls it saves (16 blocks of 860 cells: 0.43 s in one call, 0.25 s sample
        #: by sample)
        self.block_bytes = BLOCK_BYTES

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def is_linear(self) -> bool:
        """True when dY/dt = A Y exactly."""
        return self.nonlinear is None

    @property
    def correction(self):
        return self.nonlinear

    def matvec(self, v: np.ndarray, out: np.ndarray) -> None:
        """``out`` = the block-diagonal part of the Jacobian times ``v`` (in place): the
        Newton matrix of CVODES' simultaneous corrector, which leaves the coupling dA/dp
        phi out (the rhs keeps it: :meth:`rhs`). Identical blocks are one sparse product
        with B columns (3x cheaper than the block matrix's product on 12 blocks)."""
        B, n = self.n_blocks, self.block_n
        out.fill(0.0)
        if self.identical_blocks > 1 and _csr_matvecs is not None:
            A = self.blocks[0].A
            cols = np.ascontiguousarray(v.reshape(B, n).T)
            prod = np.zeros((n, B))
            _csr_matvecs(n, n, B, A.indptr, A.indices, A.data, cols.ravel(), prod.ravel())
            out.reshape(B, n)[:] = prod.T
            return
        D = self.diagonal
        if _csr_matvec is None:
            out[:] = D @ v
        else:
            _csr_matvec(D.shape[0], D.shape[1], D.indptr, D.indices, D.data, v, out)

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out`` with dY/dt at ``y`` (in place): the diagonal blocks, the coupling
        of the first block, the nonlinear part."""
        self.matvec(y, out)
        C = self._column
        if C is not None:
            n = self.block_n
            if _csr_matvec is None:
                out[n:] += C @ y[:n]
            else:       # csr_matvec adds to its output
                _csr_matvec(C.shape[0], C.shape[1], C.indptr, C.indices, C.data, y[:n],
                            out[n:])
        if self.nonlinear is not None:
            shape = (self.n_blocks, self.block_n)
            self.nonlinear(y.reshape(shape), out.reshape(shape))

    def split(self, Y: np.ndarray) -> list:
        """The block views of a state (or of rows of states, last axis B n)."""
        n = self.block_n
        return [Y[..., b * n:(b + 1) * n] for b in range(self.n_blocks)]


def sensitivity_system(op: Operator, derivatives: list) -> BlockOperator:
    """The state and its sensitivities (p_bar s_p) as one :class:`BlockOperator`.

    Parameters
    ----------
    op : Operator
        The scene's operator.
    derivatives : list of ParameterDerivative
    """
    coupling = {(i + 1, 0): d.dA for i, d in enumerate(derivatives)}
    nonlinear = None
    if op.correction is not None:
        nonlinear = LimitedSensitivity(op.correction, get_scheme(op.scheme), derivatives)
    elif any(d.dcorrection is not None for d in derivatives):
        # a limited scheme without a moving face: only the faces of dQ/dp != 0 at Q = 0
        limited = [(i + 1, d.dcorrection) for i, d in enumerate(derivatives)
                   if d.dcorrection is not None]

        def nonlinear(Y, out):
            for i, dc in limited:
                out[i] += dc(Y[0])
    return BlockOperator([op] * (len(derivatives) + 1), coupling, nonlinear)


def batch_system(ops: list) -> BlockOperator:
    """Independent operators (one per scene, the same number of cells) as one
    :class:`BlockOperator`."""
    limited = [(i, o.correction) for i, o in enumerate(ops) if o.correction is not None]
    nonlinear = None
    if limited:
        def nonlinear(Y, out):
            for i, c in limited:
                out[i] += c(Y[i])
    return BlockOperator(list(ops), None, nonlinear)


def initial_blocks(y0: np.ndarray, derivatives: list[ParameterDerivative]) -> np.ndarray:
    """The initial block vector (phi0, p_bar dphi0/dp, ...)."""
    return np.concatenate([y0, *(d.ds0 for d in derivatives)])


class LimitedSensitivity:
    """The limited part of a sensitivity system's right-hand side, every block at once.

    ``self(Y, out)`` adds, for Y = (phi, p_bar s_1, ...) of shape (B, n): c(phi) to the
    state's row and dc/dphi(phi) s_i + p_bar dc/dp_i to each sensitivity's, from one
    evaluation of the limiter and its slope at phi (:func:`~.schemes.limited_linearisation`)
    and one sparse product for all blocks. The central difference of the correction along
    every s_i it replaces (:func:`~.sensitivity.directional_correction`, two corrections
    per sensitivity and one more per dc/dp) agrees with it to 1e-9 and cost 33 corrections
    per right-hand side with 11 sensitivities.

    Parameters
    ----------
    correction : _LimitedCorrection
        The operator's correction (``op.correction``).
    scheme : AdvectionScheme
        Its limited scheme (``limiter_slope`` is used).
    derivatives : list of ParameterDerivative
        In block order (block i + 1 is ``derivatives[i]``).
    """

    def __init__(self, correction, scheme, derivatives):
        self.correction = correction
        self.slope = scheme.limiter_slope
        F = correction.Q.size
        # dc/dphi s = scatter (Q (k_U (s_U - s_UU) + k_D (s_D - s_U))): a fixed pattern of
        # three columns (UU, U, D) per face whose values change with phi
        self._cols = np.column_stack([correction.uu, correction.u, correction.d]).ravel()
        self._cols = self._cols.astype(np.int32)
        self._ptr = np.arange(0, 3 * F + 1, 3, dtype=np.int32)
        self.flux_rows = np.array([i for i, d in enumerate(derivatives)
                                   if d.dflux is not None], dtype=int)
        self.dflux = (np.array([derivatives[i].dflux for i in self.flux_rows])
                      if self.flux_rows.size else None)
        self.others = [(i + 1, d.dcorrection) for i, d in enumerate(derivatives)
                       if d.dcorrection is not None]

    def __call__(self, Y: np.ndarray, out: np.ndarray) -> None:
        c = self.correction
        y = Y[0]
        inc, k_up, k_down, flat = limited_linearisation(y[c.uu], y[c.u], y[c.d], c.limiter,
                                                        self.slope, c.g_a, c.g_r)
        k_up *= c.Q
        k_down *= c.Q
        data = np.column_stack([-k_up, k_up - k_down, k_down]).ravel()
        F, (B, n) = c.Q.size, Y.shape
        cols = np.ascontiguousarray(Y[1:].T)               # (n, B - 1)
        faces = np.zeros((F, B - 1))
        _matvecs(F, n, self._ptr, self._cols, data, cols, faces)
        if np.any(flat):        # phi flat there: the derivative is the increment of s
            S = Y[1:]
            f = np.flatnonzero(flat)
            faces[f] += (c.Q[f] * limited_increment(S[:, c.uu[f]], S[:, c.u[f]], S[:, c.d[f]],
                                                    c.limiter, c.g_a[f], c.g_r[f])).T
        if self.dflux is not None:
            faces[:, self.flux_rows] += self.dflux.T * inc[:, None]
        cells = np.zeros((n, B - 1))
        S = c.scatter
        _matvecs(n, F, S.indptr, S.indices, S.data, faces, cells)
        out[0] += S @ (c.Q * inc)
        out[1:] += cells.T
        for i, dc in self.others:
            out[i] += dc(y)


def _matvecs(rows, cols, indptr, indices, data, X, out):
    """``out`` += the CSR matrix (rows, cols) times the C-ordered (cols, k) ``X``."""
    if _csr_matvecs is None:
        out += sp.csr_matrix((data, indices, indptr), shape=(rows, cols)) @ X
    else:
        _csr_matvecs(rows, cols, X.shape[1], indptr, indices, data, X.ravel(), out.ravel())
