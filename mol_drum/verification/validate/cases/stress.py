"""The stability stress rows: every scheme and the baseline on the extreme scenes of
:mod:`mol_drum.verification.stress`."""

from __future__ import annotations

from ....numerics.schemes import SCHEMES
from ... import stress as st
from .context import Context, Row

__all__ = ["stress", "stress_methods", "STRESS_NAMES"]

#: The stress cases, by name (the same names in both modes).
STRESS_NAMES = [c.name for c in st.stress_cases(quick=True)]


def stress_methods(case: st.StressCase, full: bool) -> list:
    """The schemes (and "baseline") a stress row runs: all, except that the full mode's
    10^6-unknown grid runs only upwind and vanleer (and never the baseline)."""
    schemes = ["upwind", "vanleer"] if case.name == "largest-grid" and full else list(SCHEMES)
    return schemes + (["baseline"] if case.run_baseline else [])


def stress(ctx: Context, case: str) -> Row:
    """A stability stress case for every scheme and the baseline; passes if every run does."""
    c = {k.name: k for k in st.stress_cases(quick=ctx.settings.quick)}[case]
    runs = [ctx.stress_run(c, m) for m in stress_methods(c, full=not ctx.settings.quick)]
    parts = []
    for r in runs:
        if r["error"]:
            parts.append(f"{r['method']}: {r['error']}")
        else:
            tight = r.get("excursion_tight")
            parts.append(f"{r['method']} phi [{r['phi_min']:.3g}, {r['phi_max']:.3g}]"
                         + ("" if tight is None else
                            f" ({tight:.2g} with tolerances / {st.TIGHTEN:g})")
                         + f" drift {r['drift']:.2g} {r['steps']} steps {r['wall_s']:.2f} s")
    mol = [r for r in runs if r["method"] != "baseline" and not r["error"]]
    value = max((r["drift"] for r in mol), default=float("nan"))
    return Row(f"stress[{case}]", value,
               f"MOL drift <= {st.DRIFT_BOUND:g}, bounded to {st.BOUND_SLACK:g} atol "
               f"or an excursion that falls {st.TIGHTEN_GAIN:g}x with the tolerances",
               all(r["passed"] for r in runs),
               f"{c.what}; n = {c.grid.n}: " + "; ".join(parts))
