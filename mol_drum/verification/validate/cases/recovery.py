"""The inverse problem, end to end: fit the model to a synthetic camera diagram and compare
the parameters found with those that made it (:mod:`mol_drum.verification.inverse_recovery`),
and check that the fit's error bars cover the truth over replicate camera files
(:mod:`mol_drum.verification.coverage`; in the full suite also over camera-frame records
judged by the total error bars, :mod:`mol_drum.verification.camera_coverage`)."""

from __future__ import annotations

from ...camera_coverage import camera_coverage_check
from ...coverage import coverage_check
from ...inverse_recovery import recovery_check
from .context import Context, Row

__all__ = ["inverse_recovery", "fit_coverage", "COVERAGE_REPLICATES", "CAMERA_REPLICATES"]

#: Replicates of the coverage row: (quick, full). Each fit, its default polish on the default
#: solve's grid included, takes about 33 s on one core (4 fits: 137 s in the quick suite).
COVERAGE_REPLICATES = (4, 8)
#: Camera-realism replicates of the full suite's coverage row (each a fit and its nine
#: systematics refits: minutes, so not in the quick suite).
CAMERA_REPLICATES = 4


def inverse_recovery(ctx: Context) -> Row:
    """D, A_1..A_4, B_1..B_4 and the layer thickness recovered within the study's
    tolerances through blur, an affine intensity map and 5 % noise; chi^2/dof within 0.05."""
    value, threshold, passed, detail = recovery_check(quick=ctx.settings.quick)
    return Row("inverse-recovery", value, threshold, passed, detail)


def fit_coverage(ctx: Context) -> Row:
    """The share of fitted parameters within 1 and 2 reported sd of the truth over replicate
    JPEG camera files made by a code path separate from the fit's: 60-76 % and >= 90 %; in
    the full suite also the camera-realism variant (>= 90 % within 2 total sd, D's mean z
    within +-0.5, D within 1 %, the thickness within 0.05 mm), which must pass as well."""
    n = COVERAGE_REPLICATES[0 if ctx.settings.quick else 1]
    value, threshold, passed, detail = coverage_check(n)
    if not ctx.settings.quick:
        _, cam_threshold, cam_passed, cam_detail = camera_coverage_check(CAMERA_REPLICATES)
        threshold, detail = f"{threshold}; camera: {cam_threshold}", f"{detail}; {cam_detail}"
        passed = passed and cam_passed
    return Row("fit-coverage", value, threshold, passed, detail)
