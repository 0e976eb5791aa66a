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
   ~mol_drum.analysis.layers.estimate_thickness
   ~mol_drum.analysis.layers.inner_pulses
   ~mol_drum.analysis.inner.track_inner
   ~mol_drum.analysis.inner.thickness_from_velocities
   ~mol_drum.analysis.compare.compare
   ~mol_drum.analysis.observe.seen

Modules: :mod:`~mol_drum.analysis.observables` (the paper's read-outs of a Result and their
registry), :mod:`~mol_drum.analysis.diagram` (a spatio-temporal diagram, from a run, a CSV
or a photograph), :mod:`~mol_drum.analysis.pulses`, :mod:`~mol_drum.analysis.surface_flow`
and :mod:`~mol_drum.analysis.diffusivity` (the paper's model-free analysis: pulse tracks,
Eq. 3 by least squares, D from the variance growth), :mod:`~mol_drum.analysis.metrics`
(conservative averaging and errors between cells), :mod:`~mol_drum.analysis.compare` (two
runs side by side; also ``python -m mol_drum compare``). The camera's records:
:mod:`~mol_drum.analysis.images` (the one image reader: alpha as the mask, sizes checked
before decoding, channels), :mod:`~mol_drum.analysis.frames` (``Diagram.from_frames``),
:mod:`~mol_drum.analysis.frame_files` (which files are frames, their order, the camera's
clock), :mod:`~mol_drum.analysis.saturation` (pixels at full scale: the readers' warning),
:mod:`~mol_drum.analysis.figure` (``Diagram.from_figure``: a journal figure's axes found),
:mod:`~mol_drum.analysis.cross_section` (the cut section, a photo or a model's),
:mod:`~mol_drum.analysis.lattice` (the base the diagram and the section share: mask with
numpy.ma's meaning, valid, sigma, noise, CSV; the calibration helpers),
:mod:`~mol_drum.analysis.observe` (a run seen on a record's lattice: interpolation and blur,
the camera's observation map, used by ``compare`` and the fit),
:mod:`~mol_drum.analysis.layers` (r_b and the inner pulses from the section),
:mod:`~mol_drum.analysis.consistency` (a section outside the drum or after the record
refused),
:mod:`~mol_drum.analysis.inner` (the inner layer's trajectories in the diagram, Eq. 5),
:mod:`~mol_drum.analysis.figures` (the paper's Figs. 2a-c and the sections, from data),
:mod:`~mol_drum.analysis.cli` (``python -m mol_drum analyse``) and
:mod:`~mol_drum.analysis.memory` (what ``analyse`` will hold, estimated before it reads).
The function ``compare`` is reached as ``mol_drum.compare`` or
``mol_drum.analysis.compare.compare`` (its module has the same name).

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
    "estimate_thickness": ".layers", "ThicknessEstimate": ".layers",
    "inner_pulses": ".layers", "InnerPulses": ".layers", "track_inner": ".inner",
    "InnerTracks": ".inner", "thickness_from_velocities": ".inner",
    "VelocityThickness": ".inner",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
