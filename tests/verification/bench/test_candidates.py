"""The default method's curve is always among the candidates, and tolerances compare as read."""

from mol_drum.verification.bench.candidates import (
    SOLVE_DEFAULTS,
    candidates,
    is_method,
    ladder_grid,
    with_defaults,
)


def test_the_default_curve_is_added_once():
    d = SOLVE_DEFAULTS
    other = candidates([-2], [1e-4], integrators=["scipy-bdf"], schemes=["upwind"],
                       include_baseline=False)
    added = with_defaults(other, [-2, -1])
    assert added[:len(other)] == other
    new = added[len(other):]
    assert [x.grid for x in new] == [ladder_grid(-2), ladder_grid(-1)]
    assert all((x.scheme, x.integrator, x.rtol, x.atol)
               == (d["scheme"], d["integrator"], d["rtol"], d["atol"]) for x in new)
    assert with_defaults(added, [-2, -1]) == added


def test_is_method_reads_rows_as_written_to_csv():
    d = {"scheme": "vanleer", "integrator": "cvode", "rtol": 1e-3}
    row = {"family": "mol", "scheme": "vanleer", "integrator": "cvode", "rtol": "0.001"}
    assert is_method(row, d)
    assert not is_method({**row, "rtol": 1e-4}, d)
    assert not is_method({**row, "rtol": None}, d)
    assert not is_method({**row, "family": "baseline"}, d)
