"""The validation suite: the quick suite passes, and its checks fail when broken.

``quick_rows`` and ``quick_context`` are session fixtures (tests/verification/conftest.py).
"""

import csv
import dataclasses
import sys
import types

import pytest
import scipy.sparse as sp

from mol_drum import SCHEMES
from mol_drum.verification import validate
from mol_drum.verification.validate import CHECKS, QUICK, Context, Row, run
from mol_drum.verification.validate.cases import FigureData
from mol_drum.verification.validate.figures import FIGURES

pytestmark = pytest.mark.slow      # the quick validation suite, shared by the module


def test_registry_has_every_scheme_and_case():
    for scheme in SCHEMES:
        for case in ("conservation", "agreement", "mms", "symmetry", "boundedness"):
            assert f"{case}[{scheme}]" in CHECKS
    for name in ("analytic-axial[mol]", "analytic-radial[baseline]", "paper-vortices",
                 "diffusion-readback", "baseline-drift-order[equal-spacing]",
                 "baseline-drift-order[unequal-spacing]"):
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


def test_informational_rows_print_info(quick_rows):
    """Rows whose threshold is no criterion are INFO; the bounded schemes' rows are judged."""
    info = {n for n, r in quick_rows.items() if r.info}
    unbounded = {f"boundedness[{s}]" for s, sc in SCHEMES.items() if not sc.bounded}
    assert info == unbounded | {"baseline-drift-order[unequal-spacing]"}
    assert {quick_rows[n].result for n in info} == {"INFO"}
    table = validate.format_table([quick_rows["boundedness[central]"],
                                   quick_rows["boundedness[upwind]"]])
    assert "INFO" in table.splitlines()[2] and "PASS" in table.splitlines()[4]
    assert Row("x", 1.0, "<= 0", False).result == "FAIL"


def test_figures_draw_from_the_typed_data(quick_context, quick_rows):
    """Every figure is drawn from the data the quick suite left (without saving it), and a
    misspelt figure field fails loudly instead of losing a figure."""
    from matplotlib.figure import Figure

    for name, draw in FIGURES.items():
        fig = draw(quick_context.figures)
        assert isinstance(fig, Figure) and fig.axes, name
        assert draw(FigureData()) is None, name
    with pytest.raises(AttributeError):
        quick_context.figures.readbak = None


def _perturbed(change):
    """A quick Context whose every method-of-lines operator has A -> change(A)."""
    def hook(op):
        return dataclasses.replace(op, A=change(op.A).tocsr())
    return Context(QUICK, operator_hook=hook)


def test_conservation_fails_for_a_leaky_operator():
    """A sink of 1e-6 per hour (A - 1e-6 I) is invisible in the solution but not in the tracer."""
    ctx = _perturbed(lambda A: A - 1e-6 * sp.identity(A.shape[0], format="csr"))
    rows, _ = run(QUICK, ["conservation[upwind]", "agreement[upwind]"], context=ctx)
    by = {r.name: r for r in rows}
    assert not by["conservation[upwind]"].passed, by["conservation[upwind]"]
    assert by["conservation[upwind]"].value > 1e-7
    assert by["agreement[upwind]"].passed      # the sink is far too small to be seen there


def test_agreement_fails_for_an_inconsistent_operator():
    """A 30 % too fast (but conservative) operator: conservation cannot see it, agreement does."""
    rows, _ = run(QUICK, ["conservation[upwind]", "agreement[upwind]"],
                  context=_perturbed(lambda A: 1.3 * A))
    by = {r.name: r for r in rows}
    assert by["conservation[upwind]"].passed
    assert not by["agreement[upwind]"].passed, by["agreement[upwind]"]


def test_mms_fails_for_an_inconsistent_operator():
    rows, _ = run(QUICK, ["mms[central]"], context=_perturbed(lambda A: 1.05 * A))
    assert not rows[0].passed, rows[0]


def test_analytic_mode_fails_for_an_inconsistent_operator():
    """The hook reaches the expm runs too: 5 % too fast a decay is far from order 2."""
    rows, _ = run(QUICK, ["analytic-axial[mol]"], context=_perturbed(lambda A: 1.05 * A))
    assert not rows[0].passed, rows[0]


def test_context_must_match_the_mode():
    with pytest.raises(ValueError, match="quick mode"):
        run(validate.FULL, ["paper-vortices"], context=Context(QUICK))


class _NoPyplot(types.ModuleType):
    def __getattr__(self, name):
        raise AssertionError(f"the validation figures used pyplot.{name}")


def _no_use(*args, **kwargs):
    raise AssertionError("the validation figures called matplotlib.use")


def test_main_writes_report_and_figures_without_pyplot(tmp_path, capsys, monkeypatch):
    """report.csv and the PNGs; pyplot and matplotlib.use are never touched (both are
    replaced by tripwires, so a figure that reaches for either fails)."""
    import matplotlib

    tripwire = _NoPyplot("matplotlib.pyplot")
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", tripwire)
    monkeypatch.setattr(matplotlib, "pyplot", tripwire, raising=False)
    monkeypatch.setattr(matplotlib, "use", _no_use)
    code = validate.main(["--quick", "--only", "paper-vortices", "diffusion-readback",
                          "--out", str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    assert "paper-vortices" in out and "2/2 checks passed" in out
    with open(tmp_path / "report.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == ["paper-vortices", "diffusion-readback"]
    assert all(r["passed"] == "True" and r["result"] == "PASS" for r in rows)
    assert (tmp_path / "paper_checks.png").stat().st_size > 1000
    assert (tmp_path / "diffusion_readback.png").stat().st_size > 1000


def test_main_exit_status_is_1_on_a_failure_only(monkeypatch, capsys):
    monkeypatch.setitem(CHECKS, "fails", lambda ctx: Row("fails", 1.0, "<= 0", False))
    monkeypatch.setitem(CHECKS, "reports", lambda ctx: Row("reports", 1.0, "info", True,
                                                           info=True))
    assert validate.main(["--quick", "--only", "reports"]) == 0
    out = capsys.readouterr().out
    assert "INFO" in out and "1 row: 0/0 checks passed, 1 informational" in out
    assert validate.main(["--quick", "--only", "reports", "fails"]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "0/1 checks passed, 1 informational" in out


def test_unknown_check_is_a_usage_error():
    with pytest.raises(SystemExit):
        validate.main(["--quick", "--only", "no-such-check"])


def test_boundedness_tells_a_scheme_excursion_from_integration_error(monkeypatch):
    """kappa's overshoot on top-hats is the scheme's own: declared bounded, it must FAIL,
    because the excursion does not fall when the tolerances do (mc's does: it passes)."""
    import dataclasses

    from mol_drum.numerics import schemes
    from mol_drum.verification.stress import integration_error_check

    monkeypatch.setitem(schemes.SCHEMES, "kappa",
                        dataclasses.replace(schemes.SCHEMES["kappa"], bounded=True))
    rows, _ = run(QUICK, ["boundedness[kappa]"])
    assert not rows[0].passed and "with tolerances / 100" in rows[0].detail, rows[0]
    # the criterion itself: an excursion that falls 10x passes, one that stays does not
    assert integration_error_check(1e-5, lambda f: (-1e-5 / f, 1.0))[0]
    assert not integration_error_check(1e-5, lambda f: (-0.5e-5, 1.0))[0]
