"""The inverse problem, end to end: fit the model to a synthetic camera diagram and compare
the parameters found with those that made it (:mod:`mol_drum.verification.inverse_recovery`)."""

from __future__ import annotations

from ...inverse_recovery import recovery_check
from .context import Context, Row

__all__ = ["inverse_recovery"]


def inverse_recovery(ctx: Context) -> Row:
    """D, A_1..A_4, B_1..B_4 and the layer thickness recovered within the study's
    tolerances through blur, an affine intensity map and 5 % noise; chi^2/dof within 0.05."""
    value, threshold, passed, detail = recovery_check(quick=ctx.settings.quick)
    return Row("inverse-recovery", value, threshold, passed, detail)
