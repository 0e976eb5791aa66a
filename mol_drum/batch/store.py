"""A resumable store of finished sweep points: one small file per point, named by a hash.

``point-<key>.json`` holds the point's parameters and what was observed; with full Results
kept, the Result is saved beside it in ``point-<key>/`` (:func:`mol_drum.io.export.save`).

The key (:func:`point_key`) hashes everything that decides the point's answer, so the store
never hands back an answer computed under other conditions:

- the scene after the point's changes and the grid (``repr`` of the frozen dataclasses
  writes every float exactly);
- the solve options *after defaults are applied* (:func:`resolve_options`): the whole
  :class:`~mol_drum.numerics.method.Solver` (``to_dict``: scheme, integrator, its options,
  tolerances) and symmetry; so a default that changes between releases, or an option
  spelled out that equals the default, is handled;
- the package: ``mol_drum.__version__`` and a hash of the package's source, so edited code
  never reuses answers of the old code;
- the observer (:func:`observer_identity`): its qualified name, a hash of its code, its
  defaults, closure cells, the globals it reads and, for ``functools.partial`` and bound
  methods, the bound arguments; helpers it calls from the user's own files are followed.
  An observer that cannot be identified is refused with a ValueError, not stored under a
  guess.

Each file is written to a temporary name and renamed, so an interrupted write leaves no half
file. Each entry carries the SHA-256 of its content (key, parameters, observation), and
the observation is checked against the observer's schema where it has one (the default
summaries: exactly their names, each a real number). A file that does not parse, holds
values of the wrong type, whose hash does not match (edited by hand), that does not fit the
schema, or whose key or format does not match its name is *reported* (a ``UserWarning``
naming the file, and :attr:`PointStore.problems`) and its point recomputed: it is never
trusted, and never changes the sweep's columns.

:meth:`PointStore.check_writable` probes the folder; a sweep calls it before its first
point whenever a point is to be solved.

Only successful points are stored: re-running retries the failed ones.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
import os
import secrets
import shutil
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import require_flag, require_number
from ..io.export import save_files
from ..io.reading import load
from .identity import observer_identity

__all__ = ["PointStore", "observer_identity", "point_key", "resolve_options"]

_FORMAT = 3


def point_key(scene, grid, solve_options: dict, observe) -> str:
    """A 16-hex-digit hash of everything that decides a point's answer.

    Parameters
    ----------
    scene : Scene
        The point's scene (after its changes).
    grid : Grid
        The point's grid.
    solve_options : dict
        Keyword options of :func:`mol_drum.solve`, as passed (defaults are applied here).
    observe : callable
        The function run on each Result (see :func:`observer_identity`).

    Raises
    ------
    ValueError
        A bad solve option, or an observer that cannot be identified.
    """
    text = repr((_FORMAT, _package_identity(), scene, grid,
                 sorted(resolve_options(solve_options).items()), observer_identity(observe)))
    return hashlib.sha256(text.encode("utf-8", "surrogateescape")).hexdigest()[:16]


def resolve_options(solve_options: dict) -> dict:
    """The solve options that decide an answer, with :func:`mol_drum.solve`'s defaults applied:
    ``{"solver": Solver.to_dict(), "symmetry": ...}``, the Solver after its shorthands and
    integrator options are folded in (:func:`mol_drum.run.solve.solver_of`).

    Also the up-front check of a sweep's options: every bad option is a ValueError naming it
    (an unknown scheme or integrator, an option the integrator does not take, a tolerance
    that is not a number in (0, 1), a symmetry that is not None/True/False). ``progress``
    and ``memory_limit`` do not change an answer and are left out.
    """
    from ..run.solve import SHORTHANDS, solve, solver_of

    if not isinstance(solve_options, dict):
        raise ValueError(f"solve options must be a dict, got {type(solve_options).__name__}")
    signature = inspect.signature(solve)
    fixed = [n for n, p in signature.parameters.items() if p.kind is p.POSITIONAL_OR_KEYWORD]
    clash = sorted(set(solve_options) & set(fixed))
    if clash:
        raise ValueError(f"{clash[0]} is not a solve option of a sweep (it is set per point)")
    keywords = {n for n, p in signature.parameters.items() if p.kind is p.KEYWORD_ONLY}
    options = dict(solve_options)
    solver = options.pop("solver", None)
    shorthands = {k: options.pop(k) for k in SHORTHANDS if k in options}
    args = {k: options.pop(k) for k in list(options) if k in keywords}
    solver = solver_of(solver, **shorthands, **options)      # options: the integrator's
    if args.get("memory_limit") not in (None, float("inf")):
        require_number("memory_limit", args["memory_limit"], 0, lo_open=True, unit="bytes")
    symmetry = args.get("symmetry")
    if symmetry is not None:
        symmetry = require_flag("symmetry", symmetry)
    return {"solver": solver.to_dict(), "symmetry": symmetry}


@functools.lru_cache(maxsize=1)
def _package_identity() -> tuple[str, str]:
    """(``mol_drum.__version__``, sha256 of the package's Python source)."""
    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    version = getattr(sys.modules[__name__.split(".")[0]], "__version__", "?")
    return version, digest.hexdigest()


class PointStore:
    """The folder of a sweep's finished points (created when missing; nothing is deleted).

    Parameters
    ----------
    folder : str or path-like
    label : str
        How messages name the store ("sweep store", "--store").

    Raises
    ------
    ValueError
        The folder is a file or cannot be created.
    """

    def __init__(self, folder, label: str = "sweep store"):
        self.folder = Path(folder)
        self.label = label
        if self.folder.exists() and not self.folder.is_dir():
            raise ValueError(f"{label} {self.folder} is a file, not a folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"{label} {self.folder} cannot be created "
                             f"({exc.strerror or exc}): choose another folder") from None
        #: Entries found damaged or foreign (file: why), each recomputed.
        self.problems: list[str] = []

    def _json(self, key: str) -> Path:
        return self.folder / f"point-{key}.json"

    def check_writable(self) -> None:
        """Create and remove a hidden probe file; ValueError naming the store if it fails."""
        probe = self._tmp("probe")
        try:
            os.close(os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
        except OSError as exc:
            raise ValueError(f"{self.label} {self.folder} cannot be written "
                             f"({exc.strerror or exc}), and points are to be solved: make it "
                             "writable or choose another store") from None
        probe.unlink(missing_ok=True)

    def get(self, key: str, with_result: bool = False, schema=None):
        """``(observed, result)`` stored under ``key``, or None when missing or not trusted.

        A file that cannot be read, does not parse, holds values of the wrong types, whose
        content hash does not match, that does not fit ``schema``, was written by another
        store format or holds another key is reported (a UserWarning naming it;
        :attr:`problems`) and treated as missing, so its point is recomputed.

        Parameters
        ----------
        key : str
        with_result : bool
            Also load the saved Result.
        schema : sequence of str, optional
            The observation must be a dict of exactly these names, each a real number
            (the default summaries); None: any observation ``_encode`` can write.
        """
        path = self._json(key)
        if not path.exists():
            return None
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(data, dict):
                raise ValueError(f"it holds a JSON {type(data).__name__}, not a stored point")
            if data.get("format") != _FORMAT:
                raise ValueError(f"its format {data.get('format')!r} is not {_FORMAT} "
                                 "(written by another mol_drum version)")
            if data.get("key") != key:
                raise ValueError(f"it holds the point {data.get('key')!r}, not {key!r} "
                                 "(a file copied or renamed from elsewhere)")
            for part in ("params", "observed"):
                if part not in data:
                    raise ValueError(f"it has no {part!r}")
            if data.get("sha256") != _digest(key, data["params"], data["observed"]):
                raise ValueError("its content does not match its hash (edited by hand?)")
            _decode(data["params"])
            observed = _decode(data["observed"])
            if schema is not None:
                _check_schema(observed, schema)
            result = load(self.folder / f"point-{key}") if with_result else None
        except (OSError, ValueError, TypeError, KeyError, AttributeError,
                RecursionError) as exc:
            self._report(path, exc)
            return None
        return observed, result

    def _report(self, path: Path, exc: BaseException) -> None:
        why = str(exc) or type(exc).__name__
        self.problems.append(f"{path}: {why}")
        warnings.warn(f"sweep store: {path} is not trusted ({why}); its point is recomputed",
                      UserWarning, stacklevel=3)

    def put(self, key: str, params: dict, observed: Any, result=None) -> None:
        """Store one finished point (its Result too when given); nothing half-written is
        left when it fails (a full disk, an observation that cannot be stored)."""
        params, observed_ = _encode(params), _encode(observed)
        text = json.dumps({"format": _FORMAT, "key": key, "params": params,
                           "observed": observed_,
                           "sha256": _digest(key, params, observed_)}, indent=1)
        if result is not None:
            folder = self.folder / f"point-{key}"
            tmp = self._tmp(folder.name)
            try:
                save_files(result, tmp)
                if folder.exists():
                    shutil.rmtree(folder)   # an unreadable leftover of our own (point-<key>)
                os.rename(tmp, folder)
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise
        tmp = self._tmp(self._json(key).name)
        try:
            tmp.write_text(text + "\n", encoding="utf-8")
            os.replace(tmp, self._json(key))
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def _tmp(self, name: str) -> Path:
        return self.folder / f".{name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"


def _digest(key, params, observed) -> str:
    """SHA-256 of an entry's content (its encoded key, parameters and observation)."""
    text = json.dumps([key, params, observed], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8", "surrogateescape")).hexdigest()


def _check_schema(observed, names) -> None:
    """ValueError unless ``observed`` is ``{name: real number}`` for exactly ``names``."""
    if not isinstance(observed, dict):
        raise ValueError(f"it holds a {type(observed).__name__}, not the summaries")
    missing = [n for n in names if n not in observed]
    extra = [str(n) for n in observed if n not in names]
    if missing or extra:
        raise ValueError(f"its summaries differ from the observer's (missing {missing[:3]}, "
                         f"unexpected {extra[:3]})")
    for name, value in observed.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"its {name} is {_short(value)}, not a number")


def _encode(value):
    """JSON form of an observation: dicts, lists, numbers, strings and numpy arrays."""
    if isinstance(value, dict):
        return {"dict": {str(k): _encode(v) for k, v in value.items()}}
    if isinstance(value, np.ndarray):
        return {"array": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, (list, tuple)):
        return {"list" if isinstance(value, list) else "tuple": [_encode(v) for v in value]}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"an observed {type(value).__name__} cannot be stored in out; observe "
                    "must return numbers, strings, arrays, lists or dicts of them")


_DTYPE_KINDS = "biufcU"


def _decode(value):
    """The observation :func:`_encode` wrote; ValueError for anything it cannot have written."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if not isinstance(value, dict) or len(value) not in (1, 2):
        raise ValueError(f"unexpected stored value {_short(value)}")
    if set(value) == {"dict"} and isinstance(value["dict"], dict):
        return {k: _decode(v) for k, v in value["dict"].items()}
    if set(value) == {"array", "dtype"} and isinstance(value["array"], (list, int, float)) \
            and isinstance(value["dtype"], str):
        dtype = np.dtype(value["dtype"])
        if dtype.kind not in _DTYPE_KINDS:
            raise ValueError(f"unexpected stored dtype {value['dtype']!r}")
        return np.array(value["array"], dtype=dtype)
    for tag, kind in (("list", list), ("tuple", tuple)):
        if set(value) == {tag} and isinstance(value[tag], list):
            return kind(_decode(v) for v in value[tag])
    raise ValueError(f"unexpected stored value {_short(value)}")


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
