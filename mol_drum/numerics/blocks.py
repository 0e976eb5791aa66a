"""Block systems of many operators integrated in one run: sensitivities and batched scenes.

A :class:`BlockOperator` stacks B vectors of n cells each, Y = (y_0, ..., y_{B-1}), and
behaves as an :class:`~mol_drum.numerics.operator.Operator` of B n unknowns for the
integrators: ``rhs``, ``matvec`` (the block matrix: diagonal blocks A_b plus the coupling
blocks), ``A``, ``volumes`` and the radial-line preconditioner of every diagonal block
(:meth:`radial_diagonals`). Two uses (:mod:`mol_drum.run.blocks`):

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
from .integrators.preconditioners import radial_diagonals
from .operator import Operator, _bandwidth, _csr32, _csr_matvec
from .sensitivity import ParameterDerivative, directional_correction

__all__ = ["BlockOperator", "sensitivity_system", "batch_system", "initial_blocks"]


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
        for (i, j), M in (coupling or {}).items():
            grid[i][j] = M
        self.A = _csr32(sp.bmat(grid, format="csr"))
        self.blocks = list(blocks)
        self.n_blocks = B
        self.block_n = n
        self.nonlinear = nonlinear
        self.volumes = np.concatenate([b.volumes for b in blocks])
        self.lband, self.uband = _bandwidth(self.A)
        self.mesh = blocks[0].mesh
        self.scheme = blocks[0].scheme
        self.Qr = np.concatenate([b.Qr.ravel() for b in blocks])
        self.Gr = np.concatenate([np.ravel(b.Gr) for b in blocks])
        #: the integrators may return all samples at once up to this size (bytes): that of
        #: one solve per block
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
        """``out = A @ v`` in place (see :meth:`Operator.matvec`)."""
        Operator.matvec(self, v, out)

    def rhs(self, y: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out`` with dY/dt at ``y`` (in place)."""
        A = self.A
        if _csr_matvec is None:
            out[:] = A @ y
        else:
            out.fill(0.0)
            _csr_matvec(A.shape[0], A.shape[1], A.indptr, A.indices, A.data, y, out)
        if self.nonlinear is not None:
            shape = (self.n_blocks, self.block_n)
            self.nonlinear(y.reshape(shape), out.reshape(shape))

    def radial_diagonals(self):
        """(lower, diag, upper) of the block-diagonal radial-line preconditioner matrix: each
        block's :func:`~.integrators.preconditioners.radial_diagonals`, uncoupled."""
        lows, diags, ups = [], [], []
        for b in self.blocks:
            lower, diag, upper = radial_diagonals(b)
            lows.append(np.r_[0.0, lower])
            diags.append(diag)
            ups.append(np.r_[upper, 0.0])
        return np.concatenate(lows)[1:], np.concatenate(diags), np.concatenate(ups)[:-1]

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
    corr = op.correction
    limited = [(i + 1, d.dcorrection) for i, d in enumerate(derivatives)
               if d.dcorrection is not None]
    if corr is not None or limited:
        def nonlinear(Y, out):
            y = Y[0]
            if corr is not None:
                out[0] += corr(y)
                for i in range(1, Y.shape[0]):
                    out[i] += directional_correction(corr, y, Y[i])
            for i, dc in limited:
                out[i] += dc(y)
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
