"""The fit-coverage row judges the shares it is given: it fails error bars that are too
narrow (the independent-pixel ones) or too wide, and passes a right error model's. The row
itself, on real replicates, runs in the quick validation suite (test_validate.py)."""

import pytest

from mol_drum.verification import coverage


def _summary(within1, within2):
    return {"all": {"n": 40, "within1": within1, "within2": within2,
                    "within1_independent": 0.5, "within2_independent": 0.8}}


@pytest.mark.parametrize("within1, within2, passed", [
    (0.70, 0.97, True),          # a right error model: 68 %, 95 %
    (0.48, 0.82, False),         # the independent-pixel sds of the same fits
    (0.90, 1.00, False),         # error bars much too wide
    (0.65, 0.85, False),         # 1 sd fine, the tails too heavy
])
def test_the_row_judges_the_shares(monkeypatch, within1, within2, passed):
    monkeypatch.setattr(coverage, "coverage_study",
                        lambda n, log=None: ([], _summary(within1, within2)))
    value, threshold, ok, detail = coverage.coverage_check(4)
    assert ok is passed and value == within1
    assert "60%-76% within 1 sd" in threshold and "4 JPEG camera-file replicates" in detail
