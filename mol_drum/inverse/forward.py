"""The forward map of a fit: parameters -> solves -> camera -> weighted residuals, and its
Jacobian by finite differences whose solves go through any ``concurrent.futures.Executor``.

Every solve is the module-level :func:`solve_task` of a picklable task tuple, mapped by
:func:`map_solves` (the one place that touches the executor), so the results are bitwise
the same whatever runs them: CVODE is deterministic and the camera is applied here.
"""

from __future__ import annotations

import time

import numpy as np

from ..analysis.diagram import Diagram
from ..batch.executor import map_values
from ..model.params import Observe
from ..model.scene import Scene
from ..numerics.grid import Grid
from ..run.solve import solve
from .parameters import ParameterSpec
from .photometry import Camera, Photometry


__all__ = ["solve_task", "map_solves", "Forward", "model_times"]


def solve_task(task):
    """One forward solve: ``(scene, grid, scheme, rtol, symmetry)`` -> (x mm, diagram)."""
    scene, grid, scheme, rtol, symmetry = task
    res = solve(scene, grid, scheme=scheme, rtol=rtol, symmetry=symmetry)
    return res.x, res.diagram


def map_solves(executor, tasks) -> list:
    """``solve_task`` over ``tasks``, in order: serially (``executor`` None, so a failing solve
    raises its own exception), or through the batch machinery of sweeps
    (:func:`mol_drum.batch.executor.map_values`: a lost process-pool worker is retried once;
    a failed solve is a :class:`~mol_drum.batch.executor.BatchError` naming it)."""
    if executor is None:
        return [solve_task(t) for t in tasks]
    return map_values(solve_task, tasks, executor)


def model_times(t) -> tuple[float, float]:
    """(diagram_every, duration) (h) of a solve whose rows hit the data times ``t``.

    When the rows are uniform with step dt and start on a multiple of dt (mol_drum's own
    diagrams) or of dt/2 (pixel-centre times of an image), the model samples them exactly;
    otherwise it samples every min(diff t) and the camera interpolates linearly in time.
    """
    t = np.asarray(t, float)
    if t.size == 1:
        return (t[0], t[0]) if t[0] > 0 else (1.0 / 120, 1.0 / 120)
    dt = float(np.min(np.diff(t)))
    every = dt
    uniform = np.allclose(np.diff(t), dt, rtol=1e-6, atol=0)
    if uniform:
        for m in (1, 2):
            q = t[0] / (dt / m)
            if abs(q - round(q)) < 1e-6:
                every = dt / m
                break
    if t[-1] / every > 1e6:     # the cause is the data's rows, not a solve option
        raise ValueError(f"the diagram's rows are {'dense' if uniform else 'uneven'}: "
                         f"its smallest row interval, {dt:.3g} h over {t[-1]:.3g} h, needs "
                         f"{t[-1] / every:.3g} model rows (at most 1e6): resample the "
                         "diagram to fewer, evenly spaced rows")
    n = int(np.ceil(t[-1] / every - 1e-6))
    return every, max(n, 1) * every


