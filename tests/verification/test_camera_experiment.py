"""Issue 18's Done-when: the test experiment (frames, section photo, journal figure) through
``python -m mol_drum analyse`` at 5 h and 1.5 h recovers what was photographed."""

import numpy as np
import pytest

from mol_drum.__main__ import main
from mol_drum.verification import camera_experiment as ce

pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def truth_run():
    return ce.solve_truth(5.0)


@pytest.fixture(scope="session")
def experiments(truth_run, tmp_path_factory):
    cache = {}

    def get(hours):
        if hours not in cache:
            folder = tmp_path_factory.mktemp(f"camera_{hours:g}h")
            cache[hours] = folder, ce.write_experiment(truth_run, folder, hours)
        return cache[hours]
    return get


@pytest.mark.parametrize("source", ["frames", "figure"])
@pytest.mark.parametrize("hours", [5.0, 1.5])
def test_analyse_recovers_the_experiment(experiments, hours, source):
    folder, truth = experiments(hours)
    out = folder / f"report_{source}"
    assert main(["analyse", *ce.analyse_args(folder, source, hours, out)]) == 0
    rec = ce.recovery(out, truth)
    assert rec["correlation"] >= 0.97
    assert abs(rec["thickness_section"] - ce.THICKNESS) <= 0.3
    assert rec["n_inner"] == 7 and rec["inner_max_error_mm"] <= 1.5
    # the tolerances of tests/analysis/test_pulses.py's paper-style estimates
    A = np.array(rec["A"])
    assert A[0] == pytest.approx(ce.A_TRUE[0], rel=0.02)
    assert A[1] == pytest.approx(ce.A_TRUE[1], rel=0.06)
    assert rec["D_naive"] == pytest.approx(30, rel=0.10)
    assert rec["D_corrected"] == pytest.approx(30, rel=0.05)
    for name in ("diagram.csv", "diagram.png", "tracks.csv", "estimates.json", "summary.txt",
                 "fig2a.png", "fig2b.png", "fig2c.png", "cross_section.csv",
                 "cross_section.png"):
        assert (out / name).is_file()
    if hours == 5.0:      # the blurred inner trajectories show by then
        assert rec["thickness_velocity"] == pytest.approx(ce.THICKNESS, abs=0.5)
