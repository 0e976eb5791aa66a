"""Observers record a run at its sample times; the integrator keeps no state of its own."""

from __future__ import annotations

import numpy as np

from ..model.params import Observe
from ..numerics.grid import Grid, Mesh
from .result import Result

__all__ = ["Observers", "surface_row", "cross_section", "total_tracer"]


class Observers:
    """Record the diagram, snapshots and total tracer that ``observe`` asks for, and only those.

    Parameters
    ----------
    mesh : Mesh
    observe : Observe
    duration : float
        Length of the run (h).
    mirror : bool
        ``mesh`` is the left half of a mirror-symmetric drum (symmetry plane at its right
        end): every kept row and field is completed with its mirror image and the tracer
        doubled, so the outputs are those of the whole drum.

    Attributes
    ----------
    times : ndarray
        Every time (h) at which the integrator must hand over the state: the union of the
        diagram, snapshot and tracer times, with 0 and ``duration``.
    """

    def __init__(self, mesh: Mesh, observe: Observe, duration: float, mirror: bool = False):
        self.mesh = mesh
        self.mirror = mirror
        self.volumes = mesh.volume_vector
        self.diagram_times = observe.diagram_times(duration)
        self.snapshot_times = observe.snapshot_times(duration)
        if not observe.mass:
            self.mass_times = np.empty(0)
        elif self.diagram_times.size:
            self.mass_times = self.diagram_times
        else:
            self.mass_times = np.unique(np.r_[0.0, self.snapshot_times, duration])
        self.times = np.unique(np.r_[0.0, self.diagram_times, self.snapshot_times,
                                     self.mass_times, duration])
        self.diagram = np.full((self.diagram_times.size, mesh.n_x * (2 if mirror else 1)),
                               np.nan)
        self.mass = np.full(self.mass_times.size, np.nan)
        self.snapshots: dict[float, np.ndarray] = {}
        self._diagram_index = _lookup(self.diagram_times)
        self._mass_index = _lookup(self.mass_times)
        self._snapshot_set = set(self.snapshot_times.tolist())
        self.n_recorded = 0
        #: ``record(t, y)``: keep what is asked for at time ``t`` (h) from the state ``y``;
        #: ``record.block(times, ys)`` the same for many samples at once (rows of ``ys``).
        self.record = _Recorder(self._record_one, self._record_block)

    def _record_one(self, t: float, y: np.ndarray) -> None:
        # called at every sample (601 times in a 5 h paper run): slice assignments into the
        # preallocated rows, no temporaries
        self.n_recorded += 1
        i = self._diagram_index.get(t)
        if i is not None:
            row = surface_row(self.mesh, y)
            n_x = self.mesh.n_x
            self.diagram[i, :n_x] = row
            if self.mirror:
                self.diagram[i, n_x:] = row[::-1]
        i = self._mass_index.get(t)
        if i is not None:
            self.mass[i] = total_tracer(self.volumes, y) * (2 if self.mirror else 1)
        if t in self._snapshot_set:
            self.snapshots[t] = self._whole(cross_section(self.mesh, y))

    def _record_block(self, times, ys: np.ndarray) -> None:
        times = np.asarray(times, dtype=float).tolist()
        self.n_recorded += len(times)
        pairs = [(k, i) for k, t in enumerate(times)
                 if (i := self._diagram_index.get(t)) is not None]
        if pairs:
            rows, index = np.array(pairs).T
            surface = ys[rows, self.mesh.n_r - 1::self.mesh.n_r]
            n_x = self.mesh.n_x
            self.diagram[index, :n_x] = surface
            if self.mirror:
                self.diagram[index, n_x:] = surface[:, ::-1]
        pairs = [(k, i) for k, t in enumerate(times)
                 if (i := self._mass_index.get(t)) is not None]
        if pairs:
            rows, index = np.array(pairs).T
            self.mass[index] = total_tracers(self.volumes, ys[rows]) * (2 if self.mirror else 1)
        for k, t in enumerate(times):
            if t in self._snapshot_set:
                self.snapshots[t] = self._whole(cross_section(self.mesh, ys[k]))

    def _whole(self, a: np.ndarray) -> np.ndarray:
        """Complete a half-drum array (last axis x) with its mirror image."""
        return np.concatenate([a, a[..., ::-1]], axis=-1) if self.mirror else a

    def result(self, scene, grid: Grid, **run) -> Result:
        """The :class:`Result` of the recorded run, on the whole drum.

        Parameters
        ----------
        scene : Scene
        grid : Grid
        **run
            The other fields of :class:`Result`: ``solver`` and ``stats``.

        Returns
        -------
        Result
            With the cell centres, faces and volumes of the mesh (mirrored for a half drum)
            and what was recorded.
        """
        m = self.mesh
        x, x_faces, volumes = m.x_centres, m.x_faces, m.volumes
        if self.mirror:                    # the symmetry plane is the mesh's last face
            plane = 2 * m.x_faces[-1]
            x = np.concatenate([x, plane - x[::-1]])
            x_faces = np.concatenate([x_faces, plane - x_faces[-2::-1]])
            volumes = self._whole(volumes)
        return Result(x=x.copy(), r=m.r_centres.copy(), x_faces=x_faces.copy(),
                      r_faces=m.r_faces.copy(), volumes=volumes.copy(),
                      diagram_times=self.diagram_times, diagram=self.diagram,
                      snapshots=self.snapshots, mass_times=self.mass_times, mass=self.mass,
                      scene=scene, grid=grid, **run)

    @property
    def complete(self) -> bool:
        """Every requested sample was recorded."""
        return (self.n_recorded == self.times.size and not np.isnan(self.diagram).any()
                and not np.isnan(self.mass).any()
                and len(self.snapshots) == self.snapshot_times.size)


class _Recorder:
    """A callable ``record(t, y)`` that also offers ``record.block(times, ys)``."""

    __slots__ = ("block", "one")

    def __init__(self, one, block):
        self.one = one
        self.block = block

    def __call__(self, t: float, y: np.ndarray) -> None:
        self.one(t, y)


def _lookup(times: np.ndarray) -> dict:
    return dict(zip(np.asarray(times, dtype=float).tolist(), range(len(times))))


def surface_row(mesh: Mesh, y: np.ndarray) -> np.ndarray:
    """phi in the outermost cell row against x, shape (n_x,): what the camera sees."""
    return np.asarray(y)[mesh.n_r - 1::mesh.n_r]


def cross_section(mesh: Mesh, y: np.ndarray) -> np.ndarray:
    """The whole field phi(r, x), shape (n_r, n_x) (a copy)."""
    return mesh.unflatten(y).copy()


def total_tracer(volumes: np.ndarray, y: np.ndarray) -> float:
    """Total tracer int phi 2 pi r dr dx = sum V_c phi_c (mm^3).

    ``np.einsum``, no BLAS: OpenBLAS threads ``np.dot`` and ``@`` of vectors this long
    (one thread per core), and on a loaded machine every call waits for its woken thread:
    that made the default run several times slower (measured in
    validation/benchmark/README.md, section of 2026-12-16).
    """
    return float(np.einsum("i,i->", volumes, y))


#: numpy's einsum sums a row in one pass up to its iterator's buffer (8192 values); longer
#: rows of a 2-d einsum are summed in buffer-sized pieces, which rounds differently.
_ONE_PASS = 8192


def total_tracers(volumes: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """:func:`total_tracer` of every row of ``ys`` (k, n), bit for bit the same sums."""
    if ys.shape[1] <= _ONE_PASS:
        return np.einsum("ij,j->i", ys, volumes)
    return np.array([total_tracer(volumes, y) for y in ys])
