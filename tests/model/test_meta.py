"""The one table of parameter metadata (model/meta.py): complete on every field, and read by
the validation, the figure titles, the fit's bounds and steps and the CLI aliases."""

import dataclasses
import importlib
import math
from types import MappingProxyType

import pytest

from mol_drum import Diffusion, Geometry, Scene
from mol_drum.inverse import cli as inverse_cli
from mol_drum.inverse.cli import ALIASES
from mol_drum.inverse.parameters import ParameterSpec, default_bounds, default_step
from mol_drum.io.scenefile import (
    TABLES,
    SceneFile,
    parse_scene_text,
    scene_file_text,
    scene_keys_markdown,
)
from mol_drum.model.differences import describe
from mol_drum.model.meta import (
    KINDS,
    ParameterError,
    Range,
    axis_label,
    info_of,
    param_info,
    scene_params,
    validate,
)

UNITS = {"", "mm", "h", "mm/h", "mm^2/h"}


def _all_fields():
    yield from ((f, "") for f in dataclasses.fields(SceneFile) if f.name == "name")
    yield from ((f, "") for f in dataclasses.fields(Scene) if f.name == "duration")
    for table, cls in TABLES.items():
        yield from ((f, table + ".") for f in dataclasses.fields(cls))


@pytest.mark.parametrize("field, prefix", list(_all_fields()),
                         ids=[p + f.name for f, p in _all_fields()])
def test_every_parameter_field_has_complete_metadata(field, prefix):
    info = info_of(field, prefix)         # TypeError for a field declared without param()
    assert info.kind in KINDS
    assert info.unit in UNITS
    assert info.meaning and info.label and isinstance(info.bounds, Range)
    if info.default is not None:
        assert info.check(info.default) == info.default
    if prefix.rstrip(".") in ("", "geometry", "flow", "diffusion", "initial", "observe") \
            and info.numeric and info.path != "name":
        assert info.fit_step is not None, f"{info.path} has no fit step"


def test_a_field_without_metadata_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Bare:
        x: float = 1.0

    with pytest.raises(TypeError, match="no parameter metadata"):
        validate(Bare())


def test_scene_paths_reach_the_metadata():
    assert param_info("flow.A[2]").path == "flow.A"
    assert param_info("duration").unit == "h"
    assert param_info("diffusion.surface_axial").axis_label == "D_x^s (mm²/h)"
    assert axis_label("flow.A[2]") == "A[2] (mm/h)"
    assert axis_label("initial.count") == "pulses"
    with pytest.raises(ValueError, match="unknown parameter path"):
        param_info("diffusion.bogus")
    with pytest.raises(ValueError, match="unknown parameter path"):
        param_info("diffusion.surface_axial[0]")


def _patch(monkeypatch, cls, name, **changes):
    """Replace entries of one field's metadata for the duration of a test."""
    f = cls.__dataclass_fields__[name]
    monkeypatch.setattr(f, "metadata", MappingProxyType({**f.metadata, **changes}))


def test_validation_and_the_reader_read_the_bounds(monkeypatch):
    _patch(monkeypatch, Diffusion, "surface_axial", bounds=Range(0.0, 100.0))
    assert Diffusion(surface_axial=100.0).surface_axial == 100.0
    with pytest.raises(ValueError, match=r"surface_axial = 150.0 is out of range.*100"):
        Diffusion(surface_axial=150.0)
    with pytest.raises(ValueError, match=r"f.toml: diffusion.surface_axial: .*<= 100"):
        parse_scene_text("[diffusion]\nsurface_axial = 150.0\n", source="f.toml")
    assert "| `diffusion.surface_axial` | number | mm²/h | `30.0` | [0, 100] |" \
        in scene_keys_markdown()
    assert "surface_axial = 30.0  # mm^2/h, D_x^s, surface layer, axial; allowed: [0, 100]" \
        in scene_file_text(Scene())


def test_titles_follow_the_label(monkeypatch):
    scene = Scene().replace(**{"geometry.surface_thickness": 5.0})
    assert describe(scene) == "surface layer 5 mm"
    _patch(monkeypatch, Geometry, "surface_thickness", title="h = {} mm")
    assert describe(scene) == "h = 5 mm"
    _patch(monkeypatch, Diffusion, "inner_axial", label="D_in", unit="mm^2/h")
    assert describe(Scene().replace(**{"diffusion.inner_axial": 2.0})) == "D_in = 2 mm²/h"


def test_fit_steps_and_bounds_follow_the_metadata(monkeypatch):
    scene = Scene()
    assert default_step("flow.A[0]", 20.0) == 0.2
    assert default_step("diffusion.surface_axial", 30.0) == pytest.approx(0.6)
    assert default_step("diffusion.surface_axial", 1.0) == 0.1
    assert default_bounds(scene, "geometry.surface_thickness") == pytest.approx((0.4, 19.6))
    assert default_bounds(scene, "diffusion.surface_axial") == (0.0, math.inf)
    _patch(monkeypatch, Diffusion, "surface_axial", fit_step=(0.0, 0.5),
           fit_bounds=(1.0, 200.0))
    spec = ParameterSpec.build(scene, ("diffusion.surface_axial",))
    assert spec.steps.tolist() == [0.5]
    assert (spec.lower.tolist(), spec.upper.tolist()) == ([1.0], [200.0])
    _patch(monkeypatch, Diffusion, "surface_axial", fit_bounds=None)
    assert default_bounds(scene, "diffusion.surface_axial") == (0.0, 1e8)   # validity range


def test_cli_aliases_are_the_metadata_aliases(monkeypatch):
    assert ALIASES["D"] == "diffusion.surface_axial"
    assert ALIASES["h"] == "geometry.surface_thickness"
    assert {a: param_info(p).alias for a, p in ALIASES.items()} == {a: a for a in ALIASES}
    assert len(ALIASES) == sum(1 for i in scene_params() if i.alias) == 8
    _patch(monkeypatch, Geometry, "length", alias="L")
    try:
        assert importlib.reload(inverse_cli).ALIASES["L"] == "geometry.length"
    finally:
        monkeypatch.undo()
        importlib.reload(inverse_cli)


def test_errors_carry_the_field_they_are_about():
    cases = [(lambda: Geometry(r_inner=50.0), "r_outer"),
             (lambda: Geometry(surface_thickness=30.0), "surface_thickness"),
             (lambda: Diffusion(interface="geometric"), "interface"),
             (lambda: Scene(duration=0.001), "observe.diagram_every"),
             (lambda: Scene(duration=-1.0), "duration")]
    for make, key in cases:
        with pytest.raises(ParameterError) as info:
            make()
        assert info.value.key == key
