"""Many independent solves on an existing engine: the one machinery of sweeps and fits.

mol_drum does not schedule work itself. It hands picklable tasks to any
:class:`concurrent.futures.Executor`:

* ``None`` -- serial, in this process (the reference: bit-identical to every engine);
* ``concurrent.futures.ProcessPoolExecutor(n)`` -- the cores of one machine. Use processes,
  not threads: scikit-sundae holds the GIL during a solve, so threads give no speed-up;
* ``dask.distributed.Client(...).get_executor(pure=False)`` -- many machines
  (docs/sweeps.md); an MPI pool (``mpi4py.futures.MPIPoolExecutor``) works the same way.
  (With dask's default ``pure=True`` a task equal to one whose result the cluster still
  holds is not run again: the answer is the same, but its recorded wall time is stale.)

:func:`map_ordered` is the whole contract: results come back in the order of the items; a
task that raises is recorded as a :class:`Failure` (exception type and message) and the other
tasks go on; a lost worker is retried. dask retries a task whose worker died by itself
(``distributed.scheduler.allowed-failures``, 3 by default, then ``KilledWorker``, recorded as
a Failure). A ``ProcessPoolExecutor`` whose worker dies is broken for good
(``BrokenProcessPool`` on every pending task): :func:`map_ordered` then starts a fresh pool of
the same size, resubmits the items that had no answer, ``retry_lost`` times (default once),
and shuts that pool down at the end; the caller's broken pool is left to the caller.

A fit's Jacobian is a batch like any other: ``map_values(fn, columns, executor)`` returns the
values in order and raises :class:`BatchError` on the first failed column, and
``lambda f, xs: map_values(f, xs, executor)`` is a ``workers=`` map for
``scipy.optimize.least_squares``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import traceback
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from .._checks import require_number
from ..run.progress import TextProgress, as_progress
from .malloc import tune_malloc

__all__ = ["Failure", "Outcome", "BatchError", "map_ordered", "map_values", "open_executor",
           "PointProgress", "DASK_EXTRA"]

#: What to install for ``--dask`` / :func:`open_executor` with a dask address.
DASK_EXTRA = 'pip install "mol_drum[dask]"'


@dataclass(frozen=True)
class Failure:
    """Why one task gave no value: the exception's type name, its message and where."""

    type: str
    message: str
    traceback: str = ""

    def __str__(self):
        return f"{self.type}: {self.message}"


@dataclass(frozen=True)
class Outcome:
    """One task's answer: ``value`` when ``error`` is None, else the :class:`Failure`."""

    index: int
    value: Any = None
    error: Failure | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


class BatchError(RuntimeError):
    """A task of :func:`map_values` failed; ``index`` and ``failure`` say which and why."""

    def __init__(self, index: int, failure: Failure):
        super().__init__(f"task {index} failed: {failure}")
        self.index = index
        self.failure = failure


