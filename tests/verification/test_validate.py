"""The validation suite (issue 3): the quick suite passes, and its checks fail when broken."""

import csv
import dataclasses
import importlib

import pytest

from mol_drum import SCHEMES
from mol_drum.verification import validate
from mol_drum.verification.validate import CHECKS, QUICK, run


@pytest.fixture(scope="module")
def quick_rows():
    rows, _ = run(QUICK)
    return {r.name: r for r in rows}


def test_registry_has_every_scheme_and_case():
    for scheme in SCHEMES:
        for case in ("conservation", "agreement", "mms", "symmetry", "boundedness"):
            assert f"{case}[{scheme}]" in CHECKS
    for name in ("analytic-axial[mol]", "analytic-radial[baseline]", "paper-vortices",
                 "diffusion-readback", "conservation[baseline]"):
        assert name in CHECKS


@pytest.mark.parametrize("name", list(CHECKS))
def test_quick_suite_check_passes(quick_rows, name):
    row = quick_rows[name]
    assert row.passed, f"{row.name}: {row.value} vs {row.threshold}: {row.detail}"


def test_expected_orders_are_measured(quick_rows):
    """The figures themselves, not only PASS: upwind MMS above 1, central near 2."""
    assert quick_rows["mms[central]"].value == pytest.approx(2, abs=0.2)
    assert quick_rows["mms[upwind]"].value > 0.8
    assert quick_rows["analytic-axial[mol]"].value == pytest.approx(2, abs=0.1)
    assert quick_rows["conservation[upwind]"].value < 1e-13


def _perturbed(monkeypatch, change):
    """Make every assembled operator A -> change(A), in solve and in the MMS case."""
    operator = importlib.import_module("mol_drum.numerics.operator")
    original = operator.assemble

    def assemble(mesh, scene, scheme="upwind"):
        op = original(mesh, scene, scheme)
        return dataclasses.replace(op, A=change(op.A).tocsr())

    for module in ("mol_drum.numerics.operator", "mol_drum.run.solve", "mol_drum.verification.validate.cases"):
        monkeypatch.setattr(importlib.import_module(module), "assemble", assemble)


def test_conservation_fails_for_a_leaky_operator(monkeypatch):
    """A sink of 1e-6 per hour (A - 1e-6 I) is invisible in the solution but not in the tracer."""
    import scipy.sparse as sp
    _perturbed(monkeypatch, lambda A: A - 1e-6 * sp.identity(A.shape[0], format="csr"))
    rows, _ = run(QUICK, ["conservation[upwind]", "agreement[upwind]"])
    by = {r.name: r for r in rows}
    assert not by["conservation[upwind]"].passed, by["conservation[upwind]"]
    assert by["conservation[upwind]"].value > 1e-7
    assert by["agreement[upwind]"].passed      # the sink is far too small to be seen there


def test_agreement_fails_for_an_inconsistent_operator(monkeypatch):
    """A 30 % too fast (but conservative) operator: conservation cannot see it, agreement does."""
    _perturbed(monkeypatch, lambda A: 1.3 * A)
    rows, _ = run(QUICK, ["conservation[upwind]", "agreement[upwind]"])
    by = {r.name: r for r in rows}
    assert by["conservation[upwind]"].passed
    assert not by["agreement[upwind]"].passed, by["agreement[upwind]"]


def test_mms_fails_for_an_inconsistent_operator(monkeypatch):
    _perturbed(monkeypatch, lambda A: 1.05 * A)
    rows, _ = run(QUICK, ["mms[central]"])
    assert not rows[0].passed, rows[0]


def test_main_writes_report_and_figures(tmp_path, capsys):
    code = validate.main(["--quick", "--only", "paper-vortices", "diffusion-readback",
                          "--out", str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    assert "paper-vortices" in out and "2/2 checks passed" in out
    with open(tmp_path / "report.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == ["paper-vortices", "diffusion-readback"]
    assert all(r["passed"] == "True" for r in rows)
    assert (tmp_path / "paper_checks.png").stat().st_size > 1000
    assert (tmp_path / "diffusion_readback.png").stat().st_size > 1000


def test_main_exit_status_is_1_on_a_failure(monkeypatch, capsys):
    _perturbed(monkeypatch, lambda A: 1.05 * A)
    assert validate.main(["--quick", "--only", "mms[central]"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_unknown_check_is_a_usage_error():
    with pytest.raises(SystemExit):
        validate.main(["--quick", "--only", "no-such-check"])
