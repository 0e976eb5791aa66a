from mol_drum import Scene
from mol_drum.model.differences import describe, differences


def test_differences_by_dotted_path():
    paper = Scene.paper()
    other = paper.replace(**{"flow.A[0]": 25.0, "geometry.surface_thickness": 5.0,
                             "observe.mass": False})
    assert differences(paper, other) == {"geometry.surface_thickness": (3.6, 5.0),
                                         "flow.A": ((20.0, 6.0, 3.0, 1.5),
                                                    (25.0, 6.0, 3.0, 1.5)),
                                         "observe.mass": (True, False)}
    assert "observe.mass" not in differences(paper, other, physical_only=True)
    assert differences(paper, paper) == {}


def test_a_function_initial_condition_is_compared_whole():
    paper = Scene.paper()
    odd = paper.replace(initial=lambda r, x: 0 * x)
    assert list(differences(paper, odd)) == ["initial"]
    assert describe(odd) == "initial: function"


def test_describe_names_physics_not_the_solver():
    paper = Scene.paper()
    assert describe(paper) == "paper scene"
    d = paper.replace(**{"diffusion.surface_axial": 82.0, "diffusion.surface_radial": 82.0,
                         "geometry.surface_thickness": 5.0, "observe.mass": False})
    assert describe(d) == "D = 82 mm²/h, surface layer 5 mm"
    assert describe(paper.replace(**{"diffusion.surface_axial": 82.0})) == \
        "D_x^s = 82 mm²/h"
    assert describe(d, parts=("geometry", "flow")) == "surface layer 5 mm"
    assert describe(paper.replace(**{"diffusion.surface_axial": 82.0}),
                    parts=("geometry", "flow")) == "paper geometry and flow"
    many = paper.replace(**{"geometry.r_inner": 19.0, "geometry.length": 300.0,
                            "flow.B[0]": 1.0, "initial.width": 4.0, "initial.edge": 0.2,
                            "duration": 2.0})
    assert describe(many).endswith("+2 more")
