"""Output folders: the one routine every writing command uses (run, sweep, fit, track,
analyse, compare, the validation's ``--out``), and single files added to a folder (movie,
plot).

Use
---
Create the :class:`OutputFolder` before any work, so a folder that cannot be written is
refused at once; do the work; then hand it a function that writes everything into a folder::

    from mol_drum.io.provenance import Provenance
    from mol_drum.io.runfolder import OutputFolder

    out = OutputFolder(args.out, force=args.force, what="analysis",
                       provenance=Provenance("analyse", argv, inputs=[args.frames]))
    for note in out.notes:          # stale hidden folders of dead processes, removed
        print(f"mol_drum: {note}", file=sys.stderr)
    answer = expensive_work()
    files = out.write(lambda folder: write_my_files(answer, folder))

``write(folder)`` writes into a hidden folder (any files and sub-folders); ``out.write``
returns the files as paths under the user's folder. :func:`write_folder` does both steps at
once, and :func:`add_files` writes single files into an existing folder (a movie into a
run folder). The manifest lives in :mod:`mol_drum.io.manifest`, the hidden names and the
signal deferral in :mod:`mol_drum.io._hidden`; the shared ``--grid`` and method options in
:mod:`mol_drum.io.options`.

Guarantees
----------
* **Checked first** (:meth:`OutputFolder.check`, run by the constructor and again just before
  the swap): the folder is not empty text, not the current folder or one holding it, not a
  file or a broken link; it is new, empty, or (with ``force``) a folder mol_drum wrote; its
  parent can be created and written (a probe folder is made and removed there).
* **A manifest decides what ``force`` may replace**: every folder holds
  ``provenance.json`` (:mod:`mol_drum.io.provenance`) whose ``outputs`` list each file
  written, with its size and SHA-256 (size and modification time for a file too big to
  hash), and whose ``what`` records the folder's kind. ``force`` replaces a folder only if
  it is of the same kind (a run onto a run, a fit onto a fit ...) and every entry in it is
  such a file, unchanged; anything else (another kind, a user's file, a changed file, a
  link, a folder without a manifest or whose manifest records no kind, a manifest entry
  that is absolute, holds ``..`` or leads outside the folder) is named and the command
  refuses. Nothing is removed recursively.
* **All or nothing**: everything is written into a hidden sibling, renamed into place with
  SIGINT and SIGTERM deferred (:func:`signals_deferred`), so an interruption leaves the
  previous folder or the new one, never a mixture. A link stays a link; its target receives
  the new folder.
* **Short hidden names**: ``.md-<kind>-<hash of the folder name>-<owner>-<pid>-<start>-<rand>``
  (at most about 60 characters), so any name the file system accepts for the folder works.
* **Rescue**: a finished result that cannot be written (disk full, folder taken meanwhile)
  is written into ``./mol_drum_rescued_<what>_<time>_<pid>`` (else the temporary folder,
  else home) and the error says where.
* **Stale hidden folders** are removed only when their owner is provably dead on this host:
  the name records a hash of the host name, boot id and PID namespace, the PID and the
  process start time (``/proc/<pid>/stat``). A hidden folder of another host, container or
  boot, or of a live process, is never touched.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

from ._hidden import (
    hidden_path,
    name_hash,
    owner_dead,
    parse_hidden,
    probe_writable,
    signals_deferred,
)
from .manifest import (
    MANIFEST,
    add_files,
    foreign_entries,
    load_manifest,
    read_manifest,
    remove_written,
    write_manifest,
)
from .provenance import Provenance, clean_text

__all__ = [
    "MANIFEST",
    "OutputFolder",
    "add_files",
    "hidden_path",
    "read_manifest",
    "real_destination",
    "remove_stale",
    "signals_deferred",
    "write_folder",
]

_RESCUE_ERRORS = (OSError, ValueError, MemoryError)


def real_destination(folder) -> Path:
    """The folder that is actually written: ``folder`` itself, or the target of a link."""
    folder = Path(folder)
    return folder.resolve() if folder.is_symlink() else Path(os.path.abspath(folder))


class OutputFolder:
    """An output folder, checked now and written all or nothing later.

    Parameters
    ----------
    target : str or path-like
        The folder as the user named it (messages name it so); parents are created.
    force : bool
        Replace a folder that mol_drum wrote (its manifest lists every entry, unchanged).
    what : str
        What is written ("run", "sweep", "fit", ...), for messages and the record.
    provenance : Provenance, optional
        Written as ``provenance.json`` with the manifest (default: the Python API's).
    rescue : bool
        Save a finished result that cannot be written into a rescue folder (the CLI's
        choice; default False: raise).
    label : str
        How messages name the option ("output folder", "--out folder").

    Raises
    ------
    ValueError
        The folder cannot or may not be written (see :meth:`check`); nothing is touched.

    Attributes
    ----------
    notes : list of str
        One line per stale hidden folder handled (removed or restored).
    """

    def __init__(self, target, *, force: bool = False, what: str = "run",
                 provenance: Provenance | None = None, rescue: bool = False,
                 label: str = "output folder"):
        if str(target) == "":
            raise ValueError(f"{label} is empty text: name a folder, e.g. --out {what}1")
        self.shown = clean_text(str(target))
        self.path = Path(target)
        self.force = bool(force)
        self.what = what
        self.label = label
        self.provenance = provenance or Provenance("python")
        self.rescue = rescue
        self.check()
        self.notes = remove_stale(self.path)

    @property
    def real(self) -> Path:
        return real_destination(self.path)

    def check(self) -> None:
        """Refuse a folder that cannot or may not be written; ValueError naming why."""
        shown, folder = self.shown, self.path
        _check_name(Path(os.path.abspath(folder)), shown, self.label)
        if folder.is_symlink() and not folder.exists():
            raise ValueError(f"{self.label} {shown} is a broken symbolic link: remove it or "
                             "choose another folder")
        target = self.real
        cwd = Path.cwd().resolve()
        real = Path(os.path.realpath(target))
        if real == cwd or real in cwd.parents:
            raise ValueError(f"{self.label} {shown} is the current folder (or holds it); the "
                             f"{self.what} replaces its folder as a whole: give a new folder, "
                             f"e.g. --out {self.what}1")
        if target.exists():
            if not target.is_dir():
                raise ValueError(f"{self.label} {shown} exists and is not a folder")
            if any(target.iterdir()):
                self._check_replaceable(target)
        _probe(target, shown, self.label)

    def _check_replaceable(self, target: Path) -> None:
        shown, label = self.shown, self.label
        manifest, problem = load_manifest(target)
        if manifest is None:
            if (target / "result.npz").is_file() and (target / "scene.toml").is_file():
                # a run folder of a mol_drum from before the manifest (docs/reliability.md)
                raise ValueError(
                    f"{label} {shown} looks like a run folder of an older mol_drum "
                    f"(result.npz and scene.toml, but no {MANIFEST} listing its files), so "
                    "--force cannot tell its files from yours and keeps them all: remove "
                    "the folder yourself, or choose another folder")
            raise ValueError(
                f"{label} {shown} is not empty and holds no mol_drum output (no valid "
                f"{MANIFEST} listing its files): choose another folder")
        if problem:
            raise ValueError(f"{label} {shown} holds a {MANIFEST} that is not a valid "
                             f"manifest ({problem}), so nothing in it is replaced: remove "
                             "the folder yourself, or choose another folder")
        kind = manifest.get("what")
        if not isinstance(kind, str) or not kind:
            # every mol_drum manifest records its kind; one without is edited or foreign
            raise ValueError(f"{label} {shown} holds a {MANIFEST} that records no kind of "
                             f"folder (no \"what\"), so it is never replaced: remove the "
                             "folder yourself, or choose another folder")
        kind = clean_text(kind)[:40]
        if kind != self.what:
            article = "an" if self.what[:1] in "aeiou" else "a"
            raise ValueError(f"{label} {shown} holds a mol_drum {kind}, not {article} "
                             f"{self.what}: --force replaces only a previous {self.what}; "
                             "choose another folder")
        if not self.force:
            raise ValueError(f"{label} {shown} already holds a mol_drum {kind}: use "
                             "--force (overwrite=True in Python) to replace it, or choose "
                             "another folder")
        foreign = foreign_entries(target, manifest)
        if foreign:
            raise ValueError(
                f"{label} {shown} holds files that mol_drum did not write (or that "
                f"changed since): {', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}"
                "; --force replaces only what mol_drum wrote: move them away or choose "
                "another folder")

    def write(self, write, rescue_write=None) -> list[Path]:
        """Write the folder: ``write(folder)`` fills a hidden sibling, which replaces the
        folder once complete.

        Parameters
        ----------
        write : callable ``(pathlib.Path) -> object``
            Writes every file into the given (existing, empty) folder.
        rescue_write : callable, optional
            What to write into a rescue folder instead (default ``write``), e.g. without
            figures.

        Returns
        -------
        list of pathlib.Path
            The files written (the manifest included), under the folder as named.

        Raises
        ------
        OSError
            Writing failed; nothing is left. With ``rescue``, the message also says where
            the result was saved instead.
        """
        try:
            return self._write(write)
        except _RESCUE_ERRORS as exc:
            why = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
            reason = f"could not write the {self.what} into {self.shown}: {clean_text(why)}"
            if not self.rescue:
                if isinstance(exc, OSError):
                    raise OSError(reason) from exc
                raise
            raise OSError(f"{reason}; {self._rescue(rescue_write or write)}") from exc

    def _write(self, write) -> list[Path]:
        target = self.real
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = hidden_path(target, "partial")
        swapped = False
        try:
            partial.mkdir()     # not mkdtemp: the folder keeps the user's umask permissions
            write(partial)
            outputs = write_manifest(partial, self.provenance, self.what)
            self.check()
            with signals_deferred():
                kept = _swap_in(partial, target)
                swapped = True
        except BaseException as exc:
            if not swapped:
                shutil.rmtree(partial, ignore_errors=True)    # our own hidden folder
            else:
                exc.add_note(f"mol_drum: the {self.what} was written to {self.shown}")
            raise
        for path in kept:
            self.notes.append(f"kept {path}, which appeared in {self.shown} while the "
                              f"{self.what} was written")
        return [self.path / name for name in (*outputs, MANIFEST)]

    def _rescue(self, write) -> str:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        for base in (Path.cwd(), Path(tempfile.gettempdir()), Path.home()):
            folder = base / f"mol_drum_rescued_{self.what}_{stamp}_{os.getpid()}"
            try:
                OutputFolder(folder, what=self.what, provenance=self.provenance)._write(write)
            except _RESCUE_ERRORS:
                continue
            return f"the finished {self.what} was saved instead in {clean_text(str(folder))}"
        return f"the {self.what} could not be saved anywhere else either"


def write_folder(target, write, *, force: bool = False, what: str = "run",
                 provenance: Provenance | None = None, rescue: bool = False) -> list[Path]:
    """:class:`OutputFolder` and :meth:`OutputFolder.write` in one call (nothing to do in
    between): the files written, under ``target``."""
    return OutputFolder(target, force=force, what=what, provenance=provenance,
                        rescue=rescue).write(write)


def _swap_in(new: Path, target: Path) -> list[str]:
    """Rename ``new`` to ``target``; a previous ``target`` is renamed away first and its
    written files removed once ``new`` is in place. Returns what was kept of it."""
    if not os.path.lexists(target):
        os.rename(new, target)
        return []
    old = hidden_path(target, "old")
    os.rename(target, old)
    try:
        os.rename(new, target)
    except OSError:
        os.rename(old, target)
        raise
    kept = remove_written(old)
    return [clean_text(f"{old}/{name}") for name in kept]


# ------------------------------------------------------------------- stale siblings

def remove_stale(folder) -> list[str]:
    """Clean up the hidden siblings of ``folder`` whose owner is provably dead.

    A stale ``partial`` or ``probe`` (a process killed while writing) is removed; a stale
    ``old`` (killed in the middle of replacing a previous folder) is renamed back to
    ``folder`` when ``folder`` is missing, else its written files are removed. Siblings of
    live processes, other hosts, containers or boots are never touched.

    Returns
    -------
    list of str
        One line per sibling handled, saying what was done.
    """
    target = real_destination(folder)
    parent = target.parent
    if not parent.is_dir():
        return []
    notes = []
    key = name_hash(target.name)
    for entry in sorted(parent.iterdir()):
        m = parse_hidden(entry.name)
        if m is None or m["target"] != key or entry.is_symlink():
            continue
        pid = m["pid"]
        if not owner_dead(m["owner"], pid, m["start"]):
            continue
        if m["kind"] == "old" and entry.is_dir() and not os.path.lexists(target):
            os.rename(entry, target)
            notes.append(f"restored the previous {target.name} from {entry.name} "
                         f"(left by process {pid}, which no longer runs)")
            continue
        kept = []
        if m["kind"] == "old":
            kept = remove_written(entry)
        elif entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        what = {"partial": "unfinished output", "old": "replaced output",
                "probe": "probe folder"}[m["kind"]]
        notes.append(f"removed the {what} {entry.name} left by process {pid}, which no "
                     "longer runs" + (f" (kept {entry.name}/{', '.join(kept)})" if kept else ""))
    return notes


#: Bytes kept for what a folder holds below its own path (a hidden sibling's name is as
#: long, about 60; ``runs/0000/cross_section_<t>h.csv`` and the like).
_INSIDE = 128


def _check_name(folder: Path, shown: str, label: str) -> None:
    """Refuse a name longer than the file system allows (else a raw "[Errno 36]")."""
    parent = folder.parent
    while not os.path.isdir(parent) and parent != parent.parent:
        parent = parent.parent
    try:
        limit = os.pathconf(parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    for part in folder.parts:
        size = len(os.fsencode(part))
        if size > limit:
            raise ValueError(f"cannot create {label} {shown}: a name in it is {size} bytes "
                             f"long, more than the {limit} the file system allows")
    try:
        path_max = os.pathconf(parent, "PC_PATH_MAX")
    except (OSError, ValueError):
        path_max = 4096
    # the folder is written by its absolute path, and holds files and a runs/0000 level
    size = len(os.fsencode(str(folder))) + _INSIDE
    if size > path_max:
        if len(shown) > 100:
            shown = f"{shown[:45]}...{shown[-45:]}"
        raise ValueError(f"cannot create {label} {shown}: its absolute path and the files "
                         f"in it would be {size} bytes long, more than the {path_max} the "
                         "system allows; choose a shorter path")


def _probe(target: Path, shown: str, label: str) -> None:
    """Create and remove a hidden folder where the work folder will be made."""
    parent = target.parent
    while not parent.exists():
        if parent.is_symlink():
            raise ValueError(f"cannot create {label} {shown}: {parent} is a broken "
                             "symbolic link")
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"cannot create {label} {shown}: {clean_text(str(parent))} is a "
                         "file, not a folder")
    probe_writable(parent, target.name, f"cannot write {label} {shown}: "
                   f"{clean_text(str(parent))} is not writable")
