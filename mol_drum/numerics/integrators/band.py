"""The exact band Jacobian for CVODE's banded direct solver, in O(N * bandwidth) memory.

SUNDIALS' own difference-quotient band Jacobian is not exactly conservative: the Newton
matrix I - gamma J_dq does not keep sum(V phi), so the tracer drifts at the Newton tolerance
(1.3e-4 over the default 5 h run). The assembled A is conservative (``volumes @ A == 0``), so
with J = A every Newton update keeps the tracer to round-off, whatever the residual.

scikit-sundae 1.2 hands a user Jacobian a dense N x N array (``np.zeros((N, N))`` in
``AuxData.__cinit__`` of ``sksundae/_cy_cvode.pyx``) and copies only the band out of it
(``np2smat_band`` in ``_cy_common.pyx``). ``np.zeros`` of that size is ``calloc``, i.e. a fresh
anonymous mapping whose pages become resident only when written; the band of row i lies in
one or two 4 KiB pages of row i, so writing A once costs about one page per row. Two things
break that and are guarded here:

- transparent huge pages: numpy advises large arrays MADV_HUGEPAGE, and a 2 MiB page holds
  many rows, so one write per row made the whole array resident. The array is advised
  MADV_NOHUGEPAGE (only its own pages, no process-wide switch) before anything is written.
- the virtual N^2 * 8 bytes must be granted (address-space limit, overcommit policy).

Before the solver is built, a probe allocates an array of the same size the same way, writes
the band and measures the resident growth (``/proc/self/statm``, Linux only). If the size is
refused, or the growth is not O(N * bandwidth), or the platform cannot be measured, the run
uses the difference-quotient Jacobian and warns at the end with the drift it measured.
"""

from __future__ import annotations

import ctypes
import mmap
import sys
import warnings

import numpy as np

__all__ = ["BandJacobian", "dense_refusal", "resident_bytes", "PROBE_FREE_BYTES"]

#: Below this size (64 MiB, N <= 2896) the N x N array is harmless even if fully resident:
#: no probe, the exact Jacobian is used wherever numpy can allocate it.
PROBE_FREE_BYTES = 64 * 2**20

_PAGE = mmap.PAGESIZE


