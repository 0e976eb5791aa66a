"""Property tests of the command line (hypothesis): random argv fragments for every command
(run, scene, plot, sweep, fit, track, compare, movie,
study) never give a traceback. Each ends with
exit status 0 or 2 and, on 2, one line naming the problem; or reaches the command's work
(solve, the sweep's points, the fit, the tracking, drawing), which is replaced here by a
marker so that nothing is solved: everything before it is the input checking under test."""

import argparse
import contextlib
import io
import os
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mol_drum import Grid, Observe, Scene, solve
from mol_drum.__main__ import main
from mol_drum.io.export import write_run

#: Deterministic, small: the whole file runs in seconds.
FEW = settings(max_examples=30, deadline=None, derandomize=True, database=None,
               suppress_health_check=[HealthCheck.function_scoped_fixture,
                                      HealthCheck.too_slow])


class Reached(BaseException):
    """The command got past its input checks to its work (a BaseException, so that no
    handler of the command, nor a sweep's per-point guard, takes it for a failure)."""


def _reached(*args, **kwargs):
    raise Reached


#: Where each command's work starts (patched to raise Reached).
WORK = ["mol_drum.io.cli.solve", "mol_drum.io.plot.run_figures", "mol_drum.batch.sweeping.solve",
        "mol_drum.inverse.fitting.Forward", "mol_drum.analysis.cli.paper_estimates",
        "mol_drum.analysis.compare.compare", "mol_drum.io.movie.write_movie"]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A folder with a tiny run, a scene file, a diagram CSV, a PNG, a file and an empty
    folder: the paths the fragments name."""
    root = tmp_path_factory.mktemp("cli")
    run = solve(Scene(duration=0.1, observe=Observe(diagram_every=0.05)), Grid(10, 2, 1))
    write_run(run, root / "run1", figures=False)
    (root / "s.toml").write_text("duration = 0.1\n[observe]\ndiagram_every = 0.05\n")
    from mol_drum.inverse import camera_diagram
    truth = solve(Scene(duration=0.1, observe=Observe(diagram_every=0.05)), Grid(69, 3, 2))
    camera_diagram(truth, noise=0.02, seed=1).to_csv(root / "d.csv")
    from PIL import Image
    Image.fromarray(np.full((8, 12), 128, dtype="uint8")).save(root / "d.png")
    (root / "st.toml").write_text('free = ["D"]\n[[record]]\nname = "r1"\ndiagram = "d.csv"\n'
                                  'kind = "intensity"\nscene = "s.toml"\n')
    (root / "afile").write_text("x\n")
    (root / "empty").mkdir()
    return root


PATHS = ["run1", "s.toml", "d.csv", "d.png", "afile", "empty", "missing", "", ".",
         "afile/sub", "new_out", "run1/diagram.csv"]
NUMBERS = ["0", "-1", "1", "3", "1.5", "1e300", "-1e-300", "nan", "inf", "abc", "True", ""]
LISTS = ["60,4,3", "10,2,1", "0,0,0", "1,2", "a,b,c", "-1,4,3", "nan,1,1", "1e-6,1,1",
         "0,345", "0,1", "1,0", "0.5,10,0,100", "0,4,0,6", "none"]
VARY = ["diffusion.surface_axial=20,40", "diffusion.surface_axial=1:inf:3", "x=1:2:3", "=",
        "flow.A[0]=1:2:0", "initial.count=1.5,2", "diffusion.interface=harmonic,bogus",
        "geometry.surface_thickness=3.6,25", "diffusion.surface_axial=1:2:100000000000"]
WORDS = ["bogus", "--", "-x", "--bogus", "upwind", "cvode", "D", "A1", "h=D", "phi",
         "intensity", "luma", "fit", "none", "8G", "lots"]


def _options(command: str) -> list[str]:
    """The option strings of ``command``'s parser (``--dask`` left out: it starts a cluster)."""
    from mol_drum.analysis import compare
    from mol_drum.batch import cli as batch_cli
    from mol_drum.inverse import cli as inverse_cli
    from mol_drum.inverse import study_cli
    from mol_drum.io import cli as io_cli
    from mol_drum.io import movie
    full = io_cli._parser((movie.register, compare.register, batch_cli.register,
                           inverse_cli.register, study_cli.register))
    for action in full._actions:
        if isinstance(action, argparse._SubParsersAction):
            return sorted(o for a in action.choices[command]._actions for o in a.option_strings
                          if o not in ("-h", "--help", "--dask", "--dask-workers"))
    raise AssertionError("no subcommands")


