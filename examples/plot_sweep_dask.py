"""
A sweep on a dask cluster
=========================

The points of a sweep are independent; mol_drum hands them to any
``concurrent.futures.Executor``. With dask.distributed (``pip install "mol_drum[dask]"``) the
executor is the client's. Here the cluster is a :class:`~distributed.LocalCluster` of two
single-threaded worker processes on this machine; on a real cluster, pass the scheduler's
address to ``Client`` instead (docs/sweeps.md). The numbers are bit for bit those of a
serial sweep. The ``__main__`` guard is needed because dask starts its workers as fresh
Python processes, which import this script again.
"""

from distributed import Client, LocalCluster

from mol_drum import Grid, Scene, sweep

scene = Scene.paper().replace(duration=1.0)
vary = {"diffusion.surface_axial": [20.0, 30.0, 40.0, 50.0]}

if __name__ == "__main__":
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        study = sweep(scene, vary, Grid(120, 6, 4), executor=client.get_executor(pure=False))
    serial = sweep(scene, vary, Grid(120, 6, 4))
    print(study)
    print("equal to the serial sweep:",
          all(a == b for a, b in zip(study.observed["surface_mixing"],
                                     serial.observed["surface_mixing"])))
    fig = study.plot(["surface_mixing", "washout_half_time_h"])   # one line plot each
