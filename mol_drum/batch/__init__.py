"""Batches of independent solves on an existing engine: sweeps (and a fit's Jacobians).

See :mod:`mol_drum.batch.executor` (the machinery), :mod:`mol_drum.batch.sweep` and
docs/sweeps.md (processes, dask, clusters).
"""

from .executor import (BatchError, Failure, Outcome, PointProgress, map_ordered, map_values,
                       open_executor)
from .sweep import SUMMARIES, points_of, summaries, sweep
from .table import Sweep

__all__ = ["sweep", "Sweep", "SUMMARIES", "summaries", "points_of", "map_ordered",
           "map_values", "open_executor", "Outcome", "Failure", "BatchError",
           "PointProgress"]
