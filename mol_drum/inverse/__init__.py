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

   ~mol_drum.inverse.fit.fit
   ~mol_drum.inverse.settings.Polish
   ~mol_drum.inverse.settings.FitLimits
   ~mol_drum.inverse.settings.FitSettings
   ~mol_drum.inverse.result.FitResult
   ~mol_drum.inverse.result.load_fit
   ~mol_drum.inverse.photometry.Photometry
   ~mol_drum.inverse.synthetic.camera_diagram

Modules: :mod:`~mol_drum.inverse.parameters` (free, tied and bounded parameters by dotted
path), :mod:`~mol_drum.inverse.photometry` (the camera: blur, affine intensity map),
:mod:`~mol_drum.inverse.forward` (the forward model over an executor),
:mod:`~mol_drum.inverse.jacobian` (its Jacobian from forward sensitivities),
:mod:`~mol_drum.inverse.fit`, :mod:`~mol_drum.inverse.settings` (the fit's parts:
``Polish``, ``FitLimits``, and ``FitSettings``, the record of what was asked),
:mod:`~mol_drum.inverse.result`, :mod:`~mol_drum.inverse.systematics` (refits under the
usual alternatives: the systematic spread beside the statistical sd),
:mod:`~mol_drum.inverse.synthetic` (camera-like data from a run), :mod:`~mol_drum.inverse.cli`
(``track`` and ``fit`` commands). See docs/inverse.md.

How to extend:

A new kind of free parameter is any numeric dotted path of the scene (``fit(free=...)``);
its default bounds and finite-difference step are looked up in ``parameters.py``. A new
camera effect is a field of :class:`Photometry` applied in ``Camera``.
"""

# Imported eagerly: the function ``fit`` must win over its module of the same name.
from .fit import fit
from .photometry import Photometry, camera_view
from .result import FitResult, load_fit
from .settings import FitLimits, FitSettings, Polish
from .synthetic import camera_diagram

__all__ = ["fit", "FitResult", "load_fit", "Photometry", "camera_diagram", "camera_view",
           "Polish", "FitLimits", "FitSettings"]
