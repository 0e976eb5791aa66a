"""The sweep store cannot return a wrong answer (reliability-2 N2, N9): the key covers the
observer's code, closure and bound arguments, the solve options after defaults and the
package; a damaged or foreign entry is recomputed and reported, never trusted."""

import functools
import importlib
import json
import threading
import warnings

import numpy as np
import pytest

import mol_drum
from mol_drum import Grid, Observe, Scene
from mol_drum.batch import store as store_module
from mol_drum.batch import sweep
from mol_drum.batch.identity import observer_identity
from mol_drum.batch.store import PointStore, point_key, resolve_options
from mol_drum.numerics.method import Solver
from mol_drum.numerics.schemes import DEFAULT_SCHEME

# the module, not the function of the same name that mol_drum.batch exports
sweep_module = importlib.import_module("mol_drum.batch.sweeping")

GRID = Grid(40, 3, 2)
ONE = {"diffusion.surface_axial": [20.0]}
TWO = {"diffusion.surface_axial": [20.0, 40.0]}


@pytest.fixture(scope="module")
def scene():
    return Scene(duration=0.2, observe=Observe(diagram_every=0.05))


def _quantile(result, q):
    return {"value": float(np.quantile(result.diagram, q))}


def test_two_lambdas_do_not_share_answers(scene, tmp_path):
    """The review's case: max then min into one store gave the max twice."""
    high = sweep(scene, TWO, GRID, measure=lambda r: {"value": r.diagram.max()}, out=tmp_path)
    low = sweep(scene, TWO, GRID, measure=lambda r: {"value": r.diagram.min()}, out=tmp_path)
    assert low.stats["reused"] == 0
    assert np.all(low.observed["value"] < high.observed["value"])


def test_partials_with_other_arguments_do_not_share_answers(scene, tmp_path):
    a = sweep(scene, ONE, GRID, measure=functools.partial(_quantile, q=0.9), out=tmp_path)
    b = sweep(scene, ONE, GRID, measure=functools.partial(_quantile, q=0.1), out=tmp_path)
    assert b.stats["reused"] == 0 and b.observed["value"][0] < a.observed["value"][0]
    again = sweep(scene, ONE, GRID, measure=functools.partial(_quantile, q=0.1), out=tmp_path)
    assert again.stats["reused"] == 1 and again.observed["value"][0] == b.observed["value"][0]


def _closure(q):
    return lambda r: _quantile(r, q)


def _source(body: str, constant: float = 1.0):
    """A function named ``observe`` in a module ``user``, as if edited between sessions."""
    namespace = {"__name__": "user", "C": constant}
    exec(f"def observe(r):\n    return {body}\n", namespace)
    return namespace["observe"]


@pytest.mark.parametrize("one, other", [
    (_closure(0.9), _closure(0.1)),                                   # closure cells
    (_source("r.diagram.max()"), _source("r.diagram.min()")),         # edited body
    (_source("r.diagram.max() * C", 1.0), _source("r.diagram.max() * C", 2.0)),  # a global
    (_source("r.diagram.max() + 1"), _source("r.diagram.max() + 2")),  # a constant
    (functools.partial(_quantile, 0.5), functools.partial(_quantile, q=0.5)),
])
def test_observer_identity_sees_what_it_computes(one, other):
    assert observer_identity(one) != observer_identity(other)
    assert observer_identity(one) == observer_identity(one)


def test_same_code_same_identity():
    assert observer_identity(_source("r.diagram.max()")) == \
        observer_identity(_source("r.diagram.max()"))
    assert observer_identity(_closure(0.5)) == observer_identity(_closure(0.5))


class _Quantile:
    def __init__(self, q):
        self.q = q

    def __call__(self, result):
        return _quantile(result, self.q)


def test_callable_objects_and_bound_methods_by_value():
    assert observer_identity(_Quantile(0.1)) != observer_identity(_Quantile(0.9))
    assert observer_identity(_Quantile(0.1).__call__) != \
        observer_identity(_Quantile(0.9).__call__)
    assert observer_identity(_Quantile(0.1)) == observer_identity(_Quantile(0.1))


@pytest.mark.parametrize("make", [
    lambda: (lambda lock: (lambda r: lock))(threading.Lock()),
    lambda: functools.partial(_quantile, q=threading.Lock()),
    lambda: _Quantile(threading.Lock()),
])
def test_unidentifiable_observer_refused_before_solving(scene, tmp_path, make, monkeypatch):
    calls = []
    monkeypatch.setattr(sweep_module, "solve", lambda *a, **k: calls.append(1))
    with pytest.raises(ValueError, match="observe .* cannot be identified"):
        sweep(scene, ONE, GRID, measure=make(), out=tmp_path)
    assert calls == []


def test_unidentifiable_observer_runs_without_a_store(scene):
    lock = threading.Lock()
    s = sweep(scene, ONE, GRID, measure=lambda r: {"locked": float(lock.locked())})
    assert not s.errors and s.observed["locked"][0] == 0.0


