"""Points drawn from a fit's uncertainty: the scene parameters of a fitted scene, their
covariance, and Gaussian draws about the fitted values.

The fit lives in a later layer (``mol_drum.inverse``), so nothing here imports it: a fit is
any object with ``scene`` (the fitted :class:`~mol_drum.model.scene.Scene`), ``values``
(``{dotted path: value}``) and ``covariance`` (``{path: {path: value}}``), and optionally
``settings.tie`` (``{target: source}``), as :class:`~mol_drum.inverse.result.FitResult` has. Its
camera parameters (``photometry.*``, ``cross_section.*``) are not paths of the scene and do
not enter a run; only the scene's free parameters are drawn.

``sweep(..., around=fit, n=...)`` (:func:`~mol_drum.batch.sweeping.sweep`) sweeps over such draws;
:mod:`mol_drum.inverse.predict` propagates the same covariance into an observable.
"""

from __future__ import annotations

import numpy as np

from .._checks import require_number
from ..model import paths

__all__ = ["scene_parameters", "scene_covariance", "fit_ties", "draw", "vary_around"]


def scene_parameters(around) -> list[str]:
    """The fitted values of ``around`` that are numeric paths of its scene, in fit order.

    Raises
    ------
    ValueError
        ``around`` lacks ``scene``, ``values`` or ``covariance``, or holds no scene
        parameter.
    """
    missing = [a for a in ("scene", "values", "covariance") if not hasattr(around, a)]
    if missing:
        raise ValueError(f"around must be a fit (an object with scene, values and covariance, "
                         f"e.g. a FitResult), got {type(around).__name__} without "
                         f"{', '.join(missing)}")
    names = []
    for name in around.values:
        try:
            value = paths.get(around.scene, name)
        except (ValueError, KeyError, IndexError, TypeError):
            continue                             # a camera parameter: not in the scene
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            names.append(name)
    if not names:
        raise ValueError(f"around holds no scene parameter among its values "
                         f"{list(around.values)}")
    return names


def scene_covariance(around, names) -> np.ndarray:
    """The covariance matrix of ``names`` (units of the parameters squared), symmetric.

    Raises
    ------
    ValueError
        A name without a covariance entry, or a non-finite entry.
    """
    try:
        c = np.array([[float(around.covariance[a][b]) for b in names] for a in names])
    except KeyError as exc:
        raise ValueError(f"around.covariance has no entry for {exc.args[0]!r}") from None
    if not np.all(np.isfinite(c)):
        raise ValueError(f"around.covariance of {list(names)} is not finite: the fit has no "
                         "usable uncertainty for them")
    return 0.5 * (c + c.T)


def fit_ties(around) -> dict:
    """``around.settings.tie`` (or ``around.tie``): the ties the fitted scene obeys."""
    settings = getattr(around, "settings", None)
    tie = getattr(settings, "tie", None) if settings is not None else None
    return dict(tie if tie is not None else getattr(around, "tie", None) or {})


def draw(around, n: int, seed=None, names=None) -> tuple[list[str], np.ndarray]:
    """``n`` parameter vectors from the fit's Gaussian N(values, covariance).

    Parameters
    ----------
    around : fit
        See the module's docstring.
    n : int
        Number of draws, >= 1.
    seed : int or None
        Of numpy's default generator (None: a fresh one).
    names : sequence of str, optional
        Default :func:`scene_parameters`.

    Returns
    -------
    names : list of str
    theta : ndarray, shape (n, len(names))
        In the parameters' units. A draw may fall outside a parameter's valid range (a
        diffusivity below 0 when its sd is large); the run of such a point fails and is
        recorded as a failure, not moved.

    Notes
    -----
    The square root of the covariance is taken through its eigen-decomposition, with
    eigenvalues below 0 (rounding of a nearly singular covariance) set to 0.
    """
    n = require_number("n", n, 1, integer=True)
    names = scene_parameters(around) if names is None else list(names)
    mean = np.array([float(around.values[k]) for k in names])
    w, v = np.linalg.eigh(scene_covariance(around, names))
    root = v * np.sqrt(np.clip(w, 0.0, None))
    z = np.random.default_rng(seed).standard_normal((n, len(names)))
    return names, mean + z @ root.T


def vary_around(around, n: int, seed=None) -> dict:
    """``{path: [n values]}``: the draws of :func:`draw` as a zipped sweep's ``vary``."""
    names, theta = draw(around, n, seed)
    return {name: theta[:, k].tolist() for k, name in enumerate(names)}
