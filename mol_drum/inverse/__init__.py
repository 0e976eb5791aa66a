"""From a photographed spatio-temporal diagram to the model's parameters: the fit.

Layer 7 of the pipeline (model -> numerics -> run -> io -> analysis -> batch -> **inverse**
-> verification): it may import every layer to its left. The data and the model-free
analysis it starts from (:class:`~mol_drum.analysis.diagram.Diagram`,
:func:`~mol_drum.analysis.diffusivity.paper_estimates`, pulse tracks) live in
:mod:`mol_drum.analysis`, and are not repeated here.

>>> from mol_drum import Diagram, fit                      # doctest: +SKIP
>>> from mol_drum.inverse import Photometry                # doctest: +SKIP
>>> d = Diagram.from_image("st.png", x_mm=(0, 345), t_h=(0, 5), invert=True)  # doctest: +SKIP
>>> res = fit(d, photometry=Photometry(blur_mm=1.5))      # doctest: +SKIP
>>> print(res.summary()); res.save("fit_out")             # doctest: +SKIP

Main names:

.. autosummary::
   :nosignatures:

   ~mol_drum.inverse.fitting.fit
   ~mol_drum.inverse.settings.Free
   ~mol_drum.inverse.settings.Polish
   ~mol_drum.inverse.settings.FitLimits
   ~mol_drum.inverse.settings.FitSettings
   ~mol_drum.inverse.result.FitResult
   ~mol_drum.inverse.fit_folder.load_fit
   ~mol_drum.inverse.predict.predict
   ~mol_drum.inverse.predict.Prediction
   ~mol_drum.inverse.photometry.Photometry
   ~mol_drum.inverse.synthetic.camera_diagram
   ~mol_drum.inverse.planning.plan
   ~mol_drum.inverse.plan_result.Plan
   ~mol_drum.inverse.plan_result.PlanComparison
   ~mol_drum.inverse.study.Record
   ~mol_drum.inverse.study.fit_study
   ~mol_drum.inverse.study_result.StudyResult
   ~mol_drum.inverse.study_result.load_study
   ~mol_drum.inverse.posterior.sample
   ~mol_drum.inverse.importance.sample_importance
   ~mol_drum.inverse.posterior_result.Posterior

Modules: :mod:`~mol_drum.inverse.parameters` (free, tied and bounded parameters by dotted
path), :mod:`~mol_drum.inverse.photometry` (the camera: blur, affine intensity map),
:mod:`~mol_drum.inverse.forward` (the forward model over an executor),
:mod:`~mol_drum.inverse.jacobian` (its Jacobian from forward sensitivities),
:mod:`~mol_drum.inverse.fitting`, :mod:`~mol_drum.inverse.polish` (its finer-grid check and
polish), :mod:`~mol_drum.inverse.settings` (the fit's parts: ``Free``, ``Polish``,
``FitLimits``, and ``FitSettings``, the record of what was asked), :mod:`~mol_drum.inverse.result`,
:mod:`~mol_drum.inverse.fit_folder` (``load_fit``: a fit folder read back),
:mod:`~mol_drum.inverse.systematics` (refits under the usual alternatives: the systematic
spread beside the statistical sd; :mod:`~mol_drum.inverse.variants`, what each changes),
:mod:`~mol_drum.inverse.predict` (an observable of the
fitted scene with the fit's uncertainty: ``FitResult.predict``),
:mod:`~mol_drum.inverse.posterior` (``FitResult.sample``: the posterior by MCMC, emcee),
:mod:`~mol_drum.inverse.importance` (``method="importance"``: by importance sampling from the
fit's Laplace approximation) and :mod:`~mol_drum.inverse.posterior_result` (its draws,
intervals, convergence, corner plot),
:mod:`~mol_drum.inverse.data_model` (the fit's records in phi, its figure),
:mod:`~mol_drum.inverse.synthetic` (camera-like data from a run), :mod:`~mol_drum.inverse.planning`
and :mod:`~mol_drum.inverse.plan_result` (an experiment planned: the error bars a fit would
report, from the Fisher information), :mod:`~mol_drum.inverse.cli`
(the ``fit`` command, and ``track``, the deprecated name of ``analyse``);
:mod:`~mol_drum.inverse.study` (several records fitted
together with shared parameters and scaling laws: ``Record``, ``fit_study``; not the fit's
internal :class:`mol_drum.inverse.records.Record` of one image),
:mod:`~mol_drum.inverse.study_map` (its parameter map), :mod:`~mol_drum.inverse.study_result`
(``StudyResult``, ``load_study``), :mod:`~mol_drum.inverse.study_cli` (the ``study``
command). See docs/inverse.md and docs/study.md.

How to extend:

A new kind of free parameter is any numeric dotted path of the scene (``fit(free=...)``,
or ``free=Free(paths, tie=..., bounds=..., steps=...)``);
its default bounds and finite-difference step are looked up in ``parameters.py``. A new
camera effect is a field of :class:`Photometry` applied in ``Camera``.
"""

from .._lazy import moved_module
from .fit_folder import load_fit
from .fitting import fit
from .photometry import Photometry, camera_view
from .plan_result import Plan, PlanComparison
from .planning import plan
from .predict import Prediction
from .result import FitResult
from .settings import FitLimits, FitSettings, Free, Polish
from .study import Record, fit_study
from .study_result import StudyResult, load_study
from .synthetic import camera_diagram

# inverse/fit.py became inverse/fitting.py so that the function ``fit`` no longer
# shadows its module; ``from mol_drum.inverse.fit import X`` still works, with a warning.
moved_module(f"{__name__}.fit", f"{__name__}.fitting")

__all__ = ["fit", "FitResult", "load_fit", "Photometry", "camera_diagram", "camera_view",
           "Free", "Polish", "FitLimits", "FitSettings", "plan", "Plan", "PlanComparison",
           "Prediction", "Record", "fit_study", "StudyResult", "load_study"]
