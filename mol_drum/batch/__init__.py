"""Batches of independent solves on an existing engine: sweeps (and a fit's Jacobians).

Layer 6 of the pipeline (model -> numerics -> run -> io -> analysis -> **batch** -> inverse
-> verification): it may import every layer to its left, never ``inverse`` or
``verification``. mol_drum does not schedule work; it hands picklable tasks to any
``concurrent.futures.Executor`` (serial, processes, dask).

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.batch.sweeping.sweep
   ~mol_drum.batch.table.Sweep
   ~mol_drum.batch.spec.plan_sweep
   ~mol_drum.batch.spec.SweepPlan
   ~mol_drum.batch.sweeping.run_plan
   ~mol_drum.batch.batched.map_points
   ~mol_drum.batch.spec.points_of
   ~mol_drum.batch.around.draw
   ~mol_drum.batch.executor.map_ordered
   ~mol_drum.batch.executor.map_values
   ~mol_drum.batch.executor.open_executor
   ~mol_drum.batch.executor.PointProgress
   ~mol_drum.batch.malloc.tune_malloc

How to extend:

- a new quantity recorded for every sweep point: one function registered in
  :data:`mol_drum.analysis.observables.OBSERVABLES` (nothing to change here);
- a new engine: anything with the ``Executor.submit`` interface works as is; its setup
  belongs in :func:`~mol_drum.batch.executor.open_executor`.

See docs/sweeps.md (processes, dask, clusters).
"""

from .._lazy import moved_module
from .executor import (
                       BatchError,
                       Failure,
                       Outcome,
                       PointProgress,
                       map_ordered,
                       map_values,
                       open_executor,
)
from .malloc import tune_malloc
from .spec import SweepPlan, plan_sweep, points_of
from .sweeping import run_plan, sweep
from .table import Sweep

# batch/sweep.py became batch/sweeping.py so that the function ``sweep`` no longer
# shadows its module; ``from mol_drum.batch.sweep import X`` still works, with a warning.
moved_module(f"{__name__}.sweep", f"{__name__}.sweeping")

__all__ = ["sweep", "Sweep", "plan_sweep", "SweepPlan", "run_plan", "points_of", "map_ordered",
           "map_values", "open_executor", "Outcome", "Failure", "BatchError", "PointProgress",
           "tune_malloc"]
