"""A nested model variant the data reject (likelihood ratio, p < REJECT_P) is left out of the
systematic spread; one they do not reject, one with more freedom, a blur probe, other data or
no chi^2 stay."""

import math

import pytest
from scipy.stats import chi2

from mol_drum.inverse.systematics import JUDGED, REJECT_P, refit_variants

VALUES = {"D": 33.0, "h": 3.9}
STDERR = {"D": 0.14, "h": 0.017}
BASE = (9000.0, 612, 1.0)       # the fit: chi^2, fitted values (with 599 row factors), T
REFITS = {  # values, stderr, (chi^2, fitted values, T) of each refit
    "exposure": ({"D": 34.37, "h": 3.82}, STDERR, (14000.0, 13, 1.0)),    # row factors off
    "blur+": ({"D": 32.93, "h": 3.907}, STDERR, (9040.0, 611, 1.0)),      # a probe: kept
    "inner-diffusion": ({"D": 33.01, "h": 3.9}, STDERR, (8990.0, 613, 1.0)),   # one more
}


def _task(name):
    got, errs, stats = REFITS[name]
    return dict(got), dict(errs), True, True, stats


def _run(base=BASE, judged=JUDGED):
    return refit_variants(VALUES, STDERR, {n: n for n in REFITS}, [], _task, base=base,
                          judged=judged)


def test_a_variant_the_data_reject_is_left_out():
    out = _run()
    assert all(math.isnan(v) for v in out.shifts["exposure"].values())
    assert out.shifts["blur+"]["D"] == pytest.approx(-0.07)     # not judged, whatever its chi^2
    assert "blur+" not in JUDGED and "exposure" in JUDGED
    assert out.systematic["D"] == pytest.approx(math.sqrt((0.07 ** 2 + 0.01 ** 2) / 2))
    note = next(n for n in out.notes if n.startswith("exposure is rejected"))
    assert "599 fewer fitted values" in note and "D by 9.79 sd" in note


def test_only_nested_camera_variants_with_a_chi2_are_judged():
    assert out_kept(_run(judged=())) and out_kept(_run(base=None))
    gone = dict(REFITS)
    REFITS["exposure"] = (gone["exposure"][0], STDERR, None)     # a refit without chi^2
    try:
        assert out_kept(_run())
    finally:
        REFITS.update(gone)


def out_kept(out):
    return out.shifts["exposure"]["D"] == pytest.approx(1.37) and not any(
        "rejected" in n for n in out.notes)


def test_the_temperature_of_correlated_pixels_softens_the_test():
    """A chi^2 rise of 30 for 2 fixed values: rejected with white noise (p = 3e-7), kept when
    the pixels' correlation makes T = 10 (ratio 3, p = 0.22)."""
    REFITS["illumination"] = ({"D": 33.1, "h": 3.9}, STDERR, (9030.0, 610, 1.0))
    try:
        assert math.isnan(_run().shifts["illumination"]["D"])
        assert chi2.sf(30.0, 2) < REJECT_P < chi2.sf(3.0, 2)
        kept = _run(base=(9000.0, 612, 10.0))
        assert kept.shifts["illumination"]["D"] == pytest.approx(0.1)
    finally:
        del REFITS["illumination"]
