"""A study's systematics (StudyResult.systematics, inverse/study_systematics.py): the
variants of one fit applied to every record, each record left out, the refits' spread
through the fit's own collection (systematics.refit_variants), and systematics.csv in the
study folder."""

import dataclasses
import json
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from test_study import A0, FREE, GRID, OMEGAS, D, H, make_record

from mol_drum import solve
from mol_drum.analysis.diagram import Diagram
from mol_drum.inverse import Photometry, Record, camera_diagram, fit_study
from mol_drum.inverse.settings import FitLimits
from mol_drum.inverse.study_systematics import study_variant_requests, study_variants
from mol_drum.inverse.systematics import FILE, VARIANTS, read_systematics
from mol_drum.numerics.grid import Grid
from mol_drum.numerics.method import Solver
from mol_drum.verification.inverse_recovery import TRUTH


@pytest.fixture(scope="module")
def study():
    records = [make_record(w, seed) for w, seed in zip(OMEGAS, (1, 2))]
    return fit_study(records, free=FREE, shared=(H,), scale={A0: "omega"}, grid=GRID,
                     polish=None)


def test_the_study_variants_and_their_skips(study):
    assert set(study_variants(study)) == set(VARIANTS) | {"without:w1", "without:w1.6"}
    requests, notes = study_variant_requests(study)
    assert set(requests) == set(study_variants(study)) - {"blur-", "blur+", "finer-polish"}
    assert notes == ["blur- skipped: the blur is not fitted",
                     "blur+ skipped: the blur is not fitted",
                     "finer-polish skipped: the study was not polished"]
    # every record's camera changed; each refit starts from the study's fitted values
    for r in requests["exposure"]["records"]:
        assert r.photometry.exposure == "row"
        assert r.scene is study.per_record[r.name].scene
    assert requests["exposure"]["start"] == {H: study.values[H], A0: study.values[A0]}
    assert requests["exposure"]["shared"] == (H,)
    assert requests["exposure"]["scale"] == {A0: "omega"}
    for r in requests["inner-diffusion"]["records"]:
        assert r.scene.diffusion.inner_axial == pytest.approx(
            0.01 * study.per_record[r.name].values[D])
    left, right = (requests[k]["records"][1].diagram.valid for k in ("left-half", "right-half"))
    assert not (left & right).any() and (left | right).all()
    assert [r.name for r in requests["without:w1"]["records"]] == ["w1.6"]
    assert requests["without:w1"]["records"][0].factors == {"omega": 1.6}
    with pytest.raises(ValueError, match="variants"):
        study_variant_requests(study, ["exposure", "without:nobody"])


def test_a_record_is_left_out_only_where_the_others_determine_the_laws(study):
    power = dataclasses.replace(study, laws={A0: {"factor": "omega", "law": "power",
                                                  "exponent": "flow.A[0]^omega"}})
    requests, notes = study_variant_requests(power, ["without:w1", "exposure"])
    assert set(requests) == {"exposure"}
    assert notes[0] == ("without:w1 skipped: the exponent flow.A[0]^omega needs two distinct "
                        "values of 'omega' among the records left")


def test_a_refit_over_an_executor_into_the_study_folder(tmp_path, study):
    with ThreadPoolExecutor(2) as pool:
        sy = study.systematics(variants=["without:w1.6"], executor=pool)
    assert set(sy.shifts) == {"without:w1.6"}
    # the shared and base parameters and each record's own, not the camera's coefficients
    assert set(sy.values) == {H, A0, f"w1:{D}", f"w1.6:{D}"}
    assert math.isnan(sy.shifts["without:w1.6"][f"w1.6:{D}"])     # not in that refit
    assert all(math.isfinite(sy.shifts[k][n]) for k in sy.shifts for n in (H, A0))
    assert sy.stderr[H] == study.stderr[H]
    assert sy.total_stderr[H] == pytest.approx(math.hypot(study.stderr[H], sy.systematic[H]))
    text = study.summary(sy)
    assert text.startswith(study.summary()) and "without:w1.6" in text
    study.save(tmp_path / "s", systematics=sy)
    back = read_systematics(tmp_path / "s" / FILE)
    assert back.total_stderr == sy.total_stderr and back.largest == sy.largest
    manifest = json.loads((tmp_path / "s" / "provenance.json").read_text())
    assert FILE in manifest["outputs"]
    sy.save(tmp_path / "s")             # or added later: its own file is replaced
    assert read_systematics(tmp_path / "s" / FILE).values == sy.values


@pytest.mark.slow
def test_a_drifting_lamp_in_one_record_is_covered_by_the_exposure_variant():
    """Record w1's light falls 3 % over its hour, fitted with one exposure: the shared D
    comes out about 7 statistical sd high (measured +0.44 +- 0.060 mm^2/h). The row
    exposure variant refits it to within 0.03 of the truth, leaving w1 out finds it too,
    and the total covers the error."""
    grid, solver = Grid(86, 3, 2), Solver(scheme="vanleer")
    records = []
    for omega, seed, drift in ((1.0, 3, 0.03), (1.6, 4, 0.0)):
        truth = TRUTH.replace(**{"flow.A": tuple(a * omega for a in TRUTH.flow.A),
                                 "duration": 1.0})
        clean = camera_diagram(solve(truth, grid, solver=solver), noise=0.0, blur_mm=1.5,
                               offset=0.15, gain=0.7)
        v = (1 - drift * clean.t / clean.t[-1])[:, None] * clean.values
        v = v + 0.004 * np.random.default_rng(seed).standard_normal(v.shape)
        start = truth.replace(**{D: 31.0, "diffusion.surface_radial": 31.0, A0: 20.5 * omega})
        records.append(Record(Diagram(clean.x, clean.t, v, kind="intensity", sigma=0.004),
                              start, name=f"w{omega:g}", factors={"omega": omega},
                              photometry=Photometry(blur_mm=1.5)))
    res = fit_study(records, free=(D, A0), shared=(D,), scale={A0: "omega"}, grid=grid,
                    solver=solver, polish=None, limits=FitLimits(basins=False))
    err = res.values[D] - TRUTH.diffusion.surface_axial
    sy = res.systematics(variants=["exposure", "without:w1", "without:w1.6"])
    assert abs(err) > 5 * res.stderr[D]                    # the sd alone misses it
    assert abs(err) < 2 * sy.total_stderr[D]               # the total covers it
    assert abs(err + sy.shifts["exposure"][D]) < 2 * res.stderr[D]   # that refit is right
    assert sy.shifts["without:w1"][D] < -5 * res.stderr[D]  # without the lamp's record
