"""The camera-realism replicates hold what they claim (issue 29 item 6): JPEG 4:2:0 frames
with the camera's clock and a dropped shot, a black level that the dark frame removes, a
lamp brighter on one side divided out by the noisy flat, the flicker in the raw light; and
the row judges the summary it is given."""

import warnings

import numpy as np
import pytest
from PIL import Image

from mol_drum import Grid, Observe, solve
from mol_drum.analysis.images import chroma_subsampling
from mol_drum.verification import camera_coverage as cc
from mol_drum.verification.inverse_recovery import TRUTH

LUMA = np.array([0.299, 0.587, 0.114])          # ITU-R BT.601, JPEG's Y


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    folder = tmp_path_factory.mktemp("camera")
    run = solve(TRUTH.replace(duration=0.1, observe=Observe(diagram_every=1 / 120)),
                Grid(60, 4, 3), scheme="kappa")
    rig = cc.Rig(drop=4)
    info = cc.write_frames(run, folder, seed=3, rig=rig)
    n_px = cc.DRUM_COLS[1] - cc.DRUM_COLS[0]
    wall = cc._wall(run, n_px, TRUTH.geometry.length, rig.blur_mm)
    keep = np.arange(run.diagram_times.size) != rig.drop
    return folder, run, rig, info, wall[keep]


def _expected(wall, lamp):
    """1 - the light over the sheet's, black level removed: what a right reading gives."""
    refl = wall * (cc.BEAD @ LUMA) + (1 - wall) * (cc.CREAM @ LUMA)
    return 1 - lamp[:, None] * refl / cc.SHEET


def test_frames_are_4_2_0_jpeg_with_a_dropped_shot(record):
    folder, run, rig, info, _ = record
    files = sorted((folder / "frames").iterdir())
    assert len(files) == run.diagram_times.size - 1 == info["t_h"].size
    assert f"frame_{rig.drop:04d}.jpg" not in {f.name for f in files}
    with Image.open(files[0]) as img:
        assert chroma_subsampling(img) == "4:2:0" and img.size == cc.FRAME_SHAPE[::-1]
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        d = cc.read_frames(folder)
    notes = " ".join(str(w.message) for w in seen)
    assert "frame_0003.jpg -> frame_0005.jpg: 60 s" in notes
    np.testing.assert_allclose(d.t, info["t_h"], atol=1e-9)
    # 450 columns on 345 mm: neither 1 mm pixels nor the model's cells
    assert d.x.size == 450 and d.x[1] - d.x[0] == pytest.approx(345 / 450)


def test_the_dark_frame_removes_the_black_level_and_the_flat_the_lamp(record):
    folder, _, rig, info, wall = record
    with Image.open(folder / "dark.jpg") as img:
        assert np.asarray(img, float).mean() / 255 == pytest.approx(rig.black, abs=0.003)
    with Image.open(folder / "flat.jpg") as img:          # the lamp brighter on the right
        sheet = np.asarray(img.convert("L"), float)[slice(*cc.BAND), slice(*cc.DRUM_COLS)]
    left, right = sheet[:, :40].mean(), sheet[:, -40:].mean()
    assert right / left - 1 == pytest.approx(2 * rig.lamp_slope * 410 / 470, rel=0.15)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        good, biased = cc.read_frames(folder), cc.read_frames(folder, dark=False)
    want = _expected(wall, info["lamp"])

    def slope(d):               # of the reading's error against phi
        return np.polyfit(wall.ravel(), (d.values - want).ravel(), 1)[0]
    assert abs(np.mean(good.values - want)) < 0.003 and abs(slope(good)) < 0.006
    # the black level left under the image: (b + L r) / (b + L r_sheet) is not r / r_sheet
    assert slope(biased) < -0.015


def test_the_flicker_is_in_the_raw_light(record):
    """Frame by frame the read background is 1 - e_t c / sheet: the lamp's factor e_t scales
    the raw light, not the tracer's signal."""
    folder, _, rig, info, wall = record
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = cc.read_frames(folder)
    back = wall < 0.02
    raw = np.array([np.mean(1 - row[b]) for row, b in zip(d.values, back)])
    e = raw / ((cc.CREAM @ LUMA) / cc.SHEET)
    np.testing.assert_allclose(e, info["lamp"], atol=0.006)
    assert np.corrcoef(e, info["lamp"])[0, 1] > 0.95
    assert np.std(info["lamp"]) > 0.5 * rig.flicker


def test_the_rig_keeps_every_pixel_under_full_scale(record, tmp_path):
    """At the rig's exposure no band pixel of the frames or the flat is clipped (the reader
    gives no saturation warning); at exposure 1 the lamp's bright side is, and it warns."""
    folder, run, rig, _, _ = record
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        cc.read_frames(folder)
    assert not [w for w in seen if "full scale" in str(w.message)]
    cc.write_frames(run, tmp_path, seed=3, rig=cc.Rig(drop=4, exposure=1.0))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        cc.read_frames(tmp_path)
    clipped = [str(w.message) for w in seen if "full scale" in str(w.message)]
    assert any(m.startswith("flat: flat.jpg") for m in clipped)


def _summary(within2, dz, derr, herr):
    return {"all": {"n": 40, "within2_total": within2, "D_mean_z": dz,
                    "D_error_percent": derr, "D_max_error_percent": abs(derr),
                    "thickness_error_mm": herr}}


@pytest.mark.parametrize("within2, dz, derr, herr, ok", [
    (0.95, 0.2, -0.3, 0.01, True),
    (0.85, 0.2, -0.3, 0.01, False),       # too few within 2 total sd
    (0.95, -0.8, -0.3, 0.01, False),      # D biased in units of its total sd
    (0.95, 0.2, -1.3, 0.01, False),       # D off by more than 1 %
    (0.95, 0.2, -0.3, 0.08, False),       # the thickness off by more than 0.05 mm
])
def test_the_row_judges_the_summary(monkeypatch, within2, dz, derr, herr, ok):
    monkeypatch.setattr(cc, "camera_coverage_study",
                        lambda seeds, log=None: ([], _summary(within2, dz, derr, herr)))
    value, threshold, passed, detail = cc.camera_coverage_check(4)
    assert passed is ok and value == within2
    assert ">= 90% within 2 total sd" in threshold and "4 camera-frame replicates" in detail


@pytest.mark.parametrize("quick, camera_ok, row_ok", [
    (True, False, True),            # the quick suite does not run the camera variant
    (False, True, True),
    (False, False, False),          # in the full suite its failure fails the row
])
def test_the_fit_coverage_row_has_the_camera_variant_in_full_mode(monkeypatch, quick,
                                                                  camera_ok, row_ok):
    from mol_drum.verification.validate import FULL, QUICK, Context
    from mol_drum.verification.validate.cases import recovery

    calls = []
    monkeypatch.setattr(recovery, "coverage_check",
                        lambda n: (0.7, "60%-76% within 1 sd", True, "JPEG replicates"))

    def camera(n):
        calls.append(n)
        return 0.9, ">= 90% within 2 total sd", camera_ok, "camera-frame replicates"
    monkeypatch.setattr(recovery, "camera_coverage_check", camera)
    row = recovery.fit_coverage(Context(QUICK if quick else FULL))
    assert row.passed is row_ok and calls == ([] if quick else [recovery.CAMERA_REPLICATES])
    assert ("camera-frame replicates" in row.detail) is (not quick)
