"""Dotted parameter paths: Scene.replace, the fit's free and the sweep's vary."""

import pytest

from mol_drum import Diffusion, Geometry, Pulses, Scene, SurfaceFlow
from mol_drum.model import paths


def test_dotted_replace_changes_exactly_the_named_fields():
    s = Scene.paper()
    t = s.replace(**{"diffusion.surface_axial": 82, "geometry.surface_thickness": 5,
                     "flow.A[0]": 25.0, "flow.A[3]": -1, "duration": 2})
    assert t.diffusion == Diffusion(surface_axial=82.0)
    assert t.geometry == Geometry(surface_thickness=5.0)
    assert t.flow == SurfaceFlow(A=(25.0, 6.0, 3.0, -1.0))
    assert t.duration == 2.0
    assert (t.initial, t.observe) == (s.initial, s.observe)
    assert s == Scene.paper()                      # the original is untouched


@pytest.mark.parametrize("path", paths.paths(Scene.paper()))
def test_get_then_replace_round_trips_every_path(path):
    s = Scene.paper()
    assert s.replace(**{path: paths.get(s, path)}) == s


def test_whole_tuple_and_whole_part():
    s = Scene.paper().replace(**{"flow.B": (1.0, 2.0)}, geometry=Geometry(length=200.0))
    assert s.flow.B == (1.0, 2.0) and s.geometry.length == 200.0
    assert paths.get(s, "flow.B[1]") == 2.0


def test_numeric_paths_are_what_a_fit_can_free():
    free = paths.numeric_paths(Scene.paper())
    assert "diffusion.surface_axial" in free and "flow.A" in free and "flow.A[2]" in free
    assert "diffusion.interface" not in free and "observe.mass" not in free


@pytest.mark.parametrize("path, match", [
    ("diffusion.foo", "unknown parameter path 'diffusion.foo'; allowed: .*diffusion.surface_axial"),
    ("nothing", "unknown parameter path"),
    ("geometry.length[0]", "index 0 is out of range: geometry.length has 0 entries"),
    ("flow.A[9]", "index 9 is out of range: flow.A has 4 entries"),
    ("flow..A", "not of the form"),
    (3, "not of the form"),
])
def test_bad_paths_are_refused_naming_them(path, match):
    with pytest.raises(ValueError, match=match):
        Scene.paper().replace(**{path: 1.0}) if isinstance(path, str) \
            else paths.get(Scene.paper(), path)


def test_values_are_validated_by_the_parameter_class():
    with pytest.raises(ValueError, match="surface_axial"):
        Scene.paper().replace(**{"diffusion.surface_axial": -1})


def test_initial_paths_exist_only_for_pulses():
    s = Scene(initial=lambda r, x: 0 * x)
    assert not any(p.startswith("initial.") for p in paths.paths(s))
    with pytest.raises(ValueError, match="unknown parameter path 'initial.width'"):
        s.replace(**{"initial.width": 3})
    assert Scene.paper().replace(**{"initial.width": 3}).initial == Pulses(width=3.0)


def test_every_part_has_replace():
    assert Geometry().replace(length=100).length == 100.0
    assert SurfaceFlow().replace(B=(1,)).B == (1.0,)
    with pytest.raises(ValueError, match="length"):
        Geometry().replace(length=-1)
