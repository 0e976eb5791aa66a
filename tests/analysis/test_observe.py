"""The camera's observation maps (interpolation + blur), shared by compare and the fit."""

import numpy as np
import pytest

from mol_drum import Observe, Scene, solve
from mol_drum.analysis import observe
from mol_drum.analysis.compare import compare
from mol_drum.analysis.cross_section import CrossSection
from mol_drum.analysis.diagram import Diagram


@pytest.fixture(scope="module")
def run(grid_s):
    return solve(Scene(duration=0.5, observe=Observe(diagram_every=0.05, snapshots=(0.5,))),
                 grid_s)


def test_on_the_run_own_lattice_without_blur_the_map_is_the_identity(run):
    d = Diagram.from_result(run)
    assert np.allclose(observe.seen(run, d).values, run.diagram, rtol=0, atol=1e-14)
    cs = CrossSection.from_result(run)
    assert np.allclose(observe.seen(run, cs).values, cs.values, rtol=0, atol=1e-14)


def test_interpolation_between_cells_and_rows_is_linear(run):
    x = 0.5 * (run.x[:-1] + run.x[1:])
    t = 0.5 * (run.diagram_times[:-1] + run.diagram_times[1:])
    d = Diagram(x, t, np.zeros((t.size, x.size)))
    cells = 0.5 * (run.diagram[:, :-1] + run.diagram[:, 1:])
    want = 0.5 * (cells[:-1] + cells[1:])
    assert np.allclose(observe.seen(run, d).values, want, rtol=0, atol=1e-12)


def test_the_blur_keeps_a_uniform_record_uniform_and_smooths_a_step():
    x = np.arange(100) + 0.5
    cam = observe.Camera(x, [0.0, 1.0], x, [0.0, 1.0], (0.0, 100.0), 3.0)
    assert np.allclose(cam.seen(np.full((2, 100), 0.4)), 0.4, rtol=0, atol=1e-12)
    step = cam.seen(np.tile((x > 50).astype(float), (2, 1)))[0]
    assert 0 < step[48] < step[50] < step[52] < 1
    r = np.linspace(20.5, 39.5, 20)
    sec = observe.SectionCamera(r, x, r, x, (0.0, 100.0), 2.0)
    assert np.allclose(sec.seen(np.full((20, 100), 0.7)), 0.7, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="outside the model"):
        observe.Camera(x, [0.0, 1.0], x, [0.0, 1.5], (0.0, 100.0), 0.0)


def test_the_fit_camera_is_this_one_and_compare_sees_through_it(run):
    from mol_drum.inverse import Photometry, camera_view
    from mol_drum.inverse.photometry import Camera, SectionCamera

    assert Camera is observe.Camera and SectionCamera is observe.SectionCamera
    d = Diagram.from_result(run)
    blurred = observe.seen(run, d, blur_mm=4.0)
    same = camera_view(run, d, Photometry(blur_mm=4.0))
    assert same.kind == "phi" and np.array_equal(same.values, blurred.values)
    # data blurred by 4 mm: compare with the same blur finds nothing, without it a difference
    assert compare(run, blurred, blur_mm=4.0).diagram_l2 < 1e-12
    assert compare(run, blurred).diagram_l2 > 1e-3
    with pytest.raises(ValueError, match="blur_mm"):
        compare(run, blurred, blur_mm=-1.0)
    with pytest.raises(ValueError, match="like must be a Diagram or a CrossSection"):
        observe.seen(run, run.diagram)