class Forward:
    """Residuals r = w (offset + gain * seen(theta) - data) on the valid pixels.

    Parameters
    ----------
    data : Diagram
    scene : Scene
        Everything that is not free; its observe/duration are replaced to hit the data rows.
    spec : ParameterSpec
    photometry : Photometry
    grid : Grid
    scheme : str
    rtol : float
    executor : concurrent.futures.Executor or None
    sigma : float or ndarray
        Noise level(s) of the data: w = 1 / sigma.
    progress : callable(n_solves, cost, stage) or None
    """

    def __init__(self, data: Diagram, scene: Scene, spec: ParameterSpec,
                 photometry: Photometry, grid: Grid, scheme: str, rtol: float, executor,
                 sigma, progress=None):
        every, duration = model_times(data.t)
        self.user_observe = scene.observe
        self.scene = scene.replace(duration=duration,
                                   observe=Observe(diagram_every=every, snapshots=(),
                                                   mass=False))
        self.data, self.spec, self.photometry = data, spec, photometry
        self.grid, self.scheme, self.rtol, self.executor = grid, scheme, rtol, executor
        self.symmetry = False if any(n.startswith(("flow.B", "initial.centres"))
                                     for n in spec.names) else None
        self.valid = data.valid.ravel()
        w = 1.0 / np.broadcast_to(np.asarray(sigma, float), data.shape)
        self.w = w.ravel()[self.valid]
        self.d = data.values.ravel()[self.valid]
        self.n_phys = len(spec.names)
        self.n_affine = 2 if photometry.affine == "fit" else 0
        self.progress = progress
        self.n_solves = 0
        self.timings = {"residual_s": 0.0, "jacobian_s": 0.0}
        self._cameras = {}
        self._last = None          # (theta bytes, seen vector, offset, gain)
        self._jac = None           # (theta bytes, seen columns (N, n_phys))

    # ------------------------------------------------------------------ pieces
    def task(self, theta_phys, grid=None, scheme=None):
        return (self.spec.apply(self.scene, theta_phys), grid or self.grid,
                scheme or self.scheme, self.rtol, self.symmetry)

    def camera(self, x, model_t):
        key = (x.tobytes(), self.photometry.blur_mm)
        if key not in self._cameras:
            self._cameras[key] = Camera(x, model_t, self.data.x, self.data.t,
                                        (self.data.x_edges[0], self.data.x_edges[-1]),
                                        self.photometry.blur_mm)
        return self._cameras[key]

    def seen(self, solved) -> np.ndarray:
        """Flat phi_seen on the valid pixels of a ``solve_task`` output."""
        x, rows = solved
        model_t = self.scene.observe.diagram_times(self.scene.duration)
        return self.camera(x, model_t).seen(rows).ravel()[self.valid]

    def affine(self, theta, s):
        """(offset, gain) for a parameter vector and phi_seen ``s``."""
        p = self.photometry
        if p.affine == "fit":
            return theta[self.n_phys], theta[self.n_phys + 1]
        if p.affine == "fixed":
            return p.offset, p.gain
        w = self.w
        X = np.column_stack([w, w * s])
        coef, *_ = np.linalg.lstsq(X, w * self.d, rcond=None)
        return coef[0], coef[1]

    def _count(self, n, stage, cost=float("nan")):
        self.n_solves += n
        if self.progress is not None:
            self.progress(self.n_solves, cost, stage)

    # ------------------------------------------------------------------ least squares
    def evaluate(self, theta, grid=None, scheme=None, stage="residual"):
        """(residual vector, seen, offset, gain) at ``theta`` (optionally another grid)."""
        theta = np.asarray(theta, float)
        start = time.perf_counter()
        s = self.seen(solve_task(self.task(theta[:self.n_phys], grid, scheme)))
        o, g = self.affine(theta, s)
        r = self.w * (o + g * s - self.d)
        self.timings["residual_s"] += time.perf_counter() - start
        self._count(1, stage, 0.5 * float(r @ r))
        return r, s, o, g

    def residual(self, theta):
        r, s, o, g = self.evaluate(theta)
        self._last = (np.asarray(theta, float).tobytes(), s, o, g)
        return r

    def seen_columns(self, theta):
        """d phi_seen / d theta_phys by forward differences (N, n_phys); cached."""
        theta = np.asarray(theta, float)
        key = theta.tobytes()
        if self._last is None or self._last[0] != key:
            self.residual(theta)
        if self._jac is not None and self._jac[0] == key:
            return self._jac[1]
        s0 = self._last[1]
        start = time.perf_counter()
        h = self.spec.fd_steps(theta[:self.n_phys])
        tasks = []
        for j in range(self.n_phys):
            th = theta[:self.n_phys].copy()
            th[j] += h[j]
            tasks.append(self.task(th))
        cols = np.column_stack([(self.seen(out) - s0) / hj
                                for out, hj in zip(map_solves(self.executor, tasks), h)])
        self.timings["jacobian_s"] += time.perf_counter() - start
        self._count(len(tasks), "jacobian")
        self._jac = (key, cols)
        return cols

    def jacobian(self, theta):
        """Jacobian of :meth:`residual` (N, n_phys + n_affine)."""
        theta = np.asarray(theta, float)
        S = self.seen_columns(theta)
        _, s0, o, g = self._last
        J = (g * self.w)[:, None] * S
        if self.photometry.affine == "fit":
            return np.column_stack([J, self.w, self.w * s0])
        if self.photometry.affine == "varpro":
            Q, _ = np.linalg.qr(np.column_stack([self.w, self.w * s0]))
            J = J - Q @ (Q.T @ J)
        return J

    def full_jacobian(self, theta):
        """Jacobian in the physical parameters and (unless fixed) offset and gain, for the
        covariance (varpro's eliminated columns put back)."""
        theta = np.asarray(theta, float)
        S = self.seen_columns(theta)
        _, s0, o, g = self._last
        J = (g * self.w)[:, None] * S
        if self.photometry.affine == "fixed":
            return J
        return np.column_stack([J, self.w, self.w * s0])
