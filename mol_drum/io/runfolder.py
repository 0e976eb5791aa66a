"""Run folders on disk: what may be replaced, where the hidden work folders go, and the swap.

A run is written into a hidden sibling ``.<name>.partial-<pid>-<hex>`` of its folder and
renamed into place at the end. The rules that keep a user's files safe:

* a destination is new, empty, or (with ``overwrite``) a previous run whose every entry is a
  file that a run writes (:func:`is_run_file`); any other entry makes the run refuse, naming
  it, so ``--force`` never deletes a user's file;
* nothing is ever removed recursively: a folder is emptied of run files and then removed with
  ``rmdir``, which fails (and keeps everything) if anything else is inside;
* the destination is checked before any work (:func:`check_destination`), including that
  its parent can be created and written, by creating and removing a probe folder there;
* the swap (previous run renamed away, new one renamed in) runs with SIGINT and SIGTERM
  deferred (:func:`signals_deferred`), so an interruption leaves the previous run or the
  new one, never neither;
* hidden siblings left by a process that no longer exists (SIGKILL, power cut) are cleaned
  up by the next run into the same folder (:func:`remove_stale`).
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import signal
import threading
from pathlib import Path

__all__ = ["RUN_FILES", "is_run_file", "check_destination", "real_destination",
           "remove_stale", "remove_run_folder", "swap_in", "sibling", "signals_deferred"]

#: Files a run writes, besides ``cross_section_<t>h.csv`` and ``cross_section_<t>h.png``.
RUN_FILES = frozenset({"diagram.csv", "velocity.csv", "mass.csv", "result.npz", "scene.toml",
                       "run.json", "velocity_profiles.png", "radial_velocity.png",
                       "streamlines.png", "diagram.png", "cross_section.png",
                       "tracer_drift.png",
                       "movie.gif", "movie.mp4"})        # `python -m mol_drum movie DIR`
_SNAPSHOT = re.compile(r"cross_section_[^/]+h\.(csv|png)")
_HIDDEN = re.compile(r"\.(?P<kind>partial|old|probe)-(?P<pid>\d+)-[0-9a-f]{8}")


def is_run_file(name: str) -> bool:
    """Whether ``name`` is a file name that a run writes into its folder."""
    return name in RUN_FILES or bool(_SNAPSHOT.fullmatch(name))


def real_destination(folder) -> Path:
    """The folder that is actually written: ``folder`` itself, or the target of a link."""
    folder = Path(folder)
    return folder.resolve() if folder.is_symlink() else Path(os.path.abspath(folder))


def check_destination(folder, overwrite: bool = False) -> None:
    """Refuse a destination a run cannot or may not be written to, before any work.

    Parameters
    ----------
    folder : str or path-like
        The run folder as the user gave it (messages name it so).
    overwrite : bool
        Allow replacing a previous run (a folder holding run.json and only run files).

    Raises
    ------
    ValueError
        ``folder`` is empty text, the current folder or one holding it, a file, a broken
        link, a non-empty folder that is no run, a run without ``overwrite``, or a run that
        also holds files a run does not write (named); or its parent cannot be created or
        written.
    """
    if str(folder) == "":
        raise ValueError("output folder is empty text: name a folder, e.g. --out run1")
    shown = str(folder)
    folder = Path(folder)
    if folder.is_symlink() and not folder.exists():
        raise ValueError(f"output {shown} is a broken symbolic link: remove it or choose "
                         "another folder")
    target = real_destination(folder)
    cwd = Path.cwd().resolve()
    real = Path(os.path.realpath(target))
    if real == cwd or real in cwd.parents:
        raise ValueError(f"output folder {shown} is the current folder (or holds it); a run "
                         "replaces its folder as a whole: give a new folder, e.g. --out run1")
    if target.exists():
        if not target.is_dir():
            raise ValueError(f"output {shown} exists and is not a folder")
        entries = sorted(p.name for p in target.iterdir())
        if entries:
            if not (target / "run.json").is_file():
                raise ValueError(f"output folder {shown} is not empty and holds no mol_drum "
                                 "run (no run.json): choose another folder")
            if not overwrite:
                raise ValueError(f"output folder {shown} already holds a run (run.json): "
                                 "use --force to replace it, or choose another folder")
            foreign = [n for n in entries
                       if not (is_run_file(n) and (target / n).is_file()
                               and not (target / n).is_symlink())]
            if foreign:
                raise ValueError(
                    f"output folder {shown} holds files that a run does not write: "
                    f"{', '.join(foreign[:5])}{' ...' if len(foreign) > 5 else ''}; --force "
                    "replaces only a run's own files: move them away or choose another folder")
    _probe(target, shown)


def _probe(target: Path, shown: str) -> None:
    """Create and remove a hidden folder where the run's work folder will be made."""
    parent = target.parent
    while not parent.exists():
        if parent.is_symlink():
            raise ValueError(f"cannot create output folder {shown}: {parent} is a broken "
                             "symbolic link")
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"cannot create output folder {shown}: {parent} is a file, "
                         "not a folder")
    probe = sibling(parent / target.name, "probe")
    try:
        probe.mkdir()     # what write_run does first; empty, so a stale one is just rmdir'd
    except OSError as exc:
        raise ValueError(f"cannot write output folder {shown}: {parent} is not writable "
                         f"({exc.strerror or exc})") from None
    with contextlib.suppress(OSError):
        probe.rmdir()