#: A valid command line of each command: the property mutates it, so that most of each
#: example stays valid and the checks of the mutated part are reached.
VALID = {
    "run": ["run", "s.toml", "--grid", "10,2,1", "--out", "o1"],
    "scene": ["scene", "new.toml", "--force"],
    "plot": ["plot", "run1"],
    "sweep": ["sweep", "s.toml", "--vary", "diffusion.surface_axial=20,40", "--grid", "10,2,1",
              "--out", "o2"],
    "fit": ["fit", "d.csv", "--free", "D", "--out", "o3"],
    "track": ["track", "d.png", "--image", "--x-mm", "0,345", "--t-h", "0,1", "--out", "o4"],
    "compare": ["compare", "run1", "run1"],
    "movie": ["movie", "run1"],
    "study": ["study", "st.toml", "--out", "o5"],
}


def argv_of(command: str):
    """The valid command line with 1-3 mutations: an option set to a random value, a
    random fragment inserted, or a fragment dropped."""
    value = st.one_of(st.sampled_from(PATHS), st.sampled_from(NUMBERS),
                      st.sampled_from(LISTS), st.sampled_from(VARY), st.sampled_from(WORDS),
                      st.text(alphabet="ab,:=.-1 \xe9", max_size=6))
    fragment = st.one_of(st.sampled_from(_options(command)), value)
    base = VALID[command]
    mutation = st.one_of(
        st.tuples(st.just("set"), st.sampled_from(_options(command)), value),
        st.tuples(st.just("insert"), st.integers(1, len(base)), fragment),
        st.tuples(st.just("drop"), st.integers(1, len(base) - 1), st.none()))

    def apply(mutations):
        argv = list(base)
        for kind, where, what in mutations:
            if kind == "set":
                argv += [where, what]
            elif kind == "insert":
                argv.insert(min(where, len(argv)), what)
            elif len(argv) > 1:
                del argv[min(where, len(argv) - 1)]
        return argv

    return st.lists(mutation, min_size=1, max_size=3).map(apply)


def _run(argv, workspace):
    err = io.StringIO()
    with contextlib.ExitStack() as stack:
        for target in WORK:
            stack.enter_context(mock.patch(target, _reached))
        stack.enter_context(mock.patch("mol_drum.batch.cli.open_executor",
                                       lambda **k: contextlib.nullcontext(None)))
        stack.enter_context(contextlib.redirect_stderr(err))
        stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
        cwd = os.getcwd()
        os.chdir(workspace)
        try:
            rc = main(argv)
        except Reached:
            return "reached", ""
        except SystemExit as exc:       # argparse: usage and one error line, status 2
            rc = exc.code
        finally:
            os.chdir(cwd)
    return rc, err.getvalue()


def _check(argv, workspace):
    rc, err = _run(argv, workspace)
    if rc == "reached":
        return
    assert "Traceback" not in err, (argv, err)
    assert rc in (0, 2), (argv, rc, err)
    if rc == 2:
        errors = [line for line in err.splitlines() if "error:" in line]
        assert len(errors) == 1 and errors[0] == err.splitlines()[-1], (argv, err)


@pytest.mark.parametrize("command", ["run", "scene", "plot", "sweep", "fit", "track",
                                     "compare", "movie", "study"])
def test_random_arguments_never_give_a_traceback(command, workspace):
    @FEW
    @given(argv_of(command))
    def check(argv):
        _check(argv, workspace)

    check()


@pytest.mark.parametrize("command", sorted(VALID))
def test_valid_commands_reach_their_work(command, workspace):
    """The harness's control: the valid command lines are not refused, so the property
    above is not passing because everything is refused."""
    assert _run(VALID[command], workspace)[0] == ("reached" if command != "scene" else 0)
