"""Where a fit starts and which basin it ends in.

* The default scene (the paper drum with the pulse centres of the first row).
* The start values: the paper-style estimates (Eq. (3) velocities, D), checked against the
  tracks' own speeds. A few bad tracks can make the least-squares Eq. (3) fit absurd (one
  record gave A_2..A_4 = -126, -189, -142 mm/h for a truth below 16, after which every
  solve was stiff); then the velocities are refitted with an outlier-resistant loss, and if
  that is still implausible the scene's values are used, with a warning.
* A second basin of the layer thickness (noisy data once gave 9.1 mm for a true 4.2 with a
  chi^2/dof within 1 % of the right answer): :func:`thickness_basins` profiles the cost
  over thicknesses spread across the drum's gap, one coarse solve each, re-optimising the
  other parameters to first order with the optimum's Jacobian.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from ..analysis.diagram import Diagram
from ..analysis.diffusivity import PaperEstimates, paper_estimates
from ..analysis.layers import estimate_thickness
from ..analysis.surface_flow import eq3_basis
from ..model import paths
from ..model.params import Pulses
from ..model.scene import Scene

__all__ = ["default_scene", "explicit_centres", "start_scene", "plausible_velocity",
           "thickness_basins", "START_WINDOW_ROWS", "SPEED_MARGIN", "BASIN_CHI2",
           "BASIN_FRACTIONS"]

#: Rows per velocity sample of the paper-style start: 12 min. With 5 % noise a centre
#: scatters by ~0.4 mm per row, and 6-min samples gave A_4 = 4.0 +- 1.5 for a true 1.5,
#: 12-min ones 1.1 +- 0.7 (the pulse paths are smooth on that scale).
START_WINDOW_ROWS = 25

#: An Eq. (3) field faster anywhere than this multiple of the tracks' 95th-percentile
#: speed (plus 1 mm/h) is implausible: pulses cannot move slower than the surface does.
SPEED_MARGIN = 1.5

#: Another basin within this many chi^2 units of the best is reported.
BASIN_CHI2 = 5.0

#: Thicknesses tried, as fractions of the gap r_s - r_i (the paper's 3.6 mm is 0.18).
BASIN_FRACTIONS = (0.08, 0.16, 0.3, 0.45, 0.6)


def default_scene(diagram: Diagram) -> Scene:
    """The paper scene with the pulses found in the first row of ``diagram``."""
    from ..analysis.pulses import track_pulses

    base = Scene.paper()
    c = track_pulses(diagram.window(t=(diagram.t[0], diagram.t[0])), background=True).centre[0]
    c = c[np.isfinite(c)]
    if c.size == 0:
        raise ValueError("no pulse found in the first row of the diagram: pass scene=")
    return base.replace(initial=Pulses(count=int(c.size), centres=tuple(c)))


def explicit_centres(scene: Scene, free) -> Scene:
    """Pulses(centres=None) spells out its centres when they are to be fitted."""
    names = (free,) if isinstance(free, str) else tuple(free)
    if any(n.startswith("initial.centres") for n in names) \
            and isinstance(scene.initial, Pulses) and scene.initial.centres is None:
        c = scene.initial.centres_mm(scene.geometry.length)
        return scene.replace(**{"initial.centres": tuple(map(float, c))})
    return scene


def plausible_velocity(vel, n_A: int, n_B: int) -> tuple[np.ndarray | None, str]:
    """Eq. (3) coefficients (A then B) for a start, or None, and what was done.

    The least-squares fit of ``vel`` (a VelocityFit) is kept when its field is nowhere
    faster than :data:`SPEED_MARGIN` times the 95th percentile of the samples' speeds;
    otherwise a soft-L1 (outlier-resistant) fit with the samples' MAD as the scale is
    tried, and checked the same way.
    """
    x, v = np.asarray(vel.x, float), np.asarray(vel.v, float)
    ok = np.isfinite(x) & np.isfinite(v)
    x, v = x[ok], v[ok]
    if v.size <= n_A + n_B:
        return None, "too few velocity samples"
    limit = SPEED_MARGIN * float(np.percentile(np.abs(v), 95)) + 1.0
    grid = np.linspace(0.0, vel.length, 201)
    X_grid = eq3_basis(grid, vel.length, n_A, n_B)

    def plausible(coef):
        return bool(np.all(np.isfinite(coef)) and np.max(np.abs(X_grid @ coef)) <= limit)

    coef = np.r_[vel.A, vel.B][:n_A + n_B]
    if plausible(coef):
        return coef, "least squares"
    X = eq3_basis(x, vel.length, n_A, n_B)
    scale = 1.4826 * float(np.median(np.abs(v - np.median(v)))) or 1.0
    robust = least_squares(lambda c: X @ c - v, np.zeros(n_A + n_B), loss="soft_l1",
                           f_scale=scale).x
    if plausible(robust):
        return robust, (f"the least-squares Eq. (3) start was implausible (|v| up to "
                        f"{np.max(np.abs(X_grid @ coef)):.3g} mm/h, tracks <= {limit:.3g}): "
                        "refitted with an outlier-resistant loss")
    return None, (f"the paper-style velocities are implausible even with an "
                  f"outlier-resistant fit (tracks <= {limit:.3g} mm/h)")


def start_scene(diagram, scene, spec, start, warnings, section=None) -> Scene:
    """The scene holding the start values (see :func:`mol_drum.inverse.fit`).

    ``start="paper"`` runs :func:`~mol_drum.analysis.diffusivity.paper_estimates` on the
    diagram; a :class:`~mol_drum.analysis.diffusivity.PaperEstimates` the user already has
    is taken as it is. Either way a free layer thickness starts from the cross-section's
    boundary (:func:`~mol_drum.analysis.layers.estimate_thickness` of ``section``, or the
    estimates' ``thickness_section``) where one is read and lies inside its bounds.
    """
    if isinstance(start, Scene):
        return scene.replace(**{n: paths.get(start, n) for n in spec.names})
    if isinstance(start, dict):
        for name, value in start.items():
            if not all(np.isfinite(np.atleast_1d(np.asarray(value, dtype=float)))):
                raise ValueError(f"start value of {name!r} = {value!r} is not finite: a free "
                                 "parameter needs a finite start")
        return scene.replace(**start)
    if isinstance(start, PaperEstimates):
        return _from_estimates(start, scene, spec, warnings, start.thickness_section)
    if start == "scene":
        return scene
    if start != "paper":
        raise ValueError("start must be 'paper', 'scene', a Scene, a dict or a "
                         f"PaperEstimates, got {start!r}")
    n_A, n_B = len(scene.flow.A), len(scene.flow.B)
    try:
        est = paper_estimates(diagram, n_A=n_A, n_B=n_B, window_rows=START_WINDOW_ROWS)
    except (ValueError, np.linalg.LinAlgError) as exc:
        warnings.append(f"paper-style start failed ({exc}); starting from the scene")
        est = None
    return _from_estimates(est, scene, spec, warnings, _section_thickness(section, spec))


def _section_thickness(section, spec):
    """The boundary thickness of ``section`` when the thickness is free (else None)."""
    if section is None or "geometry.surface_thickness" not in spec.names:
        return None
    try:
        return estimate_thickness(section)
    except ValueError:
        return None


def _from_estimates(est, scene, spec, warnings, thickness) -> Scene:
    """``scene`` with the free velocities, D and thickness of the paper-style estimates."""
    want = {}
    if est is not None:
        want.update(_flow_and_diffusivity(est, scene, spec, warnings))
    name = "geometry.surface_thickness"
    if thickness is not None and name in spec.names:
        i = spec.names.index(name)
        h = float(thickness.thickness)
        if np.isfinite(h) and spec.lower[i] < h < spec.upper[i]:
            want[name] = h
        else:
            warnings.append(f"the cross-section's boundary thickness {h:.3g} mm is outside "
                            "the thickness bounds; it starts from the scene's value")
    return scene.replace(**want) if want else scene


def _flow_and_diffusivity(est, scene, spec, warnings) -> dict:
    """The free flow coefficients and surface D of ``est``, where plausible."""
    n_A, n_B = len(scene.flow.A), len(scene.flow.B)
    want = {}
    coef, how = plausible_velocity(est.velocity, n_A, n_B)
    if coef is None:
        warnings.append(f"{how}; the velocities start from the scene's values")
    elif how != "least squares":
        warnings.append(how)
    D = est.diffusivity.value
    if not (np.isfinite(D) and 0.1 < D < 1e3):
        if any(n.startswith("diffusion.surface") for n in spec.names):
            warnings.append(f"the paper-style D = {D:.3g} mm^2/h is implausible; D starts "
                            "from the scene's value")
        D = np.nan
    for n in spec.names:
        part, field, k = paths.split(n)
        if part == "flow" and field in ("A", "B") and k is not None and coef is not None:
            want[n] = float(coef[k] if field == "A" else coef[n_A + k])
        elif n in ("diffusion.surface_axial", "diffusion.surface_radial") and np.isfinite(D):
            want[n] = float(D)
    return want


def thickness_basins(fwd, theta, J, cost, lo, hi) -> list[tuple[float, float]]:
    """(thickness mm, first-order profile cost) at :data:`BASIN_FRACTIONS` of the gap away
    from the optimum's thickness: one coarse solve each, the other parameters re-optimised
    linearly with the optimum's Jacobian ``J`` (an estimate of the profile, exact for a
    linear model). Thicknesses within 25 % of the optimum's are skipped."""
    name = "geometry.surface_thickness"
    if name not in fwd.spec.names:
        return []
    i = fwd.spec.names.index(name)
    g = fwd.scene.geometry
    h0 = float(theta[i])
    tries = [f * (g.r_outer - g.r_inner) for f in BASIN_FRACTIONS]
    tries = [h for h in tries if lo[i] < h < hi[i] and abs(h / h0 - 1) > 0.25]
    if not tries:
        return []
    Q, _ = np.linalg.qr(np.delete(J, i, axis=1))
    tasks, thetas = [], []
    for h in tries:
        th = np.array(theta, float)
        th[i] = h
        thetas.append(th)
        tasks.append(fwd.task(th[:fwd.n_phys]))
    outs = fwd.solve_batch(tasks, "basins")
    found = []
    for h, th, out in zip(tries, thetas, outs):
        s = fwd.seen(out, th[:fwd.n_phys])
        r = fwd.w * (fwd.model(s, fwd.linear(th, s)) - fwd.d)
        r_perp = r - Q @ (Q.T @ r)
        found.append((h, 0.5 * float(r_perp @ r_perp)))
    return found
