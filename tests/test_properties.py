"""Property tests (hypothesis): random valid scenes on coarse grids conserve the tracer and
stay finite with the default settings; random invalid parameters always raise a ValueError
naming the parameter, never another exception, never silent acceptance."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mol_drum import Diffusion, Geometry, Grid, Observe, Pulses, Scene, SurfaceFlow, solve
from mol_drum.numerics.integrators import get_integrator
from mol_drum.numerics.method import Solver

#: Deterministic (the same examples on every machine, no example database), no deadline.
FAST = settings(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])
coefficient = st.floats(-60, 60, allow_nan=False)


@st.composite
def scenes(draw):
    r_inner = draw(st.floats(1, 50))
    gap = draw(st.floats(1, 50))
    length = draw(st.floats(10, 500))
    geometry = Geometry(r_inner=r_inner, r_outer=r_inner + gap, length=length,
                        surface_thickness=gap * draw(st.floats(0.05, 0.95)))
    flow = SurfaceFlow(A=tuple(draw(st.lists(coefficient, max_size=4))) or (0.0,),
                       B=tuple(draw(st.lists(coefficient, max_size=4))) or (0.0,))
    diffusion = Diffusion(*(draw(st.floats(0, 100)) for _ in range(4)),
                          interface=draw(st.sampled_from(["harmonic", "arithmetic"])))
    count = draw(st.integers(1, 5))
    initial = Pulses(count=count, width=draw(st.floats(0.5, length / (2 * count + 2))),
                     edge=draw(st.sampled_from([0.0, 0.1, 1.0])))
    duration = draw(st.floats(0.05, 0.5))
    observe = Observe(diagram_every=duration / draw(st.integers(1, 5)))
    return Scene(geometry=geometry, flow=flow, diffusion=diffusion, initial=initial,
                 duration=duration, observe=observe)


grids = st.builds(Grid, st.integers(4, 30), st.integers(1, 4), st.integers(1, 3))


@settings(FAST, max_examples=25)
@given(scene=scenes(), grid=grids)
@example(scene=Scene(geometry=Geometry(r_inner=1.0, r_outer=17.0, length=10.0,  # found: h/D
                                       surface_thickness=8.0),           # overflowed
                     diffusion=Diffusion(0.0, 1.0, 0.0, 2.2250738585072014e-308),
                     initial=Pulses(count=1, width=1.0, edge=0.0), duration=0.5,
                     observe=Observe(diagram_every=0.5)),
         grid=Grid(4, 1, 1))
@pytest.mark.slow
def test_random_valid_scenes_conserve_and_stay_finite(scene, grid):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)     # slow-layer warnings are fine here
        result = solve(scene, grid)
    assert np.isfinite(result.diagram).all() and np.isfinite(result.final).all()
    assert np.isfinite(result.mass).all() and result.mass[0] > 0
    assert result.mass_drift <= 1e-10


not_a_number = st.one_of(st.booleans(), st.text(max_size=3), st.none(),
                         st.lists(st.floats(0, 1), min_size=2, max_size=2),
                         st.just(1 + 1j), st.just({}), st.just(math.nan), st.just(math.inf),
                         st.just(-math.inf))
huge = st.floats(1e9, 1e300)
negative = st.floats(-1e300, -1e-300)
not_an_integer = st.one_of(not_a_number, st.floats(-1e6, 1e6), st.integers(-10**6, 0))

#: (parameter name, how to make an object with that parameter set to a value, bad values)
CASES = [
    *[(n, lambda v, n=n: Geometry(**{n: v}), st.one_of(not_a_number, negative, huge,
                                                       st.just(0.0)))
      for n in ("r_inner", "r_outer", "length", "surface_thickness")],
    *[(n, lambda v, n=n: Diffusion(**{n: v}), st.one_of(not_a_number, negative, huge))
      for n in ("surface_axial", "surface_radial", "inner_axial", "inner_radial")],
    *[(n, lambda v, n=n: SurfaceFlow(**{n: (1.0, v)}),
       st.one_of(not_a_number.filter(lambda v: not isinstance(v, list)), huge,
                 huge.map(lambda v: -v)))
      for n in ("A", "B")],
    ("width", lambda v: Pulses(width=v), st.one_of(not_a_number, negative, huge,
                                                   st.just(0.0))),
    ("edge", lambda v: Pulses(edge=v), st.one_of(not_a_number, negative, huge)),
    ("count", lambda v: Pulses(count=v), not_an_integer),
    ("diagram_every", lambda v: Observe(diagram_every=v),
     st.one_of(not_a_number.filter(lambda v: v is not None), negative, st.just(0.0))),
    ("duration", lambda v: Scene(duration=v), st.one_of(not_a_number, negative, huge,
                                                        st.just(0.0))),
    *[(n, lambda v, n=n: Grid(**{n: v}), not_an_integer) for n in ("nx", "n_inner",
                                                                   "n_surface")],
    # solve's shorthands: None means "the Solver's", so it is not an invalid value there
    *[(n, lambda v, n=n: solve(Scene(duration=0.1), Grid(4, 1, 1), **{n: v}),
       st.one_of(not_a_number.filter(lambda v: v is not None), negative,
                 st.floats(1, 1e300), st.just(0.0)))
      for n in ("rtol", "atol")],
    *[(n, lambda v, n=n: Solver(**{n: v}),
       st.one_of(not_a_number, negative, st.floats(1, 1e300), st.just(0.0)))
      for n in ("rtol", "atol")],
    ("max_steps", lambda v: get_integrator("cvode", max_steps=v), not_an_integer),
    ("max_step", lambda v: get_integrator("cvode", max_step=v),
     st.one_of(not_a_number, negative)),
    ("krylov_dim", lambda v: get_integrator("cvode", krylov_dim=v), not_an_integer),
]


@settings(FAST, max_examples=300)
@given(case=st.sampled_from(range(len(CASES))), data=st.data())
@pytest.mark.slow
def test_random_invalid_parameters_raise_a_value_error_naming_them(case, data):
    name, make, bad = CASES[case]
    value = data.draw(bad, label=name)
    with pytest.raises(ValueError) as info:
        make(value)
    assert name in str(info.value)
