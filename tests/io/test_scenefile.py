import dataclasses
import tomllib
import warnings
from pathlib import Path

import pytest

from mol_drum import Diffusion, Geometry, Grid, Observe, Pulses, Scene, SurfaceFlow
from mol_drum.io.scenefile import (
    KEYS,
    TABLES,
    SceneFile,
    main,
    parse_scene_text,
    read_scene,
    read_scene_file,
    scene_file_text,
    scene_keys_markdown,
    write_scene_file,
)
from mol_drum.model.meta import ParameterError
from mol_drum.numerics.grid import DEFAULT_GRID
from mol_drum.numerics.integrators import DEFAULT_ATOL, DEFAULT_RTOL
from mol_drum.numerics.method import Solver

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "paper.toml"

AWKWARD = Scene(
    geometry=Geometry(r_inner=19.9, r_outer=40.1, length=345.0 + 1 / 7,
                      surface_thickness=1 / 3),
    flow=SurfaceFlow(A=(0.1 + 0.2, -1e-300, 1e8 / 3), B=(2 / 3,)),   # 1e8: MAX_SPEED
    diffusion=Diffusion(surface_axial=82.0, surface_radial=1e-7, inner_axial=1 / 3,
                        inner_radial=0.5, interface="arithmetic"),
    initial=Pulses(count=2, centres=(100 / 3, 300.0), width=7.25, edge=0.0),
    duration=1 / 7,
    observe=Observe(diagram_every=None, snapshots=(0.0, 1 / 14), mass=False),
)


@pytest.mark.parametrize("scene", [Scene.paper(), AWKWARD,
                                   Scene(observe=Observe(snapshots=())),
                                   Scene(flow=SurfaceFlow(A=(), B=()))],
                         ids=["paper", "awkward", "no-snapshots", "no-flow"])
def test_round_trip_is_exact(tmp_path, scene):
    path = tmp_path / "s.toml"
    scene.to_toml(path)
    back = Scene.from_toml(path)
    assert back == scene
    assert all(a.hex() == b.hex() for a, b in zip(back.flow.A, scene.flow.A))


def test_the_awkward_scene_changes_every_key():
    """So that its exact round trip above covers every key of a scene file."""
    from mol_drum.model import paths
    same = [k for k in KEYS if k not in ("name",) and k.split(".")[0] not in ("grid", "solver")
            and paths.get(AWKWARD, k) == paths.get(Scene.paper(), k)]
    assert same == []


def test_grid_solver_and_name_round_trip(tmp_path):
    path = write_scene_file(tmp_path / "s.toml", AWKWARD, Grid(11, 2, 3),
                            Solver(scheme="central", integrator="scipy-bdf", rtol=1 / 3e5,
                                   atol=1e-9), name='my "drum" ä')
    assert read_scene_file(path) == SceneFile(AWKWARD, Grid(11, 2, 3),
                                              Solver("central", "scipy-bdf", 1 / 3e5, 1e-9),
                                              'my "drum" ä')


def test_every_key_is_documented_with_a_unit_column():
    fields = {"name", "duration"} | {f"{t}.{f.name}" for t, cls in TABLES.items()
                                     for f in dataclasses.fields(cls)}
    assert set(KEYS) == fields
    text = scene_file_text(Scene.paper(), DEFAULT_GRID, Solver(), name="x")
    for key in fields:
        assert f"{key.split('.')[-1]} = " in text, key


def test_every_line_carries_its_unit():
    text = scene_file_text(Scene.paper(), DEFAULT_GRID, Solver())
    assert "length = 345.0  # mm," in text
    assert "surface_axial = 30.0  # mm^2/h," in text
    assert "A = [20.0, 6.0, 3.0, 1.5]  # mm/h," in text
    assert "diagram_every = 0.008333333333333333  # h," in text


def test_example_file_is_the_paper_scene():
    spec = read_scene_file(EXAMPLE)
    assert spec == SceneFile(Scene.paper(), DEFAULT_GRID, Solver(), "paper")


def test_solver_defaults_are_those_of_solve():
    assert (Solver().rtol, Solver().atol) == (DEFAULT_RTOL, DEFAULT_ATOL)


def test_missing_keys_take_defaults():
    spec = parse_scene_text("[diffusion]\nsurface_axial = 82\n")
    assert spec.scene == Scene(diffusion=Diffusion(surface_axial=82.0))
    assert spec.grid is None and spec.solver is None and spec.name is None
    assert parse_scene_text("[solver]\nscheme = 'central'\n").solver == Solver("central")


def test_diagram_false_means_no_diagram():
    assert parse_scene_text("[observe]\ndiagram_every = false").scene.observe.diagram_every \
        is None


def test_written_text_is_valid_toml_with_none_left_out():
    data = tomllib.loads(scene_file_text(Scene.paper()))
    assert "centres" not in data["initial"] and "snapshots" not in data["observe"]


def test_callable_initial_cannot_be_written(tmp_path):
    scene = Scene(initial=lambda r, x: 0 * x)
    with pytest.raises(ValueError, match="callable"):
        scene.to_toml(tmp_path / "s.toml")
    assert not (tmp_path / "s.toml").exists()


