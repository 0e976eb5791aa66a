"""Every ``python -m mol_drum.bench`` command the READMEs show still parses as written."""

import shlex
from pathlib import Path

import pytest

from mol_drum.verification.bench import cli

DOCUMENTED = [
    ("", "run"), ("--quick", "run"), ("--quick --out /tmp/bq", "run"), ("--max-run-s 40", "run"),
    ("--out validation/benchmark/blas1 --only baseline 'upwind / cvode' 'vanleer / scipy-bdf' "
     "--rtols 1e-3 1e-4 --max-run-s 40", "run"),
    ("--out o --reference r.npz --only kappa 'vanleer / cvode' baseline --rtols 1e-3 1e-4 "
     "--max-run-s 20 --baseline-max-s 300", "run"),
    ("rescore", "rescore"),
    ("rescore --out validation/benchmark/blas1 --reference validation/benchmark/reference.npz",
     "rescore"),
    ("reference", "reference"),
    ("reference --scheme vanleer --level 3 --rtol 1e-5 --verify-with ref2.npz", "reference"),
    ("scaling", "scaling"), ("scaling --max-run-s 60", "scaling"), ("scaling --quick", "scaling"),
    ("profile --nx 690", "profile"),
    ("profile --scheme vanleer --integrator scipy-bdf --nx 690 --rtol 1e-3", "profile"),
    ("defaults", "defaults"),
]


@pytest.mark.parametrize("line, command", DOCUMENTED)
def test_documented_commands_parse(line, command):
    assert cli.parser().parse_args(cli.with_command(shlex.split(line))).command == command


def test_run_is_the_default_command():
    assert cli.with_command([]) == ["run"]
    assert cli.with_command(["--quick"]) == ["run", "--quick"]
    assert cli.with_command(["scaling", "--quick"]) == ["scaling", "--quick"]
    assert cli.with_command(["--help"]) == ["--help"]
    args = cli.parser().parse_args(cli.with_command(["--quick", "--levels", "-2"]))
    assert (args.command, args.quick, args.levels, args.out) == ("run", True, [-2],
                                                                 Path("validation/benchmark"))


def test_an_option_of_another_command_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["scaling", "--nx", "690"])
    assert e.value.code == 2 and "--nx" in capsys.readouterr().err
