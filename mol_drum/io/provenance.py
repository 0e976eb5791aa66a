"""Where an output came from: one provenance record for every command that writes a folder.

Every output folder (``run``, ``sweep``, ``fit``, ``track``, ``analyse``, ``compare``, the
validation's ``--out``) holds ``provenance.json``, written by
:class:`mol_drum.io.runfolder.OutputFolder` from a :class:`Provenance`:

==============  ================================================================
``what``        the kind of folder ("run", "sweep", "fit", ...)
``command``     the command that wrote it ("run", "sweep", ...; "python" from the API)
``argv``        its command line, or None from Python
``versions``    mol_drum, numpy, scipy, scikit-sundae, sparse, matplotlib (and the
                extras given), ``python`` and ``platform``
``inputs``      files read: path, size in bytes and SHA-256 (files up to 256 MiB)
``timing``      ``started`` (UTC), ``wall_s`` from the start to the write
``created``     when the folder was written (UTC)
``outputs``     every file written, relative path -> size and SHA-256: the manifest
                that decides what ``--force`` may replace
==============  ================================================================

:func:`dumps` is the one JSON encoder of the package: numpy scalars and arrays, tuples,
paths and objects with ``to_dict()`` become plain JSON, and non-finite floats become
``null`` (strict JSON has no NaN).
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
import os
import platform
import time
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = [
    "DEPENDENCIES",
    "Provenance",
    "clean_text",
    "dumps",
    "file_digest",
    "jsonable",
    "versions",
    "write_json",
]

#: Distributions whose versions every record holds.
DEPENDENCIES = ("mol_drum", "numpy", "scipy", "scikit-sundae", "sparse", "matplotlib")

#: Inputs larger than this are recorded by size only (hashing them would cost real time).
HASH_LIMIT = 256 * 2**20


def versions(extra=()) -> dict:
    """``{distribution: version or None}`` for :data:`DEPENDENCIES` and ``extra``, plus
    ``python`` and ``platform``."""
    out = {}
    for dist in (*DEPENDENCIES, *extra):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    out["python"] = platform.python_version()
    out["platform"] = platform.platform()
    return out


def file_digest(path, limit: int = HASH_LIMIT) -> dict:
    """``{"bytes": size, "sha256": hex or None}`` of a file (no hash above ``limit`` bytes)."""
    path = Path(path)
    size = path.stat().st_size
    if size > limit:
        return {"bytes": size, "sha256": None}
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"bytes": size, "sha256": h.hexdigest()}


def _utc(seconds: float | None = None) -> str:
    return datetime.datetime.fromtimestamp(
        time.time() if seconds is None else seconds,
        datetime.UTC).isoformat(timespec="seconds")


class Provenance:
    """What made an output: started when the command starts, written with the folder.

    Parameters
    ----------
    command : str
        The command ("run", "sweep", "fit", "track", "analyse", "compare", "validate"), or
        "python" for the Python API.
    argv : sequence of str, optional
        The command line (stored as text safe to encode, :func:`clean_text`).
    inputs : sequence of path-like
        Files the command reads (scene files, diagrams, images); hashed now, before the
        work, so the record describes what was read.
    extra_versions : sequence of str
        More distributions to record (a sweep on dask records dask and distributed).
    """

    def __init__(self, command: str, argv=None, inputs=(), extra_versions=()):
        self.command = command
        self.argv = None if argv is None else [clean_text(str(a)) for a in argv]
        self.started = time.time()
        self._clock = time.perf_counter()
        self.extra_versions = tuple(extra_versions)
        self.inputs = []
        for path in inputs:
            if path is None:
                continue
            entry = {"path": clean_text(os.path.abspath(path))}
            try:
                entry.update(file_digest(path))
            except OSError as exc:
                entry["error"] = exc.strerror or str(exc)
            self.inputs.append(entry)

    def to_dict(self, what: str, outputs: dict | None = None) -> dict:
        """The record of a folder of kind ``what`` with its ``outputs`` manifest."""
        return {"what": what, "command": self.command, "argv": self.argv,
                "versions": versions(self.extra_versions), "inputs": self.inputs,
                "timing": {"started": _utc(self.started),
                           "wall_s": round(time.perf_counter() - self._clock, 3)},
                "created": _utc(), "outputs": outputs or {}}


def clean_text(text: str) -> str:
    """``text`` with the undecodable bytes of a file name (lone surrogates) replaced by
    U+FFFD, so that it can be written as UTF-8 (a Latin-1 file name, say)."""
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        pass
    try:
        raw = text.encode("utf-8", "surrogateescape")
    except UnicodeEncodeError:
        raw = text.encode("utf-8", "surrogatepass")
    return raw.decode("utf-8", "replace")


def jsonable(value):
    """``value`` as plain JSON data (dict, list, str, int, float, bool, None).

    numpy scalars and arrays, tuples and sets, paths, dataclasses and objects with
    ``to_dict()`` are converted; non-finite floats become None; text is :func:`clean_text`.
    Anything else is a TypeError naming its type.
    """
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, str):
        return clean_text(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, dict):
        return {clean_text(str(k)): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset, np.ndarray)):
        return [jsonable(v) for v in (value.tolist() if isinstance(value, np.ndarray)
                                      else value)]
    if isinstance(value, os.PathLike):
        return clean_text(os.fspath(value))
    if hasattr(value, "to_dict"):
        return jsonable(value.to_dict())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def dumps(data) -> str:
    """``data`` as indented strict JSON text (:func:`jsonable`), ending in a newline."""
    return json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"


def write_json(path, data) -> Path:
    """Write :func:`dumps` of ``data`` to ``path`` as UTF-8; returns the path."""
    path = Path(path)
    path.write_text(dumps(data), encoding="utf-8")
    return path
