"""Work-precision benchmark and scaling study of the paper scene (``python -m mol_drum.bench``).

One module per concern: :mod:`.candidates` (what runs: methods x ladder grids x tolerances),
:mod:`.measure` (one run, in a child process killed on a timeout), :mod:`.reference` (the
reference solution and the errors against it), :mod:`.pareto` (fronts, time at an error,
target ratios), :mod:`.report` (tables and figures), :mod:`.scaling`, :mod:`.profile`,
:mod:`.defaults` (the figures behind mol_drum's defaults) and :mod:`.cli`. The method and
the measured results are in ``validation/benchmark/README.md``.

The functions named like their module are not re-exported, so that ``bench.candidates`` and
``bench.measure`` are the modules: call :func:`.candidates.candidates` and
:func:`.measure.measure` through them (or import them from there).
"""

from .candidates import BASE_GRID, BASELINE, SOLVE_DEFAULTS, Candidate, ladder_grid
from .cli import main
from .measure import measure_isolated, run_candidate, warm_up
from .pareto import best_at_error, curve_times, mask_unresolved, pareto_front, ratios, time_at_error
from .reference import load_reference, make_reference, save_reference, score, score_rows
from .scaling import ScalingCase, fit_exponent, run_fresh, run_scaling_case, scaling_grid

__all__ = ["Candidate", "ladder_grid", "BASE_GRID", "BASELINE",
           "SOLVE_DEFAULTS", "run_candidate", "warm_up", "measure_isolated",
           "make_reference", "save_reference", "load_reference", "score", "score_rows",
           "pareto_front", "time_at_error", "best_at_error", "ratios", "curve_times",
           "mask_unresolved", "ScalingCase", "scaling_grid", "run_scaling_case", "run_fresh",
           "fit_exponent", "main"]