def test_key_holds_the_options_after_defaults(scene, monkeypatch):
    """An explicit default is the same point; another default (an older release whose
    default scheme was upwind) is not."""
    base = point_key(scene, GRID, {}, _quantile)
    assert point_key(scene, GRID, {"scheme": DEFAULT_SCHEME}, _quantile) == base
    assert point_key(scene, GRID, {"integrator": "cvode-gmres-radial"}, _quantile) == base
    assert point_key(scene, GRID, {"rtol": 1e-4}, _quantile) != base
    assert point_key(scene, GRID, {"max_steps": 10}, _quantile) != base
    defaults = ("upwind", *Solver.__init__.__defaults__[1:])
    monkeypatch.setattr(Solver.__init__, "__defaults__", defaults)
    assert point_key(scene, GRID, {}, _quantile) != base


def test_key_holds_the_package_version_and_source(scene, monkeypatch):
    base = point_key(scene, GRID, {}, _quantile)
    store_module._package_identity.cache_clear()
    monkeypatch.setattr(mol_drum, "__version__", "0.0.1-older")
    try:
        assert point_key(scene, GRID, {}, _quantile) != base
    finally:
        store_module._package_identity.cache_clear()


@pytest.mark.parametrize("options, name", [
    ({"scheme": "bogus"}, "scheme"), ({"foo": 1}, "foo"), ({"rtol": "1e-3"}, "rtol"),
    ({"atol": True}, "atol"), ({"symmetry": 1}, "symmetry"), ({"grid": GRID}, "grid"),
    ({"integrator": "nope"}, "integrator"), ({"memory_limit": "1G"}, "memory_limit"),
])
def test_resolve_options_refuses_bad_options(options, name):
    with pytest.raises(ValueError, match=name):
        resolve_options(options)


DAMAGES = {
    "a list": "[]",
    "observed not a dict": '{{"format": {f}, "key": "{k}", "params": {{}}, '
                           '"observed": {{"dict": 5}}}}',
    "an unknown tag": '{{"format": {f}, "key": "{k}", "params": {{}}, '
                      '"observed": {{"set": [1]}}}}',
    "a bad dtype": '{{"format": {f}, "key": "{k}", "params": {{}}, '
                   '"observed": {{"array": [1], "dtype": "object"}}}}',
    "a ragged array": '{{"format": {f}, "key": "{k}", "params": {{}}, '
                      '"observed": {{"array": [[1], [1, 2]], "dtype": "float64"}}}}',
    "another key": '{{"format": {f}, "key": "0000000000000000", "params": {{}}, '
                   '"observed": {{"dict": {{"value": 1.0}}}}}}',
    "another format": '{{"format": 1, "key": "{k}", "params": {{}}, '
                      '"observed": {{"dict": {{"value": 1.0}}}}}}',
    "no observed": '{{"format": {f}, "key": "{k}", "params": {{}}}}',
    "truncated": '{{"format": {f}, "key": "{k}", "par',
    "a list for dict": '{{"format": {f}, "key": "{k}", "params": {{}}, '
                       '"observed": {{"dict": [1, 2]}}}}',
}


@pytest.mark.parametrize("damage", sorted(DAMAGES) + ["not utf-8"])
def test_damaged_entry_is_recomputed_and_reported(scene, tmp_path, damage):
    fresh = sweep(scene, ONE, GRID, measure=_quantile_half, out=tmp_path)
    (path,) = tmp_path.glob("point-*.json")
    key = path.stem.removeprefix("point-")
    if damage == "not utf-8":
        path.write_bytes(b'{"format": \xff\xfe}')
    else:
        path.write_text(DAMAGES[damage].format(f=store_module._FORMAT, k=key),
                        encoding="utf-8")
    with pytest.warns(UserWarning, match=f"{path.name} is not trusted"):
        again = sweep(scene, ONE, GRID, measure=_quantile_half, out=tmp_path)
    assert again.stats["reused"] == 0 and not again.errors
    assert again.observed["value"][0] == fresh.observed["value"][0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # repaired: reused without a report
        third = sweep(scene, ONE, GRID, measure=_quantile_half, out=tmp_path)
    assert third.stats["reused"] == 1


def _quantile_half(result):
    return _quantile(result, 0.5)


def test_failed_write_leaves_no_temporary_file(tmp_path, monkeypatch):
    store = PointStore(tmp_path)

    def full_disk(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store_module.os, "replace", full_disk)
    with pytest.raises(OSError):
        store.put("0123456789abcdef", {"a": 1.0}, {"value": 1.0})
    assert list(tmp_path.iterdir()) == []


def test_stored_values_round_trip(tmp_path):
    store = PointStore(tmp_path)
    value = {"a": np.arange(3.0), "b": [1, (2.0, "x")], "c": None, "d": float("nan")}
    store.put("0123456789abcdef", {"p": 1.0}, value)
    got, _ = store.get("0123456789abcdef")
    np.testing.assert_array_equal(got["a"], value["a"])
    assert got["b"] == [1, (2.0, "x")] and got["c"] is None and np.isnan(got["d"])
    assert json.loads((tmp_path / "point-0123456789abcdef.json").read_text())["format"] == \
        store_module._FORMAT
