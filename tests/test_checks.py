"""One number check everywhere (mol_drum._checks.require_number): bools and strings refused,
numpy scalars accepted, every refusal a ValueError naming the parameter and its range."""

import contextlib

import numpy as np
import pytest

from mol_drum import Diffusion, Geometry, Grid, Observe, Pulses, Scene, SurfaceFlow, solve
from mol_drum._checks import require_number
from mol_drum.inverse.settings import FitLimits, Polish
from mol_drum.numerics.integrators import get_integrator
from mol_drum.numerics.method import Solver


@pytest.mark.parametrize("value", [True, np.bool_(False), "5", b"5", None, [1.0], 1 + 0j,
                                   float("nan"), float("inf")])
def test_require_number_refuses_non_numbers(value):
    with pytest.raises(ValueError, match="^width"):
        require_number("width", value, 0, lo_open=True, unit="mm")


@pytest.mark.parametrize("value", [5, 5.0, np.float32(5), np.int64(5), np.float64(5)])
def test_require_number_accepts_real_numbers(value):
    assert require_number("width", value, 0, 10) == 5.0


def test_require_number_range_and_integer():
    with pytest.raises(ValueError, match=r"width = 0 is out of range: need width > 0 mm"):
        require_number("width", 0, 0, lo_open=True, unit="mm")
    with pytest.raises(ValueError, match=r"need 0 < rtol < 1"):
        require_number("rtol", 1.0, 0, 1, lo_open=True, hi_open=True)
    with pytest.raises(ValueError, match="nx must be an integer"):
        require_number("nx", 3.0, 1, integer=True)
    assert require_number("nx", np.int32(3), 1, integer=True) == 3


S = dict(duration=0.1, observe=Observe(diagram_every=0.05))


