"""A real ``dask scheduler`` and ``dask worker``, started as separate processes on loopback:
mol_drum tunes the workers it connects to (mol_drum/batch/dask.py) and a sweep on them gives
the serial answer bit for bit."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from mol_drum import Grid, Scene  # noqa: E402
from mol_drum.batch import open_executor, sweep  # noqa: E402
from mol_drum.batch.dask import TICK_S, local_cluster, tune_workers  # noqa: E402

pytestmark = pytest.mark.slow


def _dask_cli():
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


def _worker_state(dask_worker):
    tick = dask_worker.periodic_callbacks.get("tick")
    return {"profile": "profile" in dask_worker.periodic_callbacks,
            "tick_ms": None if tick is None else tick.callback_time}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(address, processes): one scheduler and one worker process (2 single-threaded
    workers) on 127.0.0.1 with random ports."""
    tmp = tmp_path_factory.mktemp("dask")
    info = tmp / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    cli = _dask_cli()
    procs = [subprocess.Popen(cli + ["scheduler", "--host", "127.0.0.1", "--port", "0",
                                     "--no-dashboard", "--scheduler-file", str(info)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() or not info.read_text().strip():
            if time.monotonic() > deadline or procs[0].poll() is not None:
                pytest.fail("dask scheduler did not start")
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        procs.append(subprocess.Popen(
            cli + ["worker", address, "--nworkers", "2", "--nthreads", "1", "--host",
                   "127.0.0.1", "--no-dashboard"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_sweep_on_separate_scheduler_and_workers_equals_serial(cluster):
    scene = Scene(duration=0.5)
    vary = {"diffusion.surface_axial": [20.0, 40.0], "geometry.surface_thickness": [3.0, 4.0]}
    grid = Grid(60, 4, 3)
    serial = sweep(scene, vary, grid)
    with distributed.Client(cluster) as client:
        before = client.run(_worker_state)
    assert all(s["profile"] for s in before.values()), "workers start with dask's defaults"
    with open_executor(dask=cluster) as executor:
        remote = sweep(scene, vary, grid, executor=executor)
    for name in serial.observed:
        if name in ("wall_s", "cpu_s"):
            continue
        np.testing.assert_array_equal(remote.observed[name], serial.observed[name])
    assert not remote.errors
    with distributed.Client(cluster) as client:
        after = client.run(_worker_state)
    assert len(after) == 2
    assert all(not s["profile"] and s["tick_ms"] == 1e3 * TICK_S for s in after.values())


def test_local_cluster_workers_start_tuned():
    tuned = {"profile": False, "tick_ms": 1e3 * TICK_S}
    with local_cluster(1) as lc, distributed.Client(lc) as client:
        assert list(client.run(_worker_state).values()) == [tuned]
        tune_workers(client)            # registering the plugin as well changes nothing
        assert list(client.run(_worker_state).values()) == [tuned]


def _faults_per_mib():
    """Minor page faults per allocation of a fresh 1 MiB array (about 256 when every such
    array is a new mmap, about 0 from the heap)."""
    import resource

    keep = np.ones(1 << 17)          # warm: the heap has grown once
    del keep
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(40):
        a = np.ones(1 << 17)
        del a
    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 40


def test_tuned_workers_allocate_from_the_heap(cluster):
    """dask's MALLOC_TRIM_THRESHOLD_ makes every array above 128 KiB a fresh mmap (about
    2x the CPU of a solve); the plugin puts them back on the heap."""
    with distributed.Client(cluster) as client:
        client.register_plugin(distributed.diagnostics.plugin.WorkerPlugin(),
                               name="mol_drum-solver-worker")   # an earlier test's plugin off
        client.restart()
        client.wait_for_workers(2, timeout=60)
        untuned = client.run(_faults_per_mib)
        tune_workers(client)
        tuned = client.run(_faults_per_mib)
    assert all(f > 100 for f in untuned.values()), untuned
    assert all(f < 10 for f in tuned.values()), tuned


def test_local_cluster_workers_allocate_from_the_heap():
    with local_cluster(1) as lc, distributed.Client(lc) as client:
        assert all(f < 10 for f in client.run(_faults_per_mib).values())
