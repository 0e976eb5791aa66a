"""A reference's change under refinement, from two stored references."""

import numpy as np
import pytest

from mol_drum.verification.bench.reference import reference_change


def _stored(scale, meta):
    # the diagram on finer x-cells than the observation grid of the field, as stored
    return {"diagram": scale * np.ones((4, 10)), "diagram_x_edges": np.linspace(0.0, 10.0, 11),
            "field_obs": 2 * scale * np.ones((3, 5)), "obs_r_edges": np.array([1.0, 2, 3, 4]),
            "obs_x_edges": np.linspace(0.0, 10.0, 6), "meta": meta}


def test_reference_change_is_the_relative_error_of_the_coarser_one():
    meta = {"grid": {"nx": 5}, "n": 15, "wall_s": 1.0, "scheme": "vanleer", "rtol": 1e-5}
    fine = _stored(1.0, meta)
    change = reference_change(_stored(1.1, meta), fine)
    assert change["change_diagram"] == pytest.approx(0.1)
    assert change["change_field"] == pytest.approx(0.1)
    assert change["verify_n"] == 15 and change["verify_scheme"] == "vanleer"
    same = reference_change(fine, fine)
    assert same["change_diagram"] == same["change_field"] == 0.0