def _failure(exc: BaseException) -> Failure:
    return Failure(type(exc).__name__, str(exc),
                   "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))


def _guarded(fn, item):
    """Run on the worker: an exception becomes a returned Failure, not a failed future."""
    try:
        return True, fn(item)
    except Exception as exc:  # noqa: BLE001 -- every failure is a record, by design
        return False, _failure(exc)


def map_ordered(fn: Callable, items: Iterable, executor: cf.Executor | None = None, *,
                progress=None, on_result: Callable | None = None,
                retry_lost: int = 1) -> list[Outcome]:
    """``fn(item)`` for every item, on ``executor``, in the items' order.

    Parameters
    ----------
    fn : callable
        Picklable (a module-level function or an instance of a module-level class) when an
        executor is given; it runs on the workers.
    items : iterable
        Picklable arguments, one task each.
    executor : concurrent.futures.Executor, optional
        ``None`` runs serially here. The executor is not shut down.
    progress : Progress, optional
        A :class:`~mol_drum.run.progress.Progress` (e.g. :class:`PointProgress`), updated in
        this process as answers arrive with ``(done, total, unit="points", failed=...)``
        and closed at the end.
    on_result : callable ``(index, Outcome)``, optional
        Called here for each answer as it arrives (in completion order): a sweep stores
        finished points with it.
    retry_lost : int
        How many times items lost with a broken process pool are resubmitted to a fresh
        pool (default 1); dask retries lost workers itself.

    Returns
    -------
    list of Outcome
        ``outcomes[i]`` answers ``items[i]``; failures carry the exception's type and message
        and never abort the others.
    """
    items = list(items)
    progress = as_progress(progress, unit="points")
    outcomes: list[Outcome | None] = [None] * len(items)
    count = {"done": 0, "failed": 0}

    def record(i, ok, value):
        outcome = Outcome(i, value) if ok else Outcome(i, error=value)
        count["done"] += 1
        count["failed"] += not ok
        outcomes[i] = outcome
        if on_result is not None:
            on_result(i, outcome)
        progress.update(count["done"], len(items), failed=count["failed"])

    try:
        if executor is None:
            for i, item in enumerate(items):
                record(i, *_guarded(fn, item))
        else:
            _run_on(executor, fn, items, record, outcomes, retry_lost)
    finally:
        progress.close()
    return outcomes


def _run_on(executor, fn, items, record, outcomes, retry_lost):
    pending = list(range(len(items)))
    owned = None
    try:
        for attempt in range(retry_lost + 1):
            lost = _submit_all(executor, fn, items, pending, record)
            if not lost:
                return
            if attempt == retry_lost or not isinstance(executor, cf.ProcessPoolExecutor):
                for i, exc in lost:
                    record(i, False, _failure(exc))
                return
            pending = [i for i, _ in lost]
            if owned is not None:
                owned.shutdown(wait=False, cancel_futures=True)
            # the pool is broken for good: a fresh one of the same size takes the lost items
            owned = executor = cf.ProcessPoolExecutor(
                max_workers=getattr(executor, "_max_workers", None),
                mp_context=getattr(executor, "_mp_context", None),
                initializer=getattr(executor, "_initializer", None),
                initargs=getattr(executor, "_initargs", ()))
    finally:
        if owned is not None:
            owned.shutdown(wait=True)


def _submit_all(executor, fn, items, indices, record) -> list:
    """Submit ``indices``; record answers; return [(index, exc)] of tasks lost with a pool."""
    futures = {}
    lost = []
    for i in indices:
        try:
            futures[executor.submit(_guarded, fn, items[i])] = i
        except BrokenProcessPool as exc:
            lost.append((i, exc))
    seen = set()
    try:
        for future in cf.as_completed(futures):
            seen.add(future)
            i = futures[future]
            try:
                ok, value = future.result()
            except BrokenProcessPool as exc:
                lost.append((i, exc))
                continue
            except Exception as exc:  # noqa: BLE001 -- e.g. dask's KilledWorker, pickling
                ok, value = False, _failure(exc)
            record(i, ok, value)
    except BaseException:
        # interrupted (Ctrl-C, SIGTERM): keep the answers that have already arrived
        for future, i in futures.items():
            if future not in seen and future.done() and not future.cancelled() \
                    and future.exception() is None:
                record(i, *future.result())
        raise
    return sorted(lost)


def map_values(fn: Callable, items: Iterable, executor: cf.Executor | None = None,
               **options) -> list:
    """The values of :func:`map_ordered`, in order; :class:`BatchError` if a task failed.

    For callers that need every value, such as a fit's Jacobian columns.
    """
    outcomes = map_ordered(fn, items, executor, **options)
    for o in outcomes:
        if not o.ok:
            raise BatchError(o.index, o.error)
    return [o.value for o in outcomes]


@contextlib.contextmanager
def open_executor(workers: int | None = None, dask: str | None = None):
    """An executor for the command line, shut down on exit.

    Parameters
    ----------
    workers : int, optional
        Processes of a local ``ProcessPoolExecutor`` (``None`` or 1 with no ``dask``: serial,
        yields None); with ``dask="local"`` the number of LocalCluster workers (default the
        machine's cores).
    dask : str, optional
        ``"local"`` starts a dask ``LocalCluster`` on this machine (one thread per worker
        process); any other string is the address of a running scheduler
        (``tcp://host:8786``), whose workers you started (docs/sweeps.md). Needs the
        ``dask`` extra; without it, a ``ValueError`` says what to install.
    """
    if workers is not None:
        require_number("workers", workers, 1, integer=True)
    if dask is None:
        if workers is None or workers == 1:
            yield None
            return
        # the workers are mol_drum's own processes: their allocator tuned for many solves
        pool = cf.ProcessPoolExecutor(max_workers=workers, initializer=tune_malloc)
        try:
            yield pool
        except BaseException:
            _stop(pool)         # interrupted: do not wait for the running tasks
            raise
        pool.shutdown(wait=True)
        return
    try:
        from distributed import Client

        from .dask import local_cluster, tune_workers
    except ImportError:
        raise ValueError(f"--dask needs dask.distributed, which is not installed: "
                         f"{DASK_EXTRA}") from None
    with contextlib.ExitStack() as stack:
        if dask == "local":
            cluster = stack.enter_context(local_cluster(workers or os.cpu_count() or 1))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(dask))
        tune_workers(client)      # the workers' profiler and tick off the solves (batch/dask.py)
        # pure=False: every task runs, even one equal to a task whose result dask still
        # holds (a repeated sweep would otherwise return stale wall times)
        yield client.get_executor(pure=False)


def _stop(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel the pending tasks of ``pool`` and end its workers now (their running tasks
    are lost anyway; answers that had arrived were recorded)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.kill()
    for p in processes:
        p.join(1.0)


class PointProgress(TextProgress):
    """:class:`~mol_drum.run.progress.TextProgress` over tasks: done, failed, remaining and
    the estimated time left, a line at most every ``every_s`` seconds (default 2) and at
    the end (a redrawn line on a terminal). ``label`` is the unit when an update does not
    name one (default "points")."""

    def __init__(self, stream=None, every_s: float = 2.0, label: str = "points"):
        super().__init__(stream, every_s=every_s, unit=label)

    def update(self, done: float, total: float, **info) -> None:
        super().update(done, total, **{**info, "unit": self.unit})
