"""SIGINT and SIGTERM at start-up, during the solve, while writing and during the swap leave
either the previous run intact or nothing (or, once the swap is done, the new run), never a
hidden leftover; the exit status is 130 (SIGINT) or 143 (SIGTERM) with a one-line message.

The runs are real subprocesses on an 11 x (2 + 1) grid. A signal at a given moment is sent by
the process to itself from a wrapper around the step in question, so the moment is exact."""

import shutil
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow      # every test starts and signals a child process

ARGS = ["run", "s.toml", "--grid", "11,2,1", "--quiet", "--no-figures", "--out", "r"]

#: Runs mol_drum's command line with a self-signal at one moment: argv = SIGNAL MOMENT ARGS...
DRIVER = """
import os, signal, sys
sig, moment, args = getattr(signal, sys.argv[1], None), sys.argv[2], sys.argv[3:]
import mol_drum.io.cli as cli, mol_drum.io.export as export, mol_drum.io.runfolder as rf

def kill():
    os.kill(os.getpid(), sig)

if moment == "solve":
    real_solve = cli.solve
    def solve(*a, **k):
        class P:
            n = 0
            def update(self, t, t_end):
                P.n += 1
                if P.n == 3:
                    kill()
            def close(self):
                pass
        k["progress"] = P()
        return real_solve(*a, **k)
    cli.solve = solve
elif moment == "writing":
    real_csv = export.write_csv_files
    def write_csv(*a, **k):
        out = real_csv(*a, **k)
        kill()
        return out
    export.write_csv_files = write_csv
elif moment == "swap":
    real_swap = rf._swap_in
    def swap_in(*a, **k):
        kill()
        return real_swap(*a, **k)
    rf._swap_in = swap_in
sys.exit(cli.main(args))
"""


def run(tmp_path, child, *argv, driver=True):
    """The driver (or the command line) in a child process whose signals are at their
    default action whatever the shell that started pytest did (the ``child`` fixture)."""
    cmd = [sys.executable, "-c", DRIVER, *argv] if driver else \
        [sys.executable, "-m", "mol_drum", *argv]
    return subprocess.run(cmd, cwd=tmp_path, capture_output=True, timeout=60, **child)


@pytest.fixture
def scene(tmp_path):
    (tmp_path / "s.toml").write_text("duration = 0.2\n[observe]\ndiagram_every = 0.05\n")
    return tmp_path


@pytest.fixture(scope="module")
def previous_run(tmp_path_factory, grid_xs):
    """A finished run of the same scene, made once in this process."""
    from mol_drum import Observe, Scene, solve
    from mol_drum.io.export import write_run

    folder = tmp_path_factory.mktemp("previous") / "r"
    scene = Scene(duration=0.2, observe=Observe(diagram_every=0.05))
    write_run(solve(scene, grid_xs), folder, figures=False)
    return folder


def listing(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
@pytest.mark.parametrize("moment", ["solve", "writing"])
@pytest.mark.parametrize("previous", [False, True])
def test_interruption_leaves_the_previous_run_or_nothing(scene, previous_run, child, sig, code,
                                                        moment, previous):
    if previous:
        shutil.copytree(previous_run, scene / "r")
        before = {n: (scene / "r" / n).read_bytes() for n in listing(scene / "r")}
    proc = run(scene, child, sig, moment, *ARGS, *(["--force"] if previous else []))
    assert proc.returncode == code, proc.stderr
    assert "nothing written" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    if previous:
        assert listing(scene) == ["r", "s.toml"]
        assert {n: (scene / "r" / n).read_bytes() for n in listing(scene / "r")} == before
    else:
        assert listing(scene) == ["s.toml"]


@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
@pytest.mark.parametrize("previous", [False, True])
def test_a_signal_during_the_swap_waits_for_it(scene, previous_run, child, sig, code,
                                              previous):
    if previous:
        shutil.copytree(previous_run, scene / "r")
        before = (scene / "r" / "run.json").read_text()
    proc = run(scene, child, sig, "swap", *ARGS, *(["--force"] if previous else []))
    assert proc.returncode == code, proc.stderr
    assert "written to r" in proc.stderr and "Traceback" not in proc.stderr
    assert listing(scene) == ["r", "s.toml"] and (scene / "r" / "run.json").is_file()
    if previous:
        assert (scene / "r" / "run.json").read_text() != before     # the new run


#: ``python -m mol_drum ARGS...`` with a signal sent while scikit-sundae is being imported.
STARTUP = """
import os, runpy, signal, sys
SIG = getattr(signal, sys.argv[1])

class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "sksundae":
            sys.meta_path.remove(self)
            os.kill(os.getpid(), SIG)
        return None

sys.meta_path.insert(0, Interrupt())
sys.argv = ["mol_drum", *sys.argv[2:]]
runpy.run_module("mol_drum", run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("sig, code, word", [("SIGINT", 130, "interrupted"),
                                             ("SIGTERM", 143, "terminated")])
def test_a_signal_during_the_imports_at_start_up(scene, child, sig, code, word):
    proc = subprocess.run([sys.executable, "-c", STARTUP, sig, *ARGS], cwd=scene,
                          capture_output=True, timeout=60, **child)
    assert proc.returncode == code, proc.stderr
    assert proc.stderr == f"mol_drum: {word}; nothing written\n"
    assert listing(scene) == ["s.toml"]
