"""Evidence that the solver is right and how fast it is: baseline, validation, benchmark.

Layer 8, the last of the pipeline (model -> numerics -> run -> io -> analysis -> batch ->
inverse -> **verification**): it may import every layer, and nothing imports it (the entry
shims ``mol_drum.validate`` and ``mol_drum.bench`` sit above all layers).

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.verification.baseline.solve
   ~mol_drum.verification.validate.run
   ~mol_drum.verification.validate.CHECKS
   ~mol_drum.verification.stress.stress_cases
   ~mol_drum.verification.inverse_recovery.recovery_check

Modules: :mod:`~mol_drum.verification.baseline` (the paper's explicit finite differences,
its own code path), :mod:`~mol_drum.verification.stress` (extreme scenes),
:mod:`~mol_drum.verification.validate` (``python -m mol_drum.validate``: one module per
family in ``validate/cases/``), :mod:`~mol_drum.verification.bench` (``python -m
mol_drum.bench``: one module per concern), :mod:`~mol_drum.verification.inverse_recovery`
(the fit recovers known parameters) and :mod:`~mol_drum.verification.paper_gap`.

How to extend:

A validation check is a function ``check(ctx) -> Row`` in the family module of
``validate/cases/``, registered in ``validate.CHECKS``, with a test in
``tests/verification/test_validate.py`` that perturbs the operator and shows the check
fails.
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "run_validation": (".validate", "run"), "CHECKS": ".validate",
    "stress_cases": ".stress", "recovery_check": ".inverse_recovery",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
