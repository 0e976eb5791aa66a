"""What the drum *is*: the physical problem, with no discretisation in it.

Layer 1 of the pipeline (model -> numerics -> run -> io -> analysis -> batch -> inverse ->
verification). It may import nothing of mol_drum but ``_checks``; the two writer conveniences
``Scene.from_toml``/``to_toml`` reach ``io.scenefile`` lazily (docs/architecture.md).
Units are mm and h throughout; the equations are those of the paper (docs/model.md).

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.model.scene.Scene
   ~mol_drum.model.params.Geometry
   ~mol_drum.model.params.SurfaceFlow
   ~mol_drum.model.params.Diffusion
   ~mol_drum.model.params.Pulses
   ~mol_drum.model.params.Observe
   ~mol_drum.model.velocity.VelocityField
   ~mol_drum.model.differences.describe

Modules: :mod:`~mol_drum.model.params` (the frozen, validated parameter classes),
:mod:`~mol_drum.model.velocity` (the steady two-layer field, Eqs. 3, 5, 6),
:mod:`~mol_drum.model.scene` (one problem), :mod:`~mol_drum.model.paths` (dotted paths such
as ``"flow.A[1]"``, shared by scene files, sweeps and fits),
:mod:`~mol_drum.model.differences` (what differs from the paper scene, for titles).

How to extend:

A new physical parameter is a field of the dataclass it belongs to in ``params.py``,
declared with :func:`~mol_drum.model.meta.param` (kind, unit, meaning, label, range; for a
scene parameter its fit step, fit bounds and CLI alias), which validates it (bad input: a
``ValueError`` naming the parameter and its range); scene files, sweeps and fits reach it
by its dotted path without further registration.
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "Scene": ".scene", "Geometry": ".params", "SurfaceFlow": ".params",
    "Diffusion": ".params", "Pulses": ".params", "Observe": ".params",
    "INTERFACE_RULES": ".params", "VelocityField": ".velocity", "describe": ".differences",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