def sibling(folder: Path, kind: str) -> Path:
    """A new hidden path beside ``folder``: ``.<name>.<kind>-<pid>-<random>``."""
    return folder.parent / f".{folder.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"


def remove_run_folder(path: Path) -> list[str]:
    """Delete the run files in ``path``, then ``path`` if that left it empty.

    Returns
    -------
    list of str
        The entries that were kept (not run files); empty when ``path`` is gone.
    """
    path = Path(path)
    if not path.is_dir() or path.is_symlink():
        return []
    kept = []
    for entry in path.iterdir():
        if is_run_file(entry.name) and (entry.is_file() or entry.is_symlink()):
            entry.unlink()
        else:
            kept.append(entry.name)
    if not kept:
        path.rmdir()
    return sorted(kept)


def remove_stale(folder) -> list[str]:
    """Clean up the hidden siblings of ``folder`` left by processes that no longer exist.

    A stale ``.partial`` folder (a run killed while writing) is emptied of run files and
    removed; a stale ``.old`` folder (a run killed in the middle of replacing a previous one)
    is renamed back to ``folder`` when ``folder`` is missing, else removed the same way.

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
    prefix = f".{target.name}."
    for entry in sorted(parent.iterdir()):
        if not entry.name.startswith(prefix):
            continue
        m = _HIDDEN.fullmatch(entry.name[len(prefix) - 1:])
        if m is None or not entry.is_dir() or entry.is_symlink():
            continue
        pid = int(m["pid"])
        if pid == os.getpid() or _alive(pid):
            continue
        if m["kind"] == "old" and not os.path.lexists(target):
            os.rename(entry, target)
            notes.append(f"restored the previous run {target.name} from {entry.name} "
                         f"(left by process {pid}, which no longer runs)")
            continue
        kept = remove_run_folder(entry)
        what = {"partial": "unfinished output", "old": "replaced run",
                "probe": "probe folder"}[m["kind"]]
        notes.append(f"removed the {what} {entry.name} left by process {pid}, which no "
                     "longer runs" + (f" (kept {entry.name}/{', '.join(kept)})" if kept else ""))
    return notes


def swap_in(new: Path, target: Path, remove=None) -> list[str]:
    """Rename ``new`` to ``target``, replacing a previous run only once ``new`` is in place.

    ``remove(old) -> kept`` empties the previous folder of what the program wrote (default
    :func:`remove_run_folder`; a sweep passes its own). Returns the entries kept from the
    previous folder (files it did not write that appeared after the up-front check; they
    stay in a hidden ``.old`` folder, which is named).
    """
    if not os.path.lexists(target):
        os.rename(new, target)
        return []
    old = sibling(target, "old")
    os.rename(target, old)
    try:
        os.rename(new, target)
    except OSError:
        os.rename(old, target)
        raise
    kept = (remove or remove_run_folder)(old)
    return [f"{old}/{name}" for name in kept]


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM until the block ends, then act on them as usual.

    A signal that arrives inside the block only is noted; on leaving, the previous handlers
    are restored and each noted signal is raised again, so it takes its usual effect (a
    KeyboardInterrupt, the CLI's SIGTERM handler, or the default action) at that point, after
    the block, not in the middle of it. Main thread only; elsewhere a no-op.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []

    def hold(signum, frame):
        caught.append(signum)

    previous = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        # signal.signal first runs the handlers of signals already pending (with `hold`).
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
