"""The manifest of an output folder, and single files added to a folder.

Every output folder holds ``provenance.json`` (:mod:`mol_drum.io.provenance`); its
``outputs`` list each file written (relative path -> size in bytes and SHA-256, or, for a
file too big to hash, size and modification time in ns recorded at writing). A file is
mol_drum's when it is listed and unchanged (the same hash; without a hash, the same size and
modification time): that alone decides what ``--force`` may replace
(:class:`mol_drum.io.runfolder.OutputFolder`) and what :func:`add_files` may overwrite.

A manifest is valid only when every entry is a plain relative path inside its folder: an
entry that is absolute, holds ``..`` (or ``.``, or an empty part), names the manifest itself,
or resolves outside the folder through a symbolic link makes the whole manifest invalid
(:func:`manifest_problem` names it), and an invalid manifest vouches for nothing.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from ._hidden import hidden_path, name_hash, owner_dead, parse_hidden, probe_writable
from .provenance import Provenance, clean_text, dumps, file_digest

__all__ = ["MANIFEST", "add_files", "check_add_files", "foreign_entries", "load_manifest",
           "manifest_problem", "output_entry", "read_manifest", "remove_written", "unchanged",
           "write_manifest"]

#: The record in every output folder; its ``outputs`` are the manifest of written files.
MANIFEST = "provenance.json"


def add_files(folder, writers: dict, *, provenance: Provenance | None = None) -> list[Path]:
    """Write single files into ``folder`` (created if missing), never over a user's file.

    Each file is written to a hidden temporary file (with the same suffix) and renamed over
    its name. An existing file is replaced only when the folder's manifest lists it
    unchanged; the manifest, if the folder has one, then lists the new files. Used by
    ``movie`` and ``plot``.

    Parameters
    ----------
    folder : str or path-like
    writers : dict of str -> callable ``(pathlib.Path) -> object``
        File name -> function writing that file at the path it is given.
    provenance : Provenance, optional
        Recorded in the manifest's ``updates``.

    Raises
    ------
    ValueError
        A file exists that mol_drum did not write (nothing is written then).
    """
    folder = Path(folder)
    manifest = check_add_files(folder, writers)
    listed = (manifest or {}).get("outputs", {})
    folder.mkdir(parents=True, exist_ok=True)
    _remove_stale_files(folder, list(writers))
    written = []
    for name, write in writers.items():
        path = folder / name
        tmp = hidden_path(path, "partial", suffix=Path(name).suffix)
        try:
            write(tmp)
            os.replace(tmp, path)
        except (OSError, ValueError) as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            # the user named path, not our hidden file: say so in their words
            why = (getattr(exc, "strerror", None) if isinstance(exc, OSError) else None) \
                or str(exc)
            why = why.replace(str(tmp), str(path)).replace(tmp.name, Path(name).name)
            kind = OSError if isinstance(exc, OSError) else ValueError
            raise kind(f"{clean_text(str(path))}: {clean_text(why)}") from exc
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        written.append(path)
    if manifest is not None:
        for path in written:
            listed[path.name] = output_entry(path)
        record = (provenance or Provenance("python")).to_dict("update")
        manifest.setdefault("updates", []).append(
            {k: record[k] for k in ("command", "argv", "created")}
            | {"files": [p.name for p in written]})
        manifest["outputs"] = listed
        tmp = hidden_path(folder / MANIFEST, "partial")
        tmp.write_text(dumps(manifest), encoding="utf-8")
        os.replace(tmp, folder / MANIFEST)
    return written


def check_add_files(folder, names) -> dict | None:
    """What :func:`add_files` checks before writing anything: no file of ``names`` in
    ``folder`` that mol_drum did not write, and the folder can be created and written (a
    hidden probe folder is made and removed). Returns the folder's valid manifest or None.

    Raises
    ------
    ValueError
        Naming the file or the folder, before any work (call it before drawing).
    """
    folder = Path(folder)
    manifest = read_manifest(folder) if folder.is_dir() else None
    listed = (manifest or {}).get("outputs", {})
    for name in names:
        path = folder / name
        if os.path.lexists(path) and not unchanged(path, listed.get(name)):
            raise ValueError(f"{clean_text(str(path))} exists and was not written by mol_drum "
                             "(or changed since): choose another file name, or move it away")
    base = folder
    while not os.path.lexists(base) and base != base.parent:
        base = base.parent
    shown = clean_text(str(folder))
    if not base.is_dir():
        raise ValueError(f"cannot write into {shown}: {clean_text(str(base))} is "
                         f"{'a broken link' if base.is_symlink() else 'a file'}, not a folder")
    probe_writable(base, "probe", f"cannot write into {shown}: {clean_text(str(base))} is "
                   "not writable")
    return manifest


def read_manifest(folder) -> dict | None:
    """The parsed ``provenance.json`` of ``folder`` if it is a valid manifest, else None."""
    data, problem = load_manifest(folder)
    return None if problem else data


def load_manifest(folder) -> tuple[dict | None, str | None]:
    """``(data, None)`` for a valid manifest of ``folder``; ``(data or None, why)`` else
    (``why`` names the entry or the defect; data is None when there is no manifest)."""
    path = Path(folder) / MANIFEST
    try:
        if path.is_symlink() or not path.is_file():
            return None, f"no {MANIFEST}"
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None, f"{MANIFEST} is not readable JSON"
    return data, manifest_problem(folder, data)


def manifest_problem(folder, data) -> str | None:
    """Why ``data`` is not a valid manifest of ``folder`` (naming the entry), or None.

    Every key of ``outputs`` must be a relative POSIX path of plain names (no ``..``, no
    ``.``, no empty part, not the manifest) whose real path, links resolved, lies inside
    the folder's real path; every value a dict.
    """
    if not (isinstance(data, dict) and isinstance(data.get("outputs"), dict)):
        return f"{MANIFEST} has no \"outputs\" table"
    root = os.path.realpath(folder)
    for rel, entry in data["outputs"].items():
        shown = clean_text(str(rel))[:200]
        if not isinstance(entry, dict):
            return f"the entry {shown!r} of {MANIFEST} is not a table"
        parts = rel.split("/") if isinstance(rel, str) else [""]
        if (not isinstance(rel, str) or rel.startswith("/") or "\\" in rel or "\0" in rel
                or any(p in ("", ".", "..") for p in parts) or rel == MANIFEST):
            return (f"the entry {shown!r} of {MANIFEST} is not a plain relative path inside "
                    "the folder (absolute, or holding '..')")
        real = os.path.realpath(os.path.join(root, rel))
        if os.path.commonpath([root, real]) != root or real == root:
            return f"the entry {shown!r} of {MANIFEST} resolves outside the folder (a link)"
    return None


def output_entry(path) -> dict:
    """The manifest entry of a file just written: size and SHA-256, or (too big to hash,
    ``provenance.HASH_LIMIT``) size and modification time in ns."""
    entry = file_digest(path)
    if entry.get("sha256") is None:
        entry["mtime_ns"] = os.stat(path).st_mtime_ns
    return entry


def write_manifest(folder: Path, provenance: Provenance, what: str) -> list[str]:
    outputs = {}
    for path in sorted(_files(folder)):
        rel = path.relative_to(folder).as_posix()
        if rel != MANIFEST:
            outputs[rel] = output_entry(path)
    (folder / MANIFEST).write_text(dumps(provenance.to_dict(what, outputs)),
                                   encoding="utf-8")
    return list(outputs)


def _files(folder: Path):
    for root, dirs, files in os.walk(folder):
        for name in files:
            yield Path(root) / name


def unchanged(path: Path, entry) -> bool:
    """Whether ``path`` is a regular file matching its manifest ``entry``: the same size and
    SHA-256, or, for an entry without a hash, the same size and modification time (ns)
    recorded at writing. An entry with neither vouches for nothing."""
    if not isinstance(entry, dict) or path.is_symlink() or not path.is_file():
        return False
    size, digest, mtime = entry.get("bytes"), entry.get("sha256"), entry.get("mtime_ns")
    if not isinstance(size, int) or isinstance(size, bool):
        return False
    try:
        if digest is None:          # too big to hash at writing: size and mtime decide
            st = path.stat()
            return (isinstance(mtime, int) and not isinstance(mtime, bool)
                    and st.st_size == size and st.st_mtime_ns == mtime)
        now = file_digest(path)
    except OSError:
        return False
    return now["bytes"] == size and now["sha256"] == digest


def foreign_entries(folder: Path, manifest: dict) -> list[str]:
    """Entries of ``folder`` (relative paths) that its manifest does not account for."""
    listed = manifest["outputs"]
    dirs = {p for rel in listed for p in Path(rel).parents if str(p) != "."}
    out = []

    def walk(d: Path, rel: Path):
        for entry in sorted(d.iterdir()):
            name = (rel / entry.name).as_posix()
            if name == MANIFEST:
                continue
            if entry.is_dir() and not entry.is_symlink() and Path(name) in dirs:
                walk(entry, rel / entry.name)
            elif not unchanged(entry, listed.get(name)):
                out.append(clean_text(name))
    walk(folder, Path())
    return out


def remove_written(folder: Path) -> list[str]:
    """Delete the files of ``folder`` that its manifest lists unchanged, then every folder
    left empty; returns the entries kept (relative paths). Never recursive otherwise."""
    manifest = read_manifest(folder)
    if manifest is None:                # an empty folder (the check refused anything else)
        with contextlib.suppress(OSError):
            folder.rmdir()
        return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
    kept = set(foreign_entries(folder, manifest))
    for rel in manifest["outputs"]:
        path = folder / rel
        if rel not in kept and unchanged(path, manifest["outputs"][rel]):
            path.unlink()
    (folder / MANIFEST).unlink()
    for root, _, _ in sorted(os.walk(folder), key=lambda w: -len(w[0])):
        with contextlib.suppress(OSError):
            os.rmdir(root)              # only succeeds on an empty folder
    return sorted(kept)


def _remove_stale_files(folder: Path, names) -> None:
    """Delete the temporary files of ``names`` left in ``folder`` by dead processes."""
    keys = {name_hash(n) for n in names}
    for entry in folder.iterdir():
        m = parse_hidden(entry.name)
        if m is not None and m["target"] in keys and entry.is_file() \
                and not entry.is_symlink() and owner_dead(m["owner"], m["pid"], m["start"]):
            entry.unlink(missing_ok=True)