@pytest.mark.parametrize("text, key, allowed", [
    ("[diffusion]\nsurface_axial = -1.0", "diffusion.surface_axial", "0 <= surface_axial"),
    ("[diffusion]\nsurface_axial = '30'", "diffusion.surface_axial", "number"),
    ("[diffusion]\nsurface_axial = '30'", "diffusion.surface_axial", "[0, 1e+08]"),
    ("[diffusion]\nsurface_axial = 2e8", "diffusion.surface_axial", "<= 1e+08"),
    ("[diffusion]\ninterface = 'mean'", "diffusion.interface", "'arithmetic'"),
    ("[diffusion]\nsurface_axail = 30.0", "diffusion.surface_axail", "surface_axial"),
    ("[geometry]\nsurface_thickness = 25.0", "geometry.surface_thickness", "< r_outer"),
    ("[geometry]\nr_outer = 10", "geometry.r_outer", "r_outer > r_inner"),
    ("[flow]\nA = [1.0, 'x']", "flow.A", "array of numbers"),
    ("[flow]\nA = 3.0", "flow.A", "array of numbers"),
    ("[initial]\ncount = 2.5", "initial.count", "integer"),
    ("[initial]\ncentres = [1.0]", "initial.centres", "7 finite positions"),
    ("[initial]\ncentres = [400.0, 1, 2, 3, 4, 5, 6]", "initial.centres", "<= length"),
    ("[observe]\nmass = 1", "observe.mass", "true or false"),
    ("[observe]\nsnapshots = [6.0]", "observe.snapshots", "duration"),
    ("[observe]\ndiagram_every = 'often'", "observe.diagram_every", "or false"),
    ("[grid]\nnx = 0", "grid.nx", ">= 1"),
    ("[grid]\nnx = 1.5", "grid.nx", "integer"),
    ("[solver]\nscheme = 'fast'", "solver.scheme", "upwind"),
    ("[solver]\nrtol = 2.0", "solver.rtol", "0 < rtol < 1"),
    ("[solver]\nintegrator = 'expm'", "solver.integrator", "linear scheme"),
    ("[initial]\nwidth = 1e7", "initial.width", "1e+06"),
    ("duration = 0", "duration", "0 < duration"),
    ("duration = true", "duration", "number"),
    ("name = 3", "name", "string"),
    ("colour = 'blue'", "colour", "allowed at the top level"),
    ("geometry = 3", "geometry", "table"),
    ("[geometry\n", "TOML", "TOML"),
])
def test_bad_files_name_file_key_and_what_is_allowed(tmp_path, text, key, allowed):
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n")
    with pytest.raises(ValueError) as info:
        Scene.from_toml(path)
    message = str(info.value)
    assert str(path) in message and key in message and allowed in message, message


def test_missing_file_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="cannot read scene file"):
        read_scene_file(tmp_path / "nope.toml")


def test_a_scene_file_with_a_utf8_bom_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + "duration = 0.5\n".encode())
    assert read_scene_file(path).scene.duration == 0.5


def test_the_reader_is_read_scene_and_the_old_name_an_alias(tmp_path):
    path = write_scene_file(tmp_path / "s.toml", AWKWARD, Grid(11, 2, 3), Solver())
    assert read_scene_file is read_scene
    assert read_scene(path) == SceneFile(AWKWARD, Grid(11, 2, 3), Solver())


@pytest.mark.parametrize("tables, dropped", [((Grid(11, 2, 3), None), "[grid]"),
                                             ((None, Solver("central")), "[solver]")])
def test_from_toml_warns_that_it_drops_grid_and_solver(tmp_path, tables, dropped):
    path = write_scene_file(tmp_path / "s.toml", AWKWARD, *tables)
    with pytest.warns(UserWarning, match=rf"drops the file's \{dropped}.*read_scene"):
        assert Scene.from_toml(path) == AWKWARD
    write_scene_file(path, AWKWARD)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert Scene.from_toml(path) == AWKWARD


def test_bad_values_carry_the_file_key_not_the_wording(monkeypatch):
    """The key comes from the error's field: a message that starts with another word (or
    none) still names the right key."""
    with pytest.raises(ParameterError) as info:
        parse_scene_text("[geometry]\nr_outer = 10.0\n")
    assert info.value.key == "geometry.r_outer"

    def thick(self):
        raise ParameterError("the layer is too thick", "surface_thickness")

    monkeypatch.setattr(Geometry, "__post_init__", thick)
    with pytest.raises(ValueError, match=r"^f.toml: geometry.surface_thickness: the layer"):
        parse_scene_text("[geometry]\nlength = 300.0\n", source="f.toml")


def test_type_checks_do_not_read_annotations(monkeypatch):
    """The TOML type comes from the metadata kind; another spelling of the annotation
    (typing.Optional, a module prefix) changes nothing."""
    monkeypatch.setattr(Observe.__dataclass_fields__["diagram_every"], "type",
                        "typing.Optional[float]")
    monkeypatch.setattr(Geometry.__dataclass_fields__["length"], "type", "builtins.float")
    spec = parse_scene_text("[observe]\ndiagram_every = false\n[geometry]\nlength = 300\n")
    assert spec.scene.observe.diagram_every is None and spec.scene.geometry.length == 300.0
    with pytest.raises(ValueError, match="geometry.length: must be a number in mm"):
        parse_scene_text("[geometry]\nlength = 'long'\n")


def test_docs_scene_files_table_is_generated_and_up_to_date(tmp_path):
    """docs/scene-files.md is what the metadata says; regenerate it with
    ``python -m mol_drum.io.scenefile --markdown docs/scene-files.md``."""
    text = (ROOT / "docs" / "scene-files.md").read_text(encoding="utf-8")
    assert text == scene_keys_markdown(), "regenerate docs/scene-files.md"
    for key in KEYS:
        assert f"| `{key}` |" in text
    assert ("| `diffusion.surface_axial` | number | mm²/h | `30.0` | [0, 1e+08] | "
            "D_x^s, surface layer, axial |") in text
    assert "| `observe.diagram_every` | number or false | h |" in text
    assert main(["--markdown", str(tmp_path / "keys.md")]) == 0
    assert (tmp_path / "keys.md").read_text(encoding="utf-8") == text