def resident_bytes() -> int | None:
    """Resident set size of this process (bytes), or None where it cannot be read."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * _PAGE
    except (OSError, IndexError, ValueError):
        return None


def dense_refusal(nbytes: int) -> str | None:
    """Why a lazily-zeroed allocation of ``nbytes`` cannot be relied on here, or None.

    Checks what is known without allocating: the platform (resident memory must be
    measurable), the address-space limit (RLIMIT_AS) and Linux's overcommit policy
    (heuristic mode refuses one mapping larger than RAM + swap; strict mode counts it all).
    """
    if not sys.platform.startswith("linux") or resident_bytes() is None:
        return f"resident memory cannot be measured on {sys.platform}"
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        with open("/proc/self/statm") as f:
            used = int(f.read().split()[0]) * _PAGE
        if used + nbytes > soft:
            return (f"the address-space limit (ulimit -v, {soft / 2**30:.1f} GiB) leaves "
                    f"{max(soft - used, 0) / 2**30:.1f} GiB")
    try:
        policy, meminfo = _overcommit_policy(), _meminfo()
    except (OSError, ValueError):
        return None
    if policy == 0 and nbytes > meminfo.get("MemTotal", 0) + meminfo.get("SwapTotal", 0):
        return ("Linux's overcommit heuristic refuses a mapping larger than RAM + swap "
                f"({(meminfo.get('MemTotal', 0) + meminfo.get('SwapTotal', 0)) / 2**30:.1f} GiB)")
    if policy == 2:
        free = meminfo.get("CommitLimit", 0) - meminfo.get("Committed_AS", 0)
        if nbytes > free:
            return f"strict overcommit (vm.overcommit_memory = 2) leaves {free / 2**30:.1f} GiB"
    return None


def _overcommit_policy() -> int:
    with open("/proc/sys/vm/overcommit_memory") as f:
        return int(f.read())


def _meminfo() -> dict:
    out = {}
    with open("/proc/meminfo") as f:
        for line in f:
            key, value = line.split(":", 1)
            out[key] = int(value.split()[0]) * 1024
    return out


def _no_huge_pages(array: np.ndarray) -> None:
    """madvise(MADV_NOHUGEPAGE) on the whole pages inside ``array`` (Linux; else no-op)."""
    advice = getattr(mmap, "MADV_NOHUGEPAGE", None)
    if advice is None or not sys.platform.startswith("linux"):
        return
    start = array.ctypes.data
    first = -(-start // _PAGE) * _PAGE
    last = (start + array.nbytes) // _PAGE * _PAGE
    if last <= first:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.madvise.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int)
    # EINVAL: a kernel without transparent huge pages, where there is nothing to avoid.
    libc.madvise(ctypes.c_void_p(first), ctypes.c_size_t(last - first), advice)


class BandJacobian:
    """Options and bookkeeping of ``linsolver="band"`` for one run of an operator.

    Parameters
    ----------
    op : Operator
        Its constant A is the Jacobian (exact for linear schemes, the conservative upwind
        part for a flux-limited one, as in the GMRES path).
    counts : dict
        The integrator's counters; ``"njev_user"`` counts calls of the user Jacobian.

    Attributes
    ----------
    exact : bool
        Whether the exact band Jacobian is used (else SUNDIALS' difference quotient).
    reason : str or None
        Why not, when ``exact`` is False.
    """

    #: Resident growth allowed over the pages the band touches (page-table and allocator
    #: slack); a huge-page or eager-zeroing allocation exceeds it by orders of magnitude.
    SLACK = 2.0
    SLACK_BYTES = 16 * 2**20

    def __init__(self, op, counts: dict):
        A = op.A.tocoo()
        self.n = op.n
        self.lband, self.uband = op.lband, op.uband
        self.rows, self.cols, self.vals = A.row, A.col, A.data
        self.volumes = op.volumes
        self.counts = counts
        self.resident_growth = None
        self._filled = False
        self._mass0 = self._drift = None
        nbytes = self.n * self.n * 8
        self.reason = None if nbytes <= PROBE_FREE_BYTES else (dense_refusal(nbytes)
                                                               or self._probe())
        self.exact = self.reason is None

    @property
    def expected_growth(self) -> int:
        """Bytes the band touches in a C-ordered N x N float64 array (whole 4 KiB pages)."""
        offsets = (self.rows.astype(np.int64) * self.n + self.cols) * 8
        return int(np.unique(offsets // _PAGE).size + 1) * _PAGE

    def _allowed_growth(self) -> float:
        return self.SLACK * self.expected_growth + self.SLACK_BYTES

    def _probe(self) -> str | None:
        """Allocate, advise and fill an array like scikit-sundae's; None if it stayed lazy."""
        before = resident_bytes()
        try:
            trial = np.zeros((self.n, self.n))
        except MemoryError:
            return f"numpy could not allocate the {self.n} x {self.n} array"
        try:
            self._write(trial)
            grown = resident_bytes() - before
        finally:
            del trial
        if grown > self._allowed_growth():
            return (f"writing the band made {grown / 2**20:.0f} MiB resident, not "
                    f"~{self.expected_growth / 2**20:.0f} MiB")
        return None

    def _write(self, JJ):
        _no_huge_pages(JJ)
        JJ[self.rows, self.cols] = self.vals

    def jacfn(self, t, y, yp, JJ):
        """scikit-sundae's band jacfn: A, written once (the array is kept between calls)."""
        self.counts["njev_user"] = self.counts.get("njev_user", 0) + 1
        if not self._filled:
            before = resident_bytes()
            self._write(JJ)
            self._filled = True
            if before is None:
                return
            self.resident_growth = resident_bytes() - before
            if self.resident_growth > self._allowed_growth():
                warnings.warn("the exact band Jacobian made "
                              f"{self.resident_growth / 2**20:.0f} MiB "
                              f"resident, not ~{self.expected_growth / 2**20:.0f} MiB as its probe "
                              "did", RuntimeWarning, stacklevel=2)

    def options(self) -> dict:
        """Keyword options of ``sksundae.cvode.CVODE`` for the band solver."""
        opts = {"lband": self.lband, "uband": self.uband}
        if self.exact:
            opts["jacfn"] = self.jacfn
        return opts

    def watch(self, record):
        """``record`` that also follows the tracer when the difference quotient is used."""
        if self.exact:
            return record

        def watched(t, y):
            mass = float(np.einsum("i,i->", self.volumes, y))   # no threaded BLAS
            if self._mass0 is None:
                self._mass0, self._drift = mass, 0.0
            elif self._mass0 != 0:
                self._drift = max(self._drift, abs(mass - self._mass0) / abs(self._mass0))
            record(t, y)

        return watched

    def finish(self) -> dict:
        """Work counters of the run; warns with the measured drift after a fall-back."""
        stats = {"band_jacobian": "exact" if self.exact else "difference quotient"}
        if self.exact:
            stats["band_resident_growth_MiB"] = (None if self.resident_growth is None
                                                 else self.resident_growth / 2**20)
        else:
            warnings.warn(
                f"cvode-band used SUNDIALS' difference-quotient band Jacobian, which does not "
                f"conserve the tracer (drift {self._drift:.2e} of the total in this run), "
                f"because the exact band Jacobian needs a {self.n} x {self.n} array "
                f"({self.n**2 * 8 / 2**30:.2f} GiB virtual) and {self.reason}; "
                "use integrator='cvode' for an exactly conservative run", UserWarning,
                stacklevel=4)
            stats["band_fallback"] = self.reason
        return stats