@pytest.mark.parametrize("make, name", [
    (lambda: Scene(duration=True), "duration"),
    (lambda: Scene(duration="5"), "duration"),
    (lambda: Scene(duration=1e300), "duration"),
    (lambda: Geometry(r_inner="20"), "r_inner"),
    (lambda: Geometry(r_inner=True), "r_inner"),
    (lambda: Geometry(r_outer=1e200), "r_outer"),
    (lambda: Geometry(length=1e300), "length"),
    (lambda: SurfaceFlow(A=True), "A"),
    (lambda: SurfaceFlow(A="20"), "A"),
    (lambda: SurfaceFlow(A=(1e150,)), "A"),
    (lambda: SurfaceFlow(B=(0.0, None)), "B"),
    (lambda: Diffusion(surface_axial=1e300), "surface_axial"),
    (lambda: Diffusion(surface_axial="30"), "surface_axial"),
    (lambda: Pulses(count=2.0), "count"),
    (lambda: Pulses(width="5"), "width"),
    (lambda: Pulses(count=1, centres=("10",)), "centres"),
    (lambda: Observe(diagram_every=True), "diagram_every"),
    (lambda: Observe(snapshots=("1",)), "snapshots"),
    (lambda: Grid(nx="60"), "nx"),
    (lambda: Grid(nx=60.0), "nx"),
    (lambda: Solver(rtol=np.bool_(True)), "rtol"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), rtol="1e-3"), "rtol"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), atol=True), "atol"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), max_step="abc"), "max_step"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), max_steps=1.5), "max_steps"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), krylov_dim=True), "krylov_dim"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), progress=object()), "progress"),
    (lambda: solve(Scene(**S), Grid(11, 2, 1), foo=1), "foo"),
    (lambda: get_integrator("scipy-bdf", max_steps="10"), "max_steps"),
    (lambda: get_integrator("expm", max_steps=10), "max_steps"),
])
def test_every_parameter_is_checked_the_same_way(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_numpy_scalars_are_accepted_everywhere():
    g = Geometry(r_inner=np.float32(20), length=np.int64(345))
    assert g.r_inner == 20.0 and isinstance(g.length, float)
    assert Grid(np.int64(11), 2, 1).nx == 11
    assert SurfaceFlow(A=np.array([1.0, 2.0])).A == (1.0, 2.0)
    assert Scene(duration=np.float64(0.5)).duration == 0.5


def test_require_choice_by_value_and_type():
    from mol_drum._checks import require_choice
    assert require_choice("scheme", "upwind", ("upwind", "vanleer")) == "upwind"
    assert require_choice("preconditioner", None, (None, "radial")) is None
    for bad in ("bogus", 1, True, b"upwind", None):
        with pytest.raises(ValueError, match=r"^scheme must be one of 'upwind', 'vanleer'"):
            require_choice("scheme", bad, ("upwind", "vanleer"))
    with pytest.raises(ValueError, match="must be one of 1, 2"):
        require_choice("order", True, (1, 2))         # True == 1, but it is not the choice 1


@pytest.mark.parametrize("value", ["no", "yes", 1, 0, None, 1.0, [True]])
def test_require_flag_refuses_stand_ins(value):
    from mol_drum._checks import require_flag
    with pytest.raises(ValueError, match="^invert must be True or False"):
        require_flag("invert", value)


def test_require_flag_accepts_bools():
    from mol_drum._checks import require_flag
    assert require_flag("zip", True) is True
    assert require_flag("zip", np.bool_(False)) is False


def test_require_choice_names_what_else_is_allowed():
    from mol_drum._checks import require_choice
    with pytest.raises(ValueError, match=r"^channel must be one of 'red', 'g' or a callable; "
                                         r"got 'hue'$"):
        require_choice("channel", "hue", ("red", "g"), also="a callable")


def test_require_interval_orders_and_bounds_a_pair():
    from mol_drum._checks import require_interval
    assert require_interval("window_h", (np.float32(0.5), 2)) == (0.5, 2.0)
    assert require_interval("r_mm", (30, 10), 0, either_order=True, unit="mm") == (30.0, 10.0)
    with pytest.raises(ValueError, match=r"^window_h = \(0.5, 0.1\) is out of range: need "
                                         r"window_h\[0\] < window_h\[1\] \(h\)$"):
        require_interval("window_h", (0.5, 0.1), unit="h")
    with pytest.raises(ValueError, match=r"need window_h\[0\] < window_h\[1\]"):
        require_interval("window_h", (1, 1))
    with pytest.raises(ValueError, match=r"^r_mm = \(5.0, 5.0\) is out of range: need "
                                         r"r_mm\[0\] != r_mm\[1\] \(mm\)$"):
        require_interval("r_mm", (5.0, 5.0), 0, either_order=True, unit="mm")
    with pytest.raises(ValueError, match=r"^r_mm\[1\] = -1 is out of range: need r_mm\[1\] "
                                         r">= 0 mm$"):
        require_interval("r_mm", (5, -1), 0, either_order=True, unit="mm")


@pytest.mark.parametrize("pair, name", [
    ("0,1", r"window_h must be two numbers"), ((1, 2, 3), r"window_h must be two numbers"),
    (5.0, r"window_h must be two numbers"), ((True, 2), r"window_h\[0\] must be a number"),
    ((0, "1"), r"window_h\[1\] must be a number"), ((0, float("nan")), r"window_h\[1\] = nan"),
])
def test_require_interval_refuses_non_pairs(pair, name):
    from mol_drum._checks import require_interval
    with pytest.raises(ValueError, match=f"^{name}"):
        require_interval("window_h", pair, unit="h")


# The public functions of analysis, batch and inverse check like solve (reliability-2 N18).

@pytest.fixture(scope="module")
def image(tmp_path_factory):
    from PIL import Image
    path = tmp_path_factory.mktemp("img") / "d.png"
    Image.fromarray((np.arange(200).reshape(10, 20) % 256).astype("uint8")).save(path)
    return path


@pytest.mark.parametrize("kw, name", [
    (dict(x_mm=("0", "345")), r"x_mm\[0\]"), (dict(x_mm=(True, 2)), r"x_mm\[0\]"),
    (dict(x_mm=(0, "345")), r"x_mm\[1\]"), (dict(x_mm="0,345"), "x_mm"),
    (dict(t_h=(0, None)), r"t_h\[1\]"),
    (dict(crop=(True, 10, 0, 5)), r"crop\[0\]"), (dict(crop=(0.7, 10.2, 0, 5)), r"crop\[0\]"),
    (dict(crop=(0, 5, 0, "5")), r"crop\[3\]"), (dict(crop=(0, 5, 0)), "crop"),
    (dict(invert="no"), "invert"), (dict(invert=1), "invert"),
])
def test_from_image_checks_numbers_and_flags(image, kw, name):
    from mol_drum.analysis.diagram import Diagram
    args = {"x_mm": (0, 345), "t_h": (0, 1), **kw}
    with pytest.raises(ValueError, match=f"^{name}"):
        Diagram.from_image(image, **args)


def test_from_image_still_takes_numpy_numbers(image):
    from mol_drum.analysis.diagram import Diagram
    d = Diagram.from_image(image, x_mm=(np.float32(0), np.int64(345)), t_h=(0, 1),
                           crop=(np.int64(0), 5, 0, 5), invert=np.bool_(True))
    assert d.values.shape == (5, 5)


@pytest.mark.parametrize("kw, name", [
    (dict(steps="a"), "steps"), (dict(steps={"diffusion.surface_axial": "0.1"}), "steps"),
    (dict(executor=5), "executor"), (dict(progress=object()), "progress"),
    (dict(rtol="1e-3"), "rtol"), (dict(max_nfev=True), "max_nfev"),
    (dict(max_nfev=2.0), "max_nfev"), (dict(polish_steps="2"), "polish_steps"),
    (dict(scheme=1), "scheme"),
    (dict(free=("observe.diagram_every",)), "not a physical parameter"),
    (dict(free="duration"), "not a physical parameter"),
    (dict(free=("initial.count",)), "not a physical parameter"),
])
def test_fit_checks_its_options_before_solving(kw, name, monkeypatch):
    from mol_drum.analysis.diagram import Diagram
    from mol_drum.inverse import fit
    monkeypatch.setattr("mol_drum.inverse.forward.Forward.__init__",
                        lambda *a, **k: pytest.fail("solved"))
    from mol_drum.inverse.settings import FLAT
    d = Diagram(np.linspace(1, 344, 8), np.linspace(0, 0.2, 3), np.full((3, 8), 0.5),
                sigma=0.01)
    flat = set(kw) & set(FLAT)          # the former flat keywords: deprecated, still checked
    with pytest.warns(DeprecationWarning) if flat else contextlib.nullcontext(), \
            pytest.raises(ValueError, match=name):
        fit(d, Scene(duration=0.2), **kw)


@pytest.mark.parametrize("make, name", [
    (lambda: Solver(rtol="1e-3"), "rtol"), (lambda: Solver(scheme=1), "scheme"),
    (lambda: FitLimits(max_nfev=True), "max_nfev"), (lambda: FitLimits(max_nfev=2.0), "max_nfev"),
    (lambda: FitLimits(time_budget_s=-1), "time_budget_s"),
    (lambda: FitLimits(basins=1), "basins"), (lambda: Polish(steps="2"), "polish_steps"),
    (lambda: Polish(grid=(1, 2, 3)), "grid"), (lambda: Polish(solver="vanleer"), "solver"),
])
def test_the_fit_s_parts_check_themselves(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_solve_symmetry_is_a_flag():
    for bad in (1, 0, "yes"):
        with pytest.raises(ValueError, match="^symmetry must be True or False"):
            solve(Scene(**S), Grid(10, 2, 1), symmetry=bad)


@pytest.mark.parametrize("content, words", [
    ("\ufefftime_h,1.0,2.0\n0.0,0.1,0.2\n".encode("utf-8"), None),     # Excel's BOM: reads
    ("time_h,1.0,2.0\n0.0,0.1,\xe9\n".encode("latin-1"), "not UTF-8"),
    (b"time_h,1.0,2.0\n", "no data rows"),
])
def test_diagram_csv_messages_name_the_file(tmp_path, content, words):
    from mol_drum.analysis.diagram import Diagram
    path = tmp_path / "d.csv"
    path.write_bytes(content)
    if words is None:
        assert Diagram.from_csv(path).values.shape == (1, 2)
        return
    with pytest.raises(ValueError, match=words) as info:
        Diagram.from_csv(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("call, name", [
    (lambda d: __import__("mol_drum.analysis.pulses", fromlist=["x"]).track_pulses(
        d, window_mm=True), "window_mm"),
    (lambda d: __import__("mol_drum.analysis.pulses", fromlist=["x"]).track_pulses(
        d, window_mm="20"), "window_mm"),
    (lambda d: __import__("mol_drum.analysis.pulses", fromlist=["x"]).track_pulses(
        d, min_snr=-1.0), "min_snr"),
    (lambda d: __import__("mol_drum.analysis.pulses", fromlist=["x"]).track_pulses(
        d, wall_mm="0"), "wall_mm"),
])
def test_pulse_tracking_checks_its_numbers(call, name):
    from mol_drum.analysis.diagram import Diagram
    d = Diagram(np.linspace(1, 344, 8), np.linspace(0, 0.2, 3), np.full((3, 8), 0.5))
    with pytest.raises(ValueError, match=f"^{name}"):
        call(d)


def test_workers_and_dpi_are_checked(capsys):
    from mol_drum.__main__ import main
    from mol_drum.batch.executor import open_executor
    for bad in (2.0, True, "2", 0):
        with pytest.raises(ValueError, match="^workers"):
            with open_executor(workers=bad):
                pass
    assert main(["compare", "a", "b", "--dpi", "100000"]) == 2      # was std::bad_alloc
    assert "--dpi = 100000 is out of range" in capsys.readouterr().err


def test_fit_names_uneven_rows_not_memory_limit():
    """N14: rows at 0, 1e-9 h, ... were refused with advice about memory_limit, an option
    fit does not have."""
    from mol_drum.inverse.forward import model_times
    with pytest.raises(ValueError, match="rows are uneven") as info:
        model_times([0.0, 1e-9, 0.5, 1.0])
    assert "memory_limit" not in str(info.value)
    assert model_times([0.0, 0.5, 1.0]) == (0.5, 1.0)


# The raise sites that wrote their own range or choice message now go through _checks
# (tests/test_guard_rails.py); each message still names the parameter and what is allowed.

def _diagram(**kw):
    from mol_drum.analysis.diagram import Diagram
    return Diagram(np.linspace(5, 45, 5), np.linspace(0, 1, 3), np.zeros((3, 5)), **kw)


def _figure(image, **kw):
    from mol_drum.analysis.figure import diagram_from_figure
    return diagram_from_figure(image, x_mm=(0, 345), t_h=(0, 1), **kw)


def _section_from_image(image, r_mm):
    from mol_drum.analysis.cross_section import CrossSection
    return CrossSection.from_image(image, x_mm=(0, 345), r_mm=r_mm, t_h=1.0)


def _from_image(image, crop):
    from mol_drum.analysis.diagram import Diagram
    return Diagram.from_image(image, x_mm=(0, 345), t_h=(0, 1), crop=crop)


def _pulse_profiles(pulse):
    from types import SimpleNamespace

    from mol_drum.analysis.figures import pulse_profiles
    return pulse_profiles(_diagram(), SimpleNamespace(n_pulses=2), pulse=pulse)


def _cvode(**kw):
    from mol_drum.numerics.integrators.cvode import CVODEIntegrator
    return CVODEIntegrator(**kw)


@pytest.mark.parametrize("make, message", [
    (lambda im: _diagram(kind="photo"), r"kind must be one of 'phi', 'intensity'; got 'photo'"),
    (lambda im: _diagram().rebin(x_edges=0),
     r"x_edges \(a number of cells\) = 0 is out of range: need 1 <= "
     r"x_edges \(a number of cells\) <= 5 \(an integer\)"),
    (lambda im: _from_image(im, (0, 11, 0, 5)),
     r"crop\[1\] = 11 is out of range: need 1 <= crop\[1\] <= 10 \(an integer\)"),
    (lambda im: _from_image(im, (5, 5, 0, 5)),
     r"crop\[1\] = 5 is out of range: need 6 <= crop\[1\] <= 10 \(an integer\)"),
    (lambda im: _from_image(im, (0, 5, 20, 20)),
     r"crop\[2\] = 20 is out of range: need 0 <= crop\[2\] <= 19 \(an integer\)"),
    (lambda im: _section_from_image(im, (5, 5)),
     r"r_mm = \(5, 5\) is out of range: need r_mm\[0\] != r_mm\[1\] \(mm\)"),
    (lambda im: _section_from_image(im, (-1, 5)),
     r"r_mm\[0\] = -1 is out of range: need r_mm\[0\] >= 0 mm"),
    (lambda im: _section_from_image(im, "5,10"),
     r"r_mm must be two numbers \(r_mm\[0\], r_mm\[1\]\) \(mm\), got '5,10'"),
    (lambda im: _figure(im, margin=-1),
     r"margin = -1 is out of range: need an integer margin >= 0 pixels"),
    (lambda im: _pulse_profiles(2), r"pulse = 2 is out of range: need 0 <= pulse <= 1 "
                                    r"\(an integer\)"),
    (lambda im: _pulse_profiles(True), r"pulse must be an integer, got True \(bool\)"),
    (lambda im: _cvode(linsolver="lu"),
     r"linsolver must be one of 'band', 'sparse', 'gmres'; got 'lu'"),
    (lambda im: _cvode(preconditioner="jacobi"),
     r"preconditioner must be one of None, 'radial'; got 'jacobi'"),
    (lambda im: get_integrator("lsoda"), r"integrator must be one of 'cvode', .*; got 'lsoda'"),
    (lambda im: get_integrator(["cvode"]), r"integrator must be one of .*; got \['cvode'\]"),
])
def test_former_hand_written_messages_name_parameter_and_range(image, make, message):
    with pytest.raises(ValueError, match=f"^{message}$"):
        make(image)
