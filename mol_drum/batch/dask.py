"""dask workers set up for solves: their allocator and bookkeeping off the solve's CPU.

A dask worker runs a task in a thread while its event loop keeps running in the main thread
of the same process. scikit-sundae holds the GIL for the whole solve, so whatever the loop
does in between is paid by the solve: measured in a 16-point sweep on 2 LocalCluster
workers (validation/benchmark/dask_parity.py, results in validation/benchmark/README.md),
the loop's main thread used 0.4x the CPU of the solves themselves with dask's defaults,
most of it in two periodic callbacks:

- the statistical profiler (``distributed.worker.profile``: every 10 ms it takes the GIL
  and walks the stack of the running task; 1 s cycles aggregate it), which for a solve is
  a sample of the same few scikit-sundae frames;
- the event-loop health tick (``distributed.admin.tick.interval``, 20 ms), which wakes the
  loop, and so takes the GIL from the solve, 50 times a second.

Both cost per second of *wall* time, so the share grows with the machine's load (a solve
that waits for a core keeps paying them). mol_drum turns the profiler off and ticks once a
second (the warning about a blocked loop, after ``distributed.admin.tick.limit`` = 3 s,
still works). Heartbeats, the memory monitor and the scheduler connection stay as they are.

The largest cost is the allocator. dask's nanny starts every worker with
``MALLOC_TRIM_THRESHOLD_=65536`` (``distributed.nanny.pre-spawn-environ``, so that freed
memory goes back to the system). Setting any such variable also switches off glibc's
dynamic mmap threshold, so every array above 128 KiB is a fresh ``mmap`` whose pages are
faulted in again on every right-hand side and preconditioner call; and the heap's top is
given back after every free above 64 KiB, to be faulted in again on the next allocation.
Measured by validation/benchmark/malloc.py (one interpreter per case, quiet 2-core machine,
2026-12-24, CPU medians): the default solve 0.47 s without the variable, 1.09 s with it,
0.47 s with it and both thresholds at 32 MiB; the 1 mm grid 345 x (16 + 12) 0.21, 0.56 and
0.21 s (the mmap threshold alone gave 0.31 s in a first check). In the 16-point sweep the
solves cost 2.6x their CPU in a process pool.
:func:`~mol_drum.batch.malloc.tune_malloc` sets both thresholds to 32 MiB with ``mallopt``
(glibc only; elsewhere nothing is changed): up to 32 MiB of freed memory stays with each
worker instead of returning to the system at once.

BLAS threads are not a cause: the nanny also starts workers with
``OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS = 1``, and a sweep returns a
few numbers per point (the default summaries), so serialising results is not one either.

Where the settings are applied:

- :func:`local_cluster` (``open_executor(dask="local")``, the CLI's ``--dask local``) starts
  its workers with :data:`WORKER_CONFIG` and registers the plugin below;
- :func:`tune_workers` registers :class:`SolverWorkerPlugin` with a client, which applies
  them to every worker the scheduler has and will have, including workers started by hand
  (``dask worker ADDRESS``); ``open_executor(dask=ADDRESS)`` calls it. With a client of
  your own, call ``tune_workers(client)``; or start ``dask worker`` with the environment
  variables ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``,
  ``DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL=1s``, ``MALLOC_MMAP_THRESHOLD_=33554432`` and
  ``MALLOC_TRIM_THRESHOLD_=33554432`` (docs/performance.md).

This module needs the ``dask`` extra (``pip install "mol_drum[dask]"``).
"""

from __future__ import annotations

import dask
from distributed import Client, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin

from .malloc import tune_malloc

__all__ = ["WORKER_CONFIG", "SolverWorkerPlugin", "local_cluster", "tune_workers"]

#: dask configuration of a worker that runs mol_drum's solves (see the module docstring;
#: the allocator is set by :class:`SolverWorkerPlugin`, since a ``MALLOC_*_`` variable that
#: an earlier cluster left in ``os.environ`` would win over the nanny's configuration).
WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
}

#: The tick interval of :data:`WORKER_CONFIG` in seconds, as the plugin applies it.
TICK_S = 1.0


class SolverWorkerPlugin(WorkerPlugin):
    """Applies :data:`WORKER_CONFIG` to a running worker: stops its statistical profiler,
    slows its event-loop tick to :data:`TICK_S` and raises its allocator's thresholds
    (:func:`~mol_drum.batch.malloc.tune_malloc`). Idempotent; registered under one name,
    so registering it again replaces it."""

    name = "mol_drum-solver-worker"

    def setup(self, worker):
        tune_malloc()
        for key in ("profile", "profile-cycle"):
            pc = worker.periodic_callbacks.pop(key, None)
            if pc is not None:
                pc.stop()
        tick = worker.periodic_callbacks.get("tick")
        if tick is not None and tick.callback_time < 1e3 * TICK_S:
            tick.stop()
            tick.callback_time = 1e3 * TICK_S
            worker._tick_interval = TICK_S          # what the tick's own bookkeeping expects
            tick.start()


def tune_workers(client: Client) -> Client:
    """Register :class:`SolverWorkerPlugin` with ``client``'s cluster; returns ``client``."""
    client.register_plugin(SolverWorkerPlugin())
    return client


def local_cluster(n_workers: int, **options) -> LocalCluster:
    """A LocalCluster of ``n_workers`` single-threaded worker processes with
    :data:`WORKER_CONFIG` and :class:`SolverWorkerPlugin` (``options`` go to
    ``LocalCluster``)."""
    options = {"threads_per_worker": 1, "processes": True, "dashboard_address": None,
               **options}
    with dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(n_workers=n_workers, **options)
    try:
        with Client(cluster) as client:
            tune_workers(client)
    except BaseException:
        cluster.close()
        raise
    return cluster
