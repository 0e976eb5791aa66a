"""Where a fit starts: the paper-style estimates, the section's boundary for the thickness."""

import pytest

from mol_drum import Grid, Observe, solve
from mol_drum.analysis import CrossSection, Diagram, paper_estimates
from mol_drum.analysis.layers import estimate_thickness
from mol_drum.inverse.parameters import ParameterSpec
from mol_drum.inverse.start import start_scene
from mol_drum.verification.inverse_recovery import TRUTH

H = "geometry.surface_thickness"
FREE = ("diffusion.surface_axial", "flow.A[0]", H)


@pytest.fixture(scope="module")
def record():
    truth = TRUTH.replace(duration=1.5, observe=Observe(snapshots=(1.5,)))
    run = solve(truth, Grid(172, 8, 6), scheme="vanleer")
    return Diagram.from_result(run), CrossSection.from_result(run, 1.5)


def _start(record, start, section, bounds=None):
    diagram, _ = record
    scene = TRUTH.replace(**{H: 3.0, "diffusion.surface_axial": 20.0,
                             "diffusion.surface_radial": 20.0})
    spec = ParameterSpec.build(scene, FREE, {"diffusion.surface_radial":
                                             "diffusion.surface_axial"}, bounds)
    notes = []
    return start_scene(diagram, scene, spec, start, notes, section), notes


def test_a_free_thickness_starts_from_the_section_boundary(record):
    _, section = record
    read = estimate_thickness(section).thickness
    assert abs(read - TRUTH.geometry.surface_thickness) < 0.3
    with_section, _ = _start(record, "paper", section)
    alone, _ = _start(record, "paper", None)
    assert with_section.geometry.surface_thickness == pytest.approx(read)
    assert alone.geometry.surface_thickness == 3.0          # the scene's: no section
    # the velocities and D come from the diagram either way
    assert with_section.flow.A[0] == alone.flow.A[0]
    assert with_section.diffusion.surface_axial == alone.diffusion.surface_axial != 20.0


def test_the_estimates_already_made_are_a_start(record):
    diagram, section = record
    est = paper_estimates(diagram, section)
    scene, _ = _start(record, est, None)
    assert scene.geometry.surface_thickness == pytest.approx(est.thickness_section.thickness)
    assert scene.diffusion.surface_axial != 20.0


def test_a_boundary_outside_the_bounds_is_not_a_start(record):
    _, section = record
    scene, notes = _start(record, "paper", section, bounds={H: (2.0, 3.5)})
    assert scene.geometry.surface_thickness == 3.0
    assert any("outside the thickness bounds" in n for n in notes)
