"""A resumable store of finished sweep points: one small file per point, named by a hash.

``point-<key>.json`` holds the point's parameters and what was observed; with full Results
kept, the Result is saved beside it in ``point-<key>/`` (:func:`mol_drum.io.export.save`).
The key hashes everything that makes the point's answer: the scene after the point's
changes, the grid, the solve options and the observer's name. So a changed base scene, grid
or option never reuses an old answer, and re-running a sweep skips exactly the points already
stored. Each file is written to a temporary name and renamed, so an interrupted write leaves
no half file; a file that does not parse, or whose key does not match its name, is ignored
and its point recomputed.

Only successful points are stored: re-running retries the failed ones.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..io.export import save
from ..io.reading import load

__all__ = ["PointStore", "point_key"]

_FORMAT = 1


def point_key(scene, grid, solve_options: dict, observer: str) -> str:
    """A 16-hex-digit hash of what determines a point's answer.

    ``repr`` of the frozen dataclasses writes every float with ``repr`` (exact); a callable
    initial condition makes the key differ between sessions (its repr holds an address), so
    such points are recomputed rather than wrongly reused.
    """
    text = repr((_FORMAT, scene, grid, sorted(solve_options.items()), observer))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class PointStore:
    """The folder of a sweep's finished points (created when missing; nothing is deleted).

    Parameters
    ----------
    folder : str or path-like
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise ValueError(f"out = {str(self.folder)!r} is a file, not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)

    def _json(self, key: str) -> Path:
        return self.folder / f"point-{key}.json"

    def get(self, key: str, with_result: bool = False):
        """``(observed, result)`` stored under ``key``, or None when missing or unreadable."""
        try:
            data = json.loads(self._json(key).read_text(encoding="utf-8"))
            if data.get("key") != key or data.get("format") != _FORMAT:
                return None
            observed = _decode(data["observed"])
            result = load(self.folder / f"point-{key}") if with_result else None
        except (OSError, ValueError, KeyError, TypeError):
            return None
        return observed, result

    def put(self, key: str, params: dict, observed: Any, result=None) -> None:
        """Store one finished point (its Result too when given)."""
        text = json.dumps({"format": _FORMAT, "key": key, "params": _encode(params),
                           "observed": _encode(observed)}, indent=1)
        if result is not None:
            folder = self.folder / f"point-{key}"
            tmp = self._tmp(folder.name)
            save(result, tmp)
            if folder.exists():
                shutil.rmtree(folder)       # an unreadable leftover of our own (point-<key>)
            os.rename(tmp, folder)
        tmp = self._tmp(self._json(key).name)
        tmp.write_text(text + "\n", encoding="utf-8")
        os.replace(tmp, self._json(key))

    def _tmp(self, name: str) -> Path:
        return self.folder / f".{name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"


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


def _decode(value):
    if isinstance(value, dict):
        if "dict" in value:
            return {k: _decode(v) for k, v in value["dict"].items()}
        if "array" in value:
            return np.array(value["array"], dtype=value["dtype"])
        if "list" in value:
            return [_decode(v) for v in value["list"]]
        if "tuple" in value:
            return tuple(_decode(v) for v in value["tuple"])
        raise ValueError(f"unknown stored value {value!r}")
    return value
