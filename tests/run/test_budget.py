"""Runs that cannot fit in memory are refused before anything is allocated, naming the
parameter responsible (run/budget.py, D5)."""

import math
import time

import pytest

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.io.cli import main
from mol_drum.numerics.integrators import get_integrator
from mol_drum.run.budget import BASE_BYTES, available_memory, check_memory, estimate_memory

GIB = 2**30


@pytest.mark.parametrize("scene, grid, words", [
    (Scene(duration=5.0, observe=Observe(diagram_every=1e-9)), Grid(60, 4, 3),
     ["diagram_every = 1e-09", "5,000,000,001 rows"]),
    (Scene(duration=0.2, observe=Observe(snapshots=tuple(i * 1e-7 for i in range(10**6)))),
     Grid(600, 28, 21), ["observe.snapshots", "1,000,000 times"]),
    (Scene(duration=0.2), Grid(10**9, 1, 1), ["grid = 1000000000 x (1 + 1)"]),
    (Scene(duration=0.2), Grid(100000, 1000, 1000), ["grid = 100000 x (1000 + 1000)"]),
])
def test_a_run_that_cannot_fit_is_refused_at_once(scene, grid, words):
    start = time.perf_counter()
    with pytest.raises(ValueError, match="needs about") as info:
        solve(scene, grid, memory_limit=8 * GIB)
    assert time.perf_counter() - start < 2.0
    assert "8.0 GiB" in str(info.value) and all(w in str(info.value) for w in words)


def test_pulses_and_harmonics_are_counted_and_named():
    """initial.count and the flow's harmonics have no cap of their own: 3 x 10^6 pulses
    peaked above the estimate that left them out (measured in run/budget.py)."""
    from mol_drum import Pulses, SurfaceFlow

    grid = Grid(60, 4, 3)
    base = estimate_memory(Scene(duration=0.1), grid).total
    many = Scene(duration=0.1, initial=Pulses(count=2_500_000))
    assert estimate_memory(many, grid).total - base >= 23 * (2_500_000 - 7)
    with pytest.raises(ValueError, match=r"initial pulses, .* set by initial\.count = "
                                         r"2,500,000 pulses"):
        solve(many, grid, memory_limit=BASE_BYTES + 40 * 2**20)
    wide = Scene(duration=0.1, flow=SurfaceFlow(A=(20.0,) + (0.0,) * (400_000 - 1), B=(0.0,)))
    assert estimate_memory(wide, grid).total - base >= 117 * (400_001 - 8)
    with pytest.raises(ValueError, match=r"flow harmonics, .* set by flow\.A and flow\.B "
                                         r"\(400,001 harmonics\)"):
        solve(wide, grid, memory_limit=BASE_BYTES + 40 * 2**20)


def test_the_band_solver_is_charged_for_its_band():
    scene, grid = Scene.paper(), Grid(6000, 400, 300)
    band = estimate_memory(scene, grid, integrator=get_integrator("cvode-band"))
    gmres = estimate_memory(scene, grid)
    assert band.largest[0] == "band Jacobian" and "cvode-band" in band.largest[2]
    assert band.total > 10 * gmres.total


def test_half_drum_halves_the_unknowns():
    whole = estimate_memory(Scene.paper(), Grid(600, 28, 21)).parts["unknowns"][0]
    half = estimate_memory(Scene.paper(), Grid(600, 28, 21), half=True).parts["unknowns"][0]
    assert half * 2 == whole


def test_limit_defaults_to_the_available_memory_and_inf_turns_the_check_off(grid_xs):
    huge = estimate_memory(Scene.paper(), Grid(10**9, 1, 1))
    assert available_memory() is not None and available_memory() > 0
    with pytest.raises(ValueError, match="MemAvailable"):
        check_memory(huge)
    check_memory(huge, math.inf)
    with pytest.raises(ValueError, match="Python and its libraries"):
        check_memory(estimate_memory(Scene.paper(), grid_xs), BASE_BYTES / 2)
    with pytest.raises(ValueError, match="memory_limit"):
        solve(Scene(duration=0.1), grid_xs, memory_limit="8G")


