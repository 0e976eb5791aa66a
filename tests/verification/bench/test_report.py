"""The benchmark's figures are bare Figures: no pyplot, the caller's backend untouched."""

import subprocess
import sys

import pytest

CODE = """
import sys, matplotlib
matplotlib.use("svg")
from mol_drum.verification.bench import report
row = dict(status="ok", family="mol", scheme="vanleer", integrator="cvode", curve="vanleer / cvode",
           nx=86, n_inner=4, n_surface=3, N=602, rtol=1e-3, peak_rss_mb=90.0)
rows = [dict(row, wall_s=w, diagram_error=d, field_error=f)
        for w, d, f in ((0.1, 0.1, 0.5), (0.4, 0.01, 0.2), (2.0, 0.002, 0.05))]
rows.append(dict(row, family="baseline", scheme="upwind", integrator="baseline",
                 curve="baseline explicit FD", wall_s=1.0, diagram_error=0.2, field_error=0.6))
report.plot_work_precision(rows, sys.argv[1] + "/wp.png", "t", ref_change=(0.001, None))
report.plot_scaling([dict(r, case="sweep") for r in rows[:3]], {"cvode": 1.3},
                    sys.argv[1] + "/sc.png", "t")
assert "matplotlib.pyplot" not in sys.modules
assert matplotlib.get_backend() == "svg"
print(report.format_table(rows))
"""


@pytest.mark.slow
def test_figures_avoid_pyplot_and_tables_show_every_row(tmp_path):
    p = subprocess.run([sys.executable, "-c", CODE, str(tmp_path)], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    for name in ("wp.png", "sc.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = p.stdout.splitlines()
    assert len(lines) == 2 + 4 and "baseline explicit FD" in lines[-1]
