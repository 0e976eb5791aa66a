"""Sweep points in batches: the points that share a grid, a duration and ``observe``
solved together by :func:`mol_drum.solve_many` (one block system, one CVODE run per batch),
the batches spread over an executor.

``sweep(..., batch=k)`` (:func:`map_points`) takes at most k points per batch; a batch pays
one run's fixed Python cost for all its points, which is what a small solve costs.
validation/benchmark/sweep_batches.py (16 points, rational3, 5 h, medians of 2, load
7-12): on the fit-grade grid 172 x (6 + 4) batches of 4-16 take 0.68-0.69 of the
point-by-point sweep's CPU, 0.74 of its wall on a pool of 2 with batches of 8; on the 1 mm
grid 345 x (16 + 12), where CVODE's work per unknown dominates and a batch steps as its
hardest point, 1.15-1.27 (1.16 on the pool): slower. A batch's points differ from
their own solves by up to the tolerances (the batch's steps are those of its hardest point),
so a point's value depends on its batch: ``batch=None`` (default) solves point by point.
A batch that fails is solved again point by point, so one failing point fails alone.
"""

from __future__ import annotations

import time
from typing import Callable

from .._checks import require_number
from ..run.blocks import solve_many
from .executor import Outcome, _guarded, map_ordered

__all__ = ["map_points", "batches_of"]


def batches_of(items: list, size: int) -> list[list[int]]:
    """The indices of ``items`` ((scene, grid) pairs) in batches of at most ``size`` that
    share a grid, a duration and ``observe`` (what :func:`~mol_drum.run.blocks.solve_many`
    needs), each batch in the items' order."""
    groups: dict = {}
    for i, (scene, grid) in enumerate(items):
        groups.setdefault((grid, scene.duration, scene.observe), []).append(i)
    out = []
    for indices in groups.values():
        out += [indices[k:k + size] for k in range(0, len(indices), size)]
    return sorted(out)


class _Batch:
    """What a worker runs: solve a batch of (scene, grid) with ``solve_many`` and measure
    each result; on failure, every point alone (picklable)."""

    def __init__(self, point):
        self.point = point              # batch.sweeping._Point: measure and solve_options

    def __call__(self, items):
        start = time.process_time()
        try:
            results = solve_many([s for s, _ in items], items[0][1],
                                 **self.point.solve_options)
        except Exception:  # noqa: BLE001 -- the batch's points are then solved one by one
            return [_guarded(self.point, item) for item in items]
        cpu = (time.process_time() - start) / len(items)
        measure = self.point.measure
        out = []
        for r in results:
            r.stats["cpu_s"] = cpu
            out.append(_guarded(measure, r) if measure is not None else (True, r))
        return out


def map_points(point: Callable, items: list, executor=None, *, batch: int | None = None,
               progress=None, on_result: Callable | None = None) -> None:
    """``point(item)`` for every (scene, grid) item as :func:`~.executor.map_ordered`
    does, or with ``batch`` = k > 1 in batches of at most k points through
    :func:`~mol_drum.run.blocks.solve_many` (:func:`batches_of`), one task per batch;
    ``on_result(index, Outcome)`` and ``progress`` still count points."""
    if batch is None or batch == 1:
        map_ordered(point, items, executor, progress=progress, on_result=on_result)
        return
    size = int(require_number("batch", batch, 1, integer=True))
    groups = batches_of(items, size)
    done = {"points": 0, "failed": 0}

    def arrived(k: int, outcome: Outcome):
        answers = outcome.value if outcome.ok else [(False, outcome.error)] * len(groups[k])
        for i, (ok, value) in zip(groups[k], answers):
            done["points"] += 1
            done["failed"] += not ok
            if on_result is not None:
                on_result(i, Outcome(i, value) if ok else Outcome(i, error=value))
            if progress is not None:
                progress.update(done["points"], len(items), failed=done["failed"])

    try:
        map_ordered(_Batch(point), [[items[i] for i in g] for g in groups], executor,
                    on_result=arrived)
    finally:
        if progress is not None:
            progress.close()