def test_cli_prints_the_estimate_and_takes_a_limit(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = ["run", "--grid", "11,2,1", "--quiet", "--no-figures"]
    assert main([*args, "--out", "a", "--memory-limit", "4G"]) == 0
    assert "memory    estimated" in capsys.readouterr().out
    assert main(["run", "--grid", "2000,40,30", "--quiet", "--no-figures", "--out", "b",
                 "--memory-limit", "200M"]) == 2
    err = capsys.readouterr().err
    assert "memory_limit is 200.0 MiB" in err and "grid = 2000 x (40 + 30)" in err
    assert main([*args, "--out", "c", "--memory-limit", "lots"]) == 2
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()


def test_cli_reports_a_memory_error_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)

    def solve_(*args, **kwargs):
        raise MemoryError("Unable to allocate 763. MiB")

    monkeypatch.setattr("mol_drum.io.cli.solve", solve_)
    assert main(["run", "--grid", "11,2,1", "--quiet", "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of memory" in err and "763" in err


ROWS = "duration = 5.0\n[observe]\ndiagram_every = 0.0001\n"


def test_run_counts_its_figures_before_solving(tmp_path, monkeypatch, capsys):
    """The review's N4 case: 50,001 rows x 600 cells was accepted under 600M and peaked at
    3.4 GB in the figures; it is refused at once, naming the figure and --no-figures."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rows.toml").write_text(ROWS, encoding="utf-8")
    start = time.perf_counter()
    assert main(["run", "rows.toml", "--grid", "600,4,3", "--memory-limit", "600M",
                 "--quiet", "--out", "b3"]) == 2
    err = capsys.readouterr().err
    assert time.perf_counter() - start < 5 and "diagram figure" in err and "--no-figures" in err
    assert not (tmp_path / "b3").exists()


@pytest.mark.parametrize("figures", [True, False])
def test_figures_and_tables_are_counted(figures):
    scene = Scene(duration=1.0, observe=Observe(diagram_every=1e-4, snapshots=(0.5, 1.0)))
    est = estimate_memory(scene, Grid(300, 4, 3), outputs=True, figures=figures)
    assert ("diagram figure" in est.output) is figures
    assert est.output["tables and observables"][0] >= 2 * 8 * 10_001 * 300
    if figures:
        assert est.output["diagram figure"][0] >= 100 * 10_001 * 300
        assert est.output["cross-section figures"][0] >= 100 * 4 * 7 * 300


def test_each_integrator_states_its_memory():
    n, bw = 100_000, 50
    parts = {name: get_integrator(name).memory_bytes(n, bw)
             for name in ("cvode", "cvode-gmres", "cvode-band", "scipy-bdf", "expm")}
    assert parts["cvode"]["preconditioner"][0] == 40 * n
    assert parts["cvode-gmres"] == {} and parts["expm"] == {}
    assert parts["cvode-band"]["band Jacobian"][0] == 2 * 8 * (3 * bw + 1) * n
    assert "scipy-bdf" in parts["scipy-bdf"]["sparse LU"][1]


WRAPPER = """
import resource, subprocess, sys
p = subprocess.run(sys.argv[1:], capture_output=True, text=True)
print(p.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)
print(p.stdout)
"""


ROWS = "duration = 0.5\n[observe]\ndiagram_every = 0.0001\n"
#: reliability-3 R3-15: 20,000 snapshot times were estimated at 0.76 of the peak.
SNAPSHOTS = ("duration = 1.0\n[observe]\ndiagram_every = 0.01\nsnapshots = ["
             + ", ".join(repr(round(5e-5 * i, 6)) for i in range(1, 20001)) + "]\n")
#: 3 x 10^6 pulses peaked at 1.02 times the estimate that left the pulses out.
PULSES = "duration = 0.1\n[observe]\ndiagram_every = 0.01\n[initial]\ncount = 3000000\n"


@pytest.mark.slow
@pytest.mark.parametrize("text, grid, flags", [(ROWS, "300,4,3", []),
                                               (ROWS, "300,4,3", ["--no-figures"]),
                                               (SNAPSHOTS, "60,4,3", ["--no-figures"]),
                                               (PULSES, "60,4,3", ["--no-figures"])])
def test_estimate_holds_within_one_and_a_half_of_the_peak(tmp_path, text, grid, flags):
    """Peak RSS of a whole `run` in a child process (getrusage(RUSAGE_CHILDREN) of a wrapper
    that ran only it) <= the estimate <= 1.5 x the peak."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    scene = tmp_path / "rows.toml"
    scene.write_text(text, encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-c", WRAPPER, sys.executable, "-m", "mol_drum", "run", str(scene),
         "--grid", grid, "--quiet", "--memory-limit", "none", "--out",
         str(tmp_path / "o"), *flags], capture_output=True, text=True, cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, check=True).stdout
    rc, peak = map(int, out.split()[:2])
    value, unit = re.search(r"memory\s+estimated ([\d.]+) (MiB|GiB)", out).groups()
    estimate = float(value) * (2**30 if unit == "GiB" else 2**20)
    assert rc == 0
    assert peak <= estimate <= 1.5 * peak
