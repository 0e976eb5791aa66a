"""One solve, observed: the orchestrator, what a run keeps, its progress and its Result.

Layer 3 of the pipeline (model -> numerics -> **run** -> io -> analysis -> batch -> inverse
-> verification): it may import ``model``, ``numerics`` and ``_checks``. The only upward
edge is the writer convenience ``Result.save``/``to_csv`` (lazily, to ``io.export``).

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.run.solve.solve
   ~mol_drum.run.blocks.solve_many
   ~mol_drum.run.result.Result
   ~mol_drum.run.progress.Progress
   ~mol_drum.run.progress.TextProgress
   ~mol_drum.run.progress.NoProgress
   ~mol_drum.run.progress.as_progress
   ~mol_drum.run.budget.estimate_memory
   ~mol_drum.run.companion.solve_from_below

:func:`solve` checks the inputs and the memory budget (:mod:`~mol_drum.run.budget`), builds
the mesh and operator, lets the integrator step through the sample times, and hands each
state to the observers (:mod:`~mol_drum.run.observers`), which keep only what the scene's
``Observe`` asks; :class:`Result` holds the arrays, the faces and the ``Solver`` used.

How to extend:

- A quantity that must be recorded *during* a run (not computable from kept arrays): a
  field of ``model.params.Observe`` and a branch in ``observers.Observers.record``.
- A read-out of a finished run belongs in ``analysis.observables``, not here.
- A progress reporter: any object with ``update(done, total, **info)`` and ``close()``
  (:mod:`~mol_drum.run.progress`).
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "solve": ".solve", "solve_many": ".blocks", "Result": ".result", "Progress": ".progress",
    "NoProgress": ".progress", "TextProgress": ".progress", "as_progress": ".progress",
    "estimate_memory": ".budget", "check_memory": ".budget",
    "solve_from_below": ".companion", "from_below_scene": ".companion",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
