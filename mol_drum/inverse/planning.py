"""Planning an experiment: the error bars a fit would report, before the drum is run.

A fit's covariance is (J^T W J)^-1, J the Jacobian of the camera's record in the parameters
and W = 1 / sigma^2 the pixels' weights (:mod:`.uncertainty`, white pixels). That matrix,
the Fisher information F, needs no data: only the model at the planned parameters, the
lattice of the record and its noise. :func:`plan` builds it from one solve with forward
sensitivities (``solve(scene, grid, sensitivities=paths)``, :mod:`mol_drum.run.blocks`),
seen through the fit's own cameras (:class:`~mol_drum.analysis.observe.Camera` for the wall
concentration, rows every ``every_h`` over the run; :class:`SectionCamera` for the cut
cross-section at ``cross_section_at``):

    F = sum over pixels of g^2 (d phi_seen / d theta)(d phi_seen / d theta)^T / sigma^2.

With ``gain`` given the records are intensities I = offset(x) + gain(x) phi_seen, and the
fit always fits offset and gain (and the flat field's terms): they are nuisance parameters
of every record, and the planned covariance of the physical parameters is the inverse of the
Schur complement F_tt - F_ta F_aa^-1 F_at (what inverting the whole F and keeping the
physical block gives). Without ``gain`` the noise is in phi units and the record is taken as
calibrated (the fit's ``Photometry(affine="fixed")``).

The diagram's rows up to a time T are the same in every longer run, so the information of
every shorter duration is a partial sum of the rows' contributions of the longest:
:meth:`Plan.vs_duration` costs one solve whatever the number of durations.

What the planned sd leave out: correlated pixels (a resampled or JPEG record; the fit widens
its error bars by the residuals' measured correlation, :mod:`.uncertainty`), the polish
grid's systematic term, a model that does not fit the data (chi^2/dof > 1), and a second
thickness basin. Compare with ``diagnostics["error_model"]["stderr_statistical"]`` of a fit
on white noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_choice, require_number
from ..analysis.observe import Camera, SectionCamera
from ..model.params import Observe
from ..model.scene import Scene
from ..run.solve import solve
from .forward import camera_parameters
from .parameters import ParameterSpec
from .photometry import ILLUMINATIONS, Photometry, linear_names
from .plan_result import Plan
from .settings import DEFAULT_FREE, FIT_GRID, FIT_SOLVER, Free
from .start import explicit_centres

__all__ = ["plan", "Experiment", "EXPERIMENT_KEYS"]

_DEFAULT_TIE = object()

#: Keys of a variant (:meth:`Plan.compare`) that change the experiment rather than the scene;
#: every other key is a dotted scene path (``"initial.count"``, ``"initial.width"``,
#: ``"initial.centres"``, ``"duration"``, ...).
EXPERIMENT_KEYS = ("every_h", "noise", "blur_mm", "gain", "illumination", "pixel_mm",
                   "cross_section_at", "section_noise", "section_blur_mm",
                   "section_pixel_mm", "label")


def plan(scene: Scene | None = None, *, free=DEFAULT_FREE, tie=_DEFAULT_TIE, every_h=None,
         noise: float = 0.035, blur_mm: float = 1.5, gain: float | None = None,
         illumination: str = "uniform", pixel_mm: float = 1.0, cross_section_at=None,
         section_noise=None, section_blur_mm=None, section_pixel_mm=None, grid=None,
         solver=None) -> Plan:
    """The error bars a fit of the planned experiment would report (module docstring).

    Parameters
    ----------
    scene : Scene, optional
        The experiment at the parameters expected (default the paper scene): its pulses and
        its ``duration`` (h), the length of the record.
    free : Free or sequence of str
        As for :func:`~mol_drum.inverse.fitting.fit`: a
        :class:`~mol_drum.inverse.settings.Free`, or dotted scene paths, and
        ``"photometry.blur_mm"`` / ``"cross_section.blur_mm"``.
    tie : dict target -> source
        With ``free`` given as paths: as ``Free(tie=)`` (default D_r^s = D_x^s; None or
        ``{}``: none).
    every_h : float, optional
        Interval of the diagram's rows (h, > 0; default ``scene.observe.diagram_every``).
    noise : float
        White noise sd per pixel (> 0): in phi units when ``gain`` is None, else in the
        intensity units of the record.
    blur_mm : float
        The camera's Gaussian blur along x (mm, >= 0).
    gain : float, optional
        None: the record is phi (calibrated, no nuisance parameters). A number: the record is
        an intensity offset + gain phi, offset and gain fitted as nuisance parameters.
    illumination : {"uniform", "linear", "quadratic"}
        The flat field of offset and gain along x (``gain`` given): more nuisance terms.
    pixel_mm : float
        Pixel size along x (mm); the record has round(L / pixel_mm) pixels per row.
    cross_section_at : float or "end", optional
        Time (h) of a cut cross-section fitted jointly, or ``"end"`` (the end of the run,
        of each duration in :meth:`Plan.vs_duration`); None: the diagram only.
    section_noise, section_blur_mm, section_pixel_mm : float, optional
        The section's noise (same units as ``noise``), blur (mm) and pixel size (mm, along
        r and x); default those of the diagram.
    grid, solver : Grid, Solver
        Of the sensitivity solve (default the fit's, 172 x (6 + 4) with ``kappa``: the
        Jacobian the fit's error bars use).

    Returns
    -------
    Plan
    """
    exp = Experiment.build(scene, free=free, tie=tie, every_h=every_h, noise=noise,
                           blur_mm=blur_mm, gain=gain, illumination=illumination,
                           pixel_mm=pixel_mm, cross_section_at=cross_section_at,
                           section_noise=section_noise, section_blur_mm=section_blur_mm,
                           section_pixel_mm=section_pixel_mm, grid=grid, solver=solver)
    return exp.plans([exp.scene.duration])[0]


@dataclass(frozen=True)
class Experiment:
    """A planned experiment and its analysis: what :func:`plan` was asked (checked)."""

    scene: Scene
    free: tuple
    tie: dict
    every_h: float
    noise: float
    blur_mm: float
    gain: float | None
    illumination: str
    pixel_mm: float
    cross_section_at: float | str | None
    section_noise: float | None
    section_blur_mm: float | None
    section_pixel_mm: float | None
    grid: object
    solver: object

    @classmethod
    def build(cls, scene=None, *, free=DEFAULT_FREE, tie=_DEFAULT_TIE, every_h=None,
              noise=0.035, blur_mm=1.5, gain=None, illumination="uniform", pixel_mm=1.0,
              cross_section_at=None, section_noise=None, section_blur_mm=None,
              section_pixel_mm=None, grid=None, solver=None) -> "Experiment":
        """The checked experiment (the arguments of :func:`plan`)."""
        scene = Scene.paper() if scene is None else scene
        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
        if isinstance(free, Free):
            if tie is not _DEFAULT_TIE:
                raise ValueError("give tie to free=Free(...), not beside it")
        else:
            free = Free(free, **({} if tie is _DEFAULT_TIE else {"tie": tie or {}}))
        free, tie, bounds, steps = free.paths, free.tie, free.bounds, free.steps
        every_h = scene.observe.diagram_every if every_h is None else every_h
        every_h = require_number("every_h", every_h, 0.0, scene.duration, lo_open=True,
                                 unit="h")
        noise = require_number("noise", noise, 0.0, lo_open=True)
        if gain is not None:
            gain = require_number("gain", gain)
            if gain == 0:
                raise ValueError("gain must be non-zero (None: a record in phi units)")
        if isinstance(cross_section_at, str):
            cross_section_at = require_choice("cross_section_at", cross_section_at, ("end",))
        elif cross_section_at is not None:
            cross_section_at = require_number("cross_section_at", cross_section_at, 0.0,
                                              lo_open=True, unit="h")
        cameras = camera_parameters()
        if "cross_section.blur_mm" in free and cross_section_at is None:
            raise ValueError("free names cross_section.blur_mm but cross_section_at is None")
        scene_names = [n for n in free if n not in cameras]
        scene = explicit_centres(scene, scene_names)
        spec = ParameterSpec.build(scene, scene_names, tie, bounds, steps)
        blur = require_number("blur_mm", blur_mm, 0.0, unit="mm")
        pixel = require_number("pixel_mm", pixel_mm, 0.0, scene.geometry.length,
                               lo_open=True, unit="mm")
        return cls(scene, tuple(spec.names) + tuple(n for n in free if n in cameras),
                   dict(spec.tie), every_h, noise, blur, gain,
                   require_choice("illumination", illumination, ILLUMINATIONS), pixel,
                   cross_section_at,
                   None if section_noise is None else require_number(
                       "section_noise", section_noise, 0.0, lo_open=True),
                   None if section_blur_mm is None else require_number(
                       "section_blur_mm", section_blur_mm, 0.0, unit="mm"),
                   None if section_pixel_mm is None else require_number(
                       "section_pixel_mm", section_pixel_mm, 0.0, lo_open=True, unit="mm"),
                   FIT_GRID if grid is None else grid, FIT_SOLVER if solver is None else solver)

    def changed(self, changes: dict) -> "Experiment":
        """This experiment with a variant's ``changes`` (:meth:`Plan.compare`): keys of
        :data:`EXPERIMENT_KEYS`, or dotted scene paths (``"duration"``,
        ``"initial.count"``, ...)."""
        own = {k: v for k, v in changes.items() if k in EXPERIMENT_KEYS and k != "label"}
        scene_changes = {k: v for k, v in changes.items() if k not in EXPERIMENT_KEYS}
        scene = self.scene.replace(**scene_changes) if scene_changes else self.scene
        keys = ("every_h", "noise", "blur_mm", "gain", "illumination", "pixel_mm",
                "cross_section_at", "section_noise", "section_blur_mm", "section_pixel_mm")
        args = {k: getattr(self, k) for k in keys}
        return Experiment.build(scene, free=self.free, tie=self.tie, grid=self.grid,
                                solver=self.solver, **{**args, **own})

    def section(self, what: str) -> float:
        """The section's ``"noise"``, ``"blur_mm"`` or ``"pixel_mm"`` (default the
        diagram's)."""
        own = getattr(self, f"section_{what}")
        return getattr(self, what) if own is None else own

    # ------------------------------------------------------------------ the information
    def plans(self, durations) -> list[Plan]:
        """One :class:`Plan` per duration (h), all from one sensitivity solve."""
        durations = [require_number("durations", d, self.every_h, unit="h")
                     for d in np.atleast_1d(np.asarray(durations, float)).tolist()]
        names, cameras = list(self.free), camera_parameters()
        scene_names = [n for n in names if n not in cameras]
        end = self.cross_section_at == "end"
        t_sec = sorted(set(durations)) if end else (
            [] if self.cross_section_at is None else [self.cross_section_at])
        t_run = max(durations + t_sec)
        run = self.scene.replace(duration=t_run, observe=Observe(
            diagram_every=self.every_h, snapshots=tuple(t_sec), mass=False))
        wanted = scene_names + [t for t, s in self.tie.items() if s in scene_names]
        res = solve(run, self.grid, solver=self.solver, sensitivities=wanted)
        per_row, n_x = self._diagram_rows(res, names)
        t = res.diagram_times
        out = []
        for T in durations:
            k = int(np.searchsorted(t, T + 1e-9 * max(T, 1.0)))
            blocks = [per_row[:k].sum(axis=0)]
            n_sec = 0
            if t_sec:
                F_s, n_sec = self._section(res, names, T if end else t_sec[0])
                blocks.append(F_s)
            out.append(Plan._of(self, T, blocks, names, (k * n_x, n_sec)))
        return out

    def _diagram_rows(self, res, names):
        """The rows' contributions to F, (n_t, m, m) in the physical and nuisance
        parameters of the diagram, and the pixels per row."""
        L = self.scene.geometry.length
        n = int(round(L / self.pixel_mm))
        x = (np.arange(n) + 0.5) * (L / n)
        t = res.diagram_times

        def seen_of(blur):
            return Camera(res.x, t, x, t, (0.0, L), blur).seen

        def rows(p):
            return res.diagram if p is None else res.sensitivities[p]

        s0, cols = self._columns(names, seen_of, rows, self.blur_mm, "photometry.blur_mm")
        C = self._weighted(cols, s0, x, self.noise)
        return np.matmul(C, C.transpose(0, 2, 1)), n

    def _section(self, res, names, t_h):
        """F of the cross-section at ``t_h`` (h) and its number of pixels."""
        g, L = self.scene.geometry, self.scene.geometry.length
        n_r = max(int(round((g.r_outer - g.r_inner) / self.section("pixel_mm"))), 2)
        n_x = int(round(L / self.section("pixel_mm")))
        r = g.r_inner + (np.arange(n_r) + 0.5) * ((g.r_outer - g.r_inner) / n_r)
        x = (np.arange(n_x) + 0.5) * (L / n_x)
        key = min(res.snapshots, key=lambda k: abs(k - t_h))

        def seen_of(blur):
            return SectionCamera(res.r, res.x, r, x, (0.0, L), blur).seen

        def snap(p):
            return res.snapshots[key] if p is None else res.sensitivity_snapshots[p][key]

        s0, cols = self._columns(names, seen_of, snap, self.section("blur_mm"),
                                 "cross_section.blur_mm")
        C = self._weighted(cols, s0, x, self.section("noise"))
        C = C.transpose(1, 0, 2).reshape(C.shape[1], -1)
        return C @ C.T, n_r * n_x

    def _columns(self, names, seen_of, data, blur, own):
        """phi_seen of one record and d phi_seen / d theta per name (its shape each):
        ``seen_of(blur)`` is the record's camera, ``data(path)`` the solve's rows or
        snapshot (None) or their sensitivity to ``path``, ``own`` the name of the record's
        blur (the other record's blur has a zero column here)."""
        camera = seen_of(blur)
        s0 = camera(data(None))
        cols = []
        for nm in names:
            if nm in camera_parameters():
                cols.append(_blur_derivative(seen_of, data(None), blur) if nm == own
                            else np.zeros_like(s0))
                continue
            parts = [nm] + [t for t, s in self.tie.items() if s == nm]
            cols.append(sum(camera(data(p)) for p in parts))
        return s0, cols

    def _weighted(self, cols, s0, x, noise):
        """(..., m, n_x): the columns in noise units (parameters on the second last axis),
        then the nuisance columns (the design of offset(x) and gain(x),
        :meth:`Photometry.basis`) when ``gain`` is given."""
        scale = (1.0 if self.gain is None else self.gain) / noise
        basis = Photometry(illumination=self.illumination).basis(
            x, (0.0, self.scene.geometry.length)).T                     # (k, n_x)
        k = 0 if self.gain is None else basis.shape[0]
        C = np.empty(s0.shape[:-1] + (len(cols) + 2 * k, s0.shape[-1]))
        for j, col in enumerate(cols):
            np.multiply(col, scale, out=C[..., j, :])
        if k:
            C[..., len(cols):len(cols) + k, :] = basis / noise
            C[..., len(cols) + k:, :] = basis * s0[..., None, :] / noise
        return C

    def nuisance_names(self, section: bool) -> list[str]:
        """The nuisance parameters (none without ``gain``): the diagram's offset and gain
        terms, and the section's."""
        if self.gain is None:
            return []
        p = Photometry(illumination=self.illumination)
        return linear_names("photometry", p) + (linear_names("cross_section", p)
                                                if section else [])


def _blur_derivative(seen_of, rows, blur):
    """d phi_seen / d blur_mm by a central difference of the camera (no solve)."""
    h = camera_parameters()["photometry.blur_mm"].step(blur)
    lo = max(blur - h, 0.0)
    return (seen_of(blur + h)(rows) - seen_of(lo)(rows)) / (blur + h - lo)

