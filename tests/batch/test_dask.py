"""dask.distributed as the engine: a LocalCluster (started once: ~10 s) gives the serial answer.

Without dask (the ``dask`` extra, also in ``test``) the module is skipped, not a collection
error that stops the whole run; CI installs the extra, so there it runs.
"""

import os

import pytest

from mol_drum import Scene
from mol_drum.batch import map_ordered, open_executor, sweep

distributed = pytest.importorskip("distributed")


def _square(x):
    if x == 3:
        raise ValueError("three is not allowed")
    return x * x


@pytest.fixture(scope="module")
def dask_executor():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        yield client.get_executor(pure=False)


def _without_wall_time(s):
    return repr([{k: v for k, v in row.items() if k not in ("wall_s", "cpu_s")}
                 for row in s.values])


@pytest.mark.slow
def test_dask_sweep_equals_serial_bitwise(dask_executor, grid_s):
    scene, grid = Scene(duration=0.5), grid_s
    vary = {"diffusion.surface_axial": [20.0, 40.0],
            "geometry.surface_thickness": [2.5, 3.6, 5.0]}
    serial = sweep(scene, vary, grid)
    parallel = sweep(scene, vary, grid, executor=dask_executor)
    assert not parallel.errors and len(parallel) == 6
    assert _without_wall_time(parallel) == _without_wall_time(serial)


@pytest.mark.slow
def test_dask_failure_is_a_record(dask_executor):
    got = map_ordered(_square, range(5), dask_executor)
    assert [o.value for o in got] == [0, 1, 4, None, 16]
    assert got[3].error.type == "ValueError"


def test_open_executor_without_dask_names_the_extra(monkeypatch):
    import builtins
    real = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name.split(".")[0] in ("distributed", "dask"):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(ValueError, match=r'pip install "mol_drum\[dask\]"'):
        with open_executor(dask="local"):
            pass


@pytest.mark.slow
def test_cli_with_dask_local(tmp_path, capsys):
    from mol_drum.batch.cli import main
    out = tmp_path / "sw"
    assert main(["--vary", "diffusion.surface_axial=20,40", "--grid", "40,3,2",
                 "--dask", "local", "--dask-workers", "1", "--quiet", "--out", str(out)]) == 0
    assert "2/2 points done, 0 failed" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text().count("\n") == 3


def _die_once(item):
    """Kill the worker process the first time item 2 is run (a marker file remembers)."""
    import os
    x, marker = item
    if x == 2 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return x + 100


@pytest.mark.slow
def test_dask_reruns_the_task_of_a_lost_worker(dask_executor, tmp_path):
    items = [(x, str(tmp_path / "died")) for x in range(4)]
    got = map_ordered(_die_once, items, dask_executor)
    assert (tmp_path / "died").exists()                  # a worker really died
    assert [o.value for o in got] == [100, 101, 102, 103]


def test_tune_malloc_stops_fresh_mmaps_per_array(tmp_path):
    """Under dask's MALLOC_TRIM_THRESHOLD_ a 1 MiB array costs ~256 page faults each time;
    after tune_malloc it comes from the heap (mol_drum/batch/dask.py)."""
    import subprocess
    import sys

    if not sys.platform.startswith("linux"):
        pytest.skip("glibc's mallopt")
    code = (
        "import resource, sys, numpy as np\n"
        "from mol_drum.batch.malloc import tune_malloc\n"
        "def faults():\n"
        "    b = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "    for _ in range(40):\n"
        "        a = np.ones(1 << 17); del a\n"
        "    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - b) / 40\n"
        "before = faults()\n"
        "ok = tune_malloc()\n"
        "print(before, ok, faults())\n")
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    before, ok, after = float(out[0]), out[1] == "True", float(out[2])
    assert ok
    assert before > 100 and after < 10, (before, after)
