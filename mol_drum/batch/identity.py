"""What a sweep observer computes, as a hash: the observer's part of a store key.

Used by :func:`mol_drum.batch.store.point_key`, so that two observers share stored answers
only when they compute the same thing: two lambdas, two ``functools.partial`` of one
function with other arguments, or a function whose body was edited between sessions all
get different identities.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import pickle
import sysconfig
import types
from pathlib import Path

import numpy as np

__all__ = ["observer_identity"]


def observer_identity(observe) -> str:
    """A sha256 of what makes ``observe`` compute what it computes.

    Covered: the qualified name; the code (bytecode, constants, names, nested functions);
    defaults and keyword defaults; closure cells; the module globals the code reads;
    ``functools.partial`` arguments; the instance of a bound method or of a callable object
    (by value: its attributes, or its pickle); helper functions and classes from the user's
    files, followed recursively. Functions of installed libraries (numpy, mol_drum, ...) are
    named, their versions being covered by the package identity for mol_drum.

    Raises
    ------
    ValueError
        ``observe`` holds a value that cannot be identified by value (an open file, a lock,
        a generator, ...): a store would have to guess, so it refuses.
    """
    try:
        return hashlib.sha256(repr(_ident(observe, set())).encode(
            "utf-8", "surrogateescape")).hexdigest()
    except (_Unidentified, RecursionError) as exc:
        raise ValueError(f"observe = {observe!r} cannot be identified for the sweep store "
                         f"({exc}); make it a module-level function of plain values, or "
                         "sweep without out (no store)") from None


class _Unidentified(Exception):
    pass


_PLAIN = (type(None), bool, int, float, complex, str, bytes, type(Ellipsis))


def _library_paths() -> tuple[str, ...]:
    paths = {sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib", "purelib", "platlib")}
    paths.add(str(Path(__file__).resolve().parents[1]))   # mol_drum: the package identity
    return tuple(os.path.realpath(p) for p in paths)


def _is_library(obj) -> bool:
    try:
        file = inspect.getfile(obj)
    except (TypeError, OSError):
        return True                          # builtins, C extensions
    return os.path.realpath(file).startswith(_library_paths())


def _code(code: types.CodeType):
    consts = tuple(_code(c) if isinstance(c, types.CodeType) else (type(c).__name__, repr(c))
                   for c in code.co_consts)
    return (hashlib.sha256(code.co_code).hexdigest(), consts, code.co_names,
            code.co_varnames, code.co_freevars)


def _names(code: types.CodeType) -> set:
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _names(c)
    return names


def _ident(value, seen: set):
    """A repr-able description of ``value`` that changes when what it computes may change."""
    if isinstance(value, _PLAIN):
        return type(value).__name__, repr(value)
    if isinstance(value, np.ndarray):
        return ("ndarray", str(value.dtype), value.shape,
                hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest())
    if isinstance(value, np.generic):
        return type(value).__name__, repr(value.item())
    if isinstance(value, (tuple, list)):
        return type(value).__name__, [_ident(v, seen) for v in value]
    if isinstance(value, (set, frozenset)):
        return type(value).__name__, sorted(repr(_ident(v, seen)) for v in value)
    if isinstance(value, dict):
        return "dict", sorted((repr(_ident(k, seen)), repr(_ident(v, seen)))
                              for k, v in value.items())
    if isinstance(value, types.ModuleType):
        return "module", value.__name__
    if isinstance(value, functools.partial):
        return ("partial", _ident(value.func, seen), _ident(value.args, seen),
                _ident(value.keywords, seen))
    if isinstance(value, types.MethodType):
        return "method", _ident(value.__func__, seen), _ident(value.__self__, seen)
    if isinstance(value, (types.FunctionType, type)):
        name = (getattr(value, "__module__", "?"), getattr(value, "__qualname__", "?"))
        if _is_library(value) or id(value) in seen:
            return "named", name
        seen.add(id(value))
        if isinstance(value, type):
            return "class", name, [b.__qualname__ for b in value.__mro__], _ident(
                {k: v for k, v in vars(value).items() if not k.startswith("__")
                 or k in ("__call__", "__init__")}, seen)
        return _function(value, name, seen)
    if isinstance(value, (types.BuiltinFunctionType, types.BuiltinMethodType)):
        return "builtin", getattr(value, "__module__", None), value.__qualname__, _ident(
            getattr(value, "__self__", None) if not isinstance(
                getattr(value, "__self__", None), types.ModuleType) else None, seen)
    if isinstance(value, np.ufunc):
        return "ufunc", value.__name__
    return _instance(value, seen)


def _function(fn, name, seen):
    code = fn.__code__
    cells = []
    for cell in fn.__closure__ or ():
        try:
            cells.append(_ident(cell.cell_contents, seen))
        except ValueError:                   # an empty cell
            cells.append("<empty>")
    globals_read = {n: fn.__globals__[n] for n in sorted(_names(code)) if n in fn.__globals__}
    return ("function", name, _code(code), _ident(fn.__defaults__, seen),
            _ident(fn.__kwdefaults__, seen), cells, _ident(globals_read, seen))


def _instance(value, seen):
    """A callable object or a bound value: its class and its state, by value."""
    cls = _ident(type(value), seen)
    state = getattr(value, "__dict__", None)
    if state is not None and not hasattr(type(value), "__slots__"):
        return "instance", cls, _ident(state, seen)
    try:
        data = pickle.dumps(value, protocol=4)
    except Exception as exc:  # noqa: BLE001 (pickling arbitrary objects fails arbitrarily)
        raise _Unidentified(f"it holds a {type(value).__name__}, which has no value to "
                            f"compare ({type(exc).__name__})") from None
    return "pickled", cls, hashlib.sha256(data).hexdigest()
