"""Pure functions of a diagram or of runs, simulated or photographed.

Layer 5 of the pipeline (model -> numerics -> run -> io -> **analysis** -> batch -> inverse
-> verification): it may import every layer to its left. Nothing here solves many runs or
fits the model (that is ``batch`` and ``inverse``).

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.analysis.diagram.Diagram
   ~mol_drum.analysis.cross_section.CrossSection
   ~mol_drum.analysis.observables.OBSERVABLES
   ~mol_drum.analysis.observables.summaries
   ~mol_drum.analysis.pulses.track_pulses
   ~mol_drum.analysis.surface_flow.fit_velocity
   ~mol_drum.analysis.diffusivity.estimate_diffusivity
   ~mol_drum.analysis.diffusivity.paper_estimates
   ~mol_drum.analysis.compare.compare

Modules: :mod:`~mol_drum.analysis.observables` (the paper's read-outs of a Result and their
registry), :mod:`~mol_drum.analysis.diagram` (a spatio-temporal diagram, from a run, a CSV
or a photograph), :mod:`~mol_drum.analysis.pulses`, :mod:`~mol_drum.analysis.surface_flow`
and :mod:`~mol_drum.analysis.diffusivity` (the paper's model-free analysis: pulse tracks,
Eq. 3 by least squares, D from the variance growth), :mod:`~mol_drum.analysis.metrics`
(conservative averaging and errors between cells), :mod:`~mol_drum.analysis.compare` (two
runs side by side; also ``python -m mol_drum compare``). The function ``compare`` is
reached as ``mol_drum.compare`` or ``mol_drum.analysis.compare.compare`` (its module has the
same name).

How to extend:

- **An observable of a run** (a scalar every sweep records): one function
  ``Result -> float`` in ``observables.py`` decorated with ``@observable(name, doc,
  unit=..., needs=...)``: the sweep table, its figure and docs read the registry.
- **An analysis of a diagram**: a function taking a :class:`Diagram`, in the module of its
  family (or a new one here).
"""

from .._lazy import lazy_exports

_EXPORTS = {
    "Diagram": ".diagram", "OBSERVABLES": ".observables", "Observable": ".observables",
    "summaries": ".observables", "track_pulses": ".pulses", "PulseTracks": ".pulses",
    "fit_velocity": ".surface_flow", "VelocityFit": ".surface_flow",
    "estimate_diffusivity": ".diffusivity", "DiffusivityEstimate": ".diffusivity",
    "paper_estimates": ".diffusivity", "PaperEstimates": ".diffusivity",
    "Comparison": ".compare", "CrossSection": ".cross_section",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
