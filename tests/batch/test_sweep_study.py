"""A sweep as a study: observables from one registry, ties as in a fit, figures against the
varied parameter with units."""

import numpy as np
import pytest

from mol_drum import Grid, Scene, sweep
from mol_drum.analysis import observables as ob

GRID = Grid(23, 4, 2)
SCENE = Scene(duration=0.2)


def radial_d(result):
    """What a tie must make equal to the varied D_x^s (picklable)."""
    return {"radial": result.scene.diffusion.surface_radial,
            "axial": result.scene.diffusion.surface_axial}


def test_adding_an_observable_is_one_registry_entry(monkeypatch):
    monkeypatch.setattr(ob, "OBSERVABLES", dict(ob.OBSERVABLES))

    @ob.observable("last_row_mean", "mean phi of the last diagram row", needs="diagram")
    def last_row_mean(result):
        return float(result.diagram[-1].mean())

    s = sweep(SCENE, {"diffusion.surface_axial": [20.0, 40.0]}, GRID, measure="result")
    assert list(s.observed) == list(ob.OBSERVABLES)
    expected = [float(r.diagram[-1].mean()) for r in s.results]
    np.testing.assert_array_equal(s.observed["last_row_mean"], expected)
    assert "last_row_mean" in s.table()[0]


def test_registry_is_what_the_sweep_records():
    s = sweep(SCENE, {"diffusion.surface_axial": [20.0]}, GRID)
    assert list(s.observed) == list(ob.OBSERVABLES)
    assert {n for n, o in ob.OBSERVABLES.items() if o.cost} == {"wall_s", "cpu_s",
                                                                "tracer_drift", "steps"}


def test_observe_is_a_deprecated_alias_of_measure():
    with pytest.warns(DeprecationWarning, match="measure"):
        s = sweep(SCENE, {"diffusion.surface_axial": [20.0]}, GRID, observe=radial_d)
    assert s.values[0]["axial"] == 20.0
    with pytest.raises(ValueError, match="measure"):
        sweep(SCENE, {"diffusion.surface_axial": [20.0]}, GRID, measure=radial_d,
              observe=radial_d)


def test_tie_keeps_a_path_equal_to_the_varied_one():
    tie = {"diffusion.surface_radial": "diffusion.surface_axial"}
    s = sweep(SCENE, {"diffusion.surface_axial": [20.0, 35.0]}, GRID, tie=tie,
              measure=radial_d)
    assert [v["radial"] for v in s.values] == [20.0, 35.0] and s.tie == tie
    untied = sweep(SCENE, {"diffusion.surface_axial": [20.0, 35.0]}, GRID, measure=radial_d)
    assert [v["radial"] for v in untied.values] == [SCENE.diffusion.surface_radial] * 2


@pytest.mark.parametrize("tie, word", [
    ({"diffusion.surface_axial": "diffusion.surface_radial"}, "varied and tied"),
    ({"diffusion.nope": "diffusion.surface_axial"}, "nope"),
    ({"diffusion.interface": "diffusion.surface_axial"}, "not a numeric"),
    (["diffusion.surface_radial"], "tie must be a dict"),
    ({"diffusion.surface_radial": "diffusion.inner_axial",
      "diffusion.inner_axial": "diffusion.surface_radial"}, "a target and a source"),
    ({"diffusion.inner_axial": "diffusion.inner_axial"}, "tied to itself"),
    ({"geometry.surface_thickness": "diffusion.surface_axial"},
     "with the ties applied, .*surface_thickness"),
])
def test_bad_tie_is_refused(tie, word):
    with pytest.raises(ValueError, match=word):
        sweep(SCENE, {"diffusion.surface_axial": [20.0]}, GRID, tie=tie)


def test_zipped_sweep_plots_against_the_varied_parameter_with_units():
    thick = [2.5, 3.0, 3.6]
    s = sweep(SCENE, {"geometry.surface_thickness": thick,
                      "diffusion.surface_axial": [30.0, 25.0, 20.0]}, GRID, zip=True)
    fig = s.plot()
    titles = {ax.get_ylabel() for ax in fig.axes if ax.get_visible()}
    assert not {"wall_s", "cpu_s", "steps"} & {t.split(" ")[0] for t in titles}
    assert not any(t.startswith("tracer_drift") for t in titles)
    assert "washout_half_time_h (h)" in titles
    for ax in fig.axes:
        if ax.get_visible():
            assert ax.get_xlabel() == "geometry.surface_thickness (mm)"
            np.testing.assert_array_equal(ax.lines[0].get_xdata(), thick)
    assert s.axis_path() == "geometry.surface_thickness"


def test_heat_map_ticks_are_rounded_and_labelled():
    s = sweep(SCENE, {"diffusion.surface_axial": [21.194712, 30.0],
                      "geometry.surface_thickness": [3.0, 3.6]}, GRID)
    ax = s.plot(["surface_mixing"]).axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["21.19", "30"]
    assert ax.get_ylabel() == "diffusion.surface_axial (mm²/h)"
