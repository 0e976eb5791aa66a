"""A half of the record that does not determine a parameter leaves it out of the spread."""

import math

import pytest

from mol_drum.inverse.systematics import SUBSET_MAX_WIDENING, refit_variants

VALUES = {"D": 33.0, "A1": 21.0}
STDERR = {"D": 0.12, "A1": 0.02}
REFITS = {   # what each variant's refit gave: values, stderr (the camera record's left half)
    "left-half": ({"D": 33.27, "A1": 717.8}, {"D": 0.13, "A1": 177.0}),
    "exposure": ({"D": 33.40, "A1": 21.1}, {"D": 0.12, "A1": 0.02}),
}


def _task(name):
    got, errs = REFITS[name]
    return dict(got), dict(errs), True, True, None


def test_a_half_that_does_not_determine_a_parameter_is_left_out():
    out = refit_variants(VALUES, STDERR, {n: n for n in REFITS}, [], _task,
                         subsets=("left-half",))
    assert math.isnan(out.shifts["left-half"]["A1"])
    # A1's spread is the exposure variant's alone, not the half's 697 mm/h
    assert out.systematic["A1"] == pytest.approx(0.1)
    assert out.largest["A1"][0] == "exposure"
    # D is determined by the half (sd 0.13 against 0.12): its shift stays, less its noise
    expected = math.sqrt(0.27 ** 2 - (0.13 ** 2 - 0.12 ** 2))
    assert out.shifts["left-half"]["D"] == pytest.approx(expected)
    assert any("left-half does not determine A1" in n for n in out.notes)


def test_the_same_widening_outside_a_subset_counts():
    # a variant that refits all the data is never dropped, whatever its sd
    out = refit_variants(VALUES, STDERR, {n: n for n in REFITS}, [], _task, subsets=())
    assert out.shifts["left-half"]["A1"] == pytest.approx(696.8)
    assert SUBSET_MAX_WIDENING * STDERR["A1"] < REFITS["left-half"][1]["A1"]
