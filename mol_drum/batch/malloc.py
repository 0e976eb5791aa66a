"""glibc's allocator thresholds for processes that run many solves.

Any ``MALLOC_*_`` variable (dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in every
worker) switches off glibc's dynamic mmap threshold: every array above 128 KiB is then a
fresh ``mmap`` whose pages are faulted in on every right-hand side and preconditioner call,
and the heap's top is given back after every large free. Even without such a variable a run
of small solves pays for it. :func:`tune_malloc` sets both thresholds to
:data:`MALLOC_THRESHOLD` with ``mallopt``. Measured by validation/benchmark/malloc.py (one
interpreter per case, CPU medians of 3 rounds x 7 solves, quiet machine, 2026-12-24):

==========================  =========  =========  ===========================
solve                       untouched  tuned      with dask's variable / tuned
==========================  =========  =========  ===========================
fit-grade, 172 x (6 + 4)    18.2 ms    15.0 ms    19.2 ms / 15.3 ms
1 mm grid, 345 x (16 + 12)  212 ms     212 ms     562 ms / 212 ms
default, 600 x (28 + 21)    469 ms     469 ms     1092 ms / 465 ms
==========================  =========  =========  ===========================

mol_drum calls it only in processes it owns: the command line (``python -m mol_drum``),
the worker processes of :func:`mol_drum.batch.open_executor` and the dask workers it tunes
(:mod:`mol_drum.batch.dask`). A library call never changes the allocator of your process;
call ``mol_drum.batch.tune_malloc()`` yourself to do so.
"""

from __future__ import annotations

import ctypes
import ctypes.util

__all__ = ["MALLOC_THRESHOLD", "tune_malloc"]

#: Bytes: arrays below this come from the heap, not from a fresh mmap, and up to this much
#: freed memory stays at the heap's top (glibc's upper limit of its dynamic mmap threshold
#: on 64-bit systems, 32 MiB).
MALLOC_THRESHOLD = 32 * 1024 * 1024

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3          # glibc's mallopt parameters (malloc.h)


def tune_malloc(nbytes: int = MALLOC_THRESHOLD) -> bool:
    """Set glibc's mmap and trim thresholds of this process to ``nbytes``; True if set.

    False, and nothing changed, where the C library has no ``mallopt`` (not glibc) or
    refuses the value.
    """
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return all(mallopt(p, int(nbytes)) == 1 for p in (_M_MMAP_THRESHOLD, _M_TRIM_THRESHOLD))
