"""Callable scaling laws through a study folder: study.json records the law's qualified
name and declared formula; load_study finds an importable one again (and checks that it
gives the saved values), and says clearly when it cannot: never a silent wrong value."""

import json
import sys

import numpy as np
import pytest
from test_study import A0, FREE, GRID, OMEGAS, H, make_record

from mol_drum.inverse import fit_study
from mol_drum.inverse.study_map import Law, resolve_law
from mol_drum.inverse.study_result import load_study


def rate_law(base, factors):
    """A1 = base x omega, as a module-level function (importable by its name)."""
    return base * factors["omega"]


@pytest.fixture(scope="module")
def records():
    return [make_record(w, seed) for w, seed in zip(OMEGAS, (1, 2))]


@pytest.fixture(scope="module")
def named(records):
    return fit_study(records, free=FREE, shared=(H,), scale={A0: (rate_law, "base * omega")},
                     grid=GRID, polish=None)


@pytest.fixture(scope="module")
def anonymous(records):
    return fit_study(records, free=FREE, shared=(H,), scale={A0: lambda b, f: b * f["omega"]},
                     grid=GRID, polish=None)


def test_the_folder_records_the_law_and_load_finds_it_again(tmp_path, named):
    ref = f"{__name__}:rate_law"
    assert named.laws[A0] == {"factor": None, "law": "callable", "exponent": None,
                              "callable": ref, "formula": "base * omega", "importable": True}
    assert f"law {ref} = base * omega" in named.summary()
    named.save(tmp_path / "s")
    info = json.loads((tmp_path / "s" / "study.json").read_text())
    assert info["laws"][A0]["callable"] == ref
    assert info["diagnostics"]["declared"]["scale"][A0]["formula"] == "base * omega"
    back = load_study(tmp_path / "s")
    assert back.law_functions[A0].function is rate_law
    assert back.warnings == named.warnings
    x, y = back.figure().axes[0].lines[-1].get_data()      # the law drawn again
    np.testing.assert_allclose(y, back.values[A0] * np.array(OMEGAS))


def test_a_lambda_is_not_restored_and_says_so(tmp_path, anonymous):
    assert anonymous.laws[A0]["importable"] is False
    assert "<lambda>" in anonymous.laws[A0]["callable"]
    anonymous.save(tmp_path / "s")
    with pytest.warns(UserWarning, match=r"law of flow.A\[0\] .* is not restored: a lambda"):
        back = load_study(tmp_path / "s")
    assert back.values == anonymous.values and back.stderr == anonymous.stderr
    assert back.law_functions == {}
    assert any("cannot be evaluated again" in w for w in back.warnings)
    assert "not restored" in back.figure().axes[0].get_title()
    with pytest.raises(ValueError, match="cannot be evaluated again, so the study cannot be "
                                         "refitted"):
        back.systematics()
    # the user can give it back, and it is checked against the saved values
    again = load_study(tmp_path / "s", laws={A0: lambda b, f: b * f["omega"]})
    assert set(again.law_functions) == {A0}
    with pytest.raises(ValueError, match="not the law that was fitted"):
        load_study(tmp_path / "s", laws={A0: lambda b, f: b * f["omega"] ** 0.5})
    with pytest.raises(ValueError, match="not a callable law"):
        load_study(tmp_path / "s", laws={H: rate_law})


def test_a_changed_function_of_the_same_name_is_refused(tmp_path, named, monkeypatch):
    named.save(tmp_path / "s")
    monkeypatch.setattr(sys.modules[__name__], "rate_law",
                        lambda base, factors: base * factors["omega"] ** 0.5)
    with pytest.warns(UserWarning, match="not the law that was fitted; not restored"):
        back = load_study(tmp_path / "s")
    assert back.law_functions == {}
    assert back.values == named.values


def test_resolve_and_bad_laws():
    assert resolve_law(f"{__name__}:rate_law") is rate_law
    assert resolve_law("json:dumps") is json.dumps
    assert resolve_law("no_such_module_here:f") is None
    assert resolve_law(f"{__name__}:<lambda>") is None
    assert Law(rate_law).importable and not Law(lambda b, f: b).importable
    with pytest.raises(ValueError, match="callable"):
        Law(3.0)
    with pytest.raises(ValueError, match="formula must be text"):
        Law(rate_law, 2)
