"""Hidden siblings of output folders: short names that say who owns them, and signals held
during a swap.

A hidden sibling is ``.md-<kind>-<name hash>-<owner>-<pid>-<start>-<rand>``: ``<kind>`` is
``partial`` (being written), ``old`` (a previous folder being replaced) or ``probe`` (the
up-front writability check); ``<name hash>`` is 8 hex digits of SHA-1 of the folder's name,
so the sibling stays short whatever the name; ``<owner>`` hashes the host name, the boot id
(``/proc/sys/kernel/random/boot_id``) and the PID namespace (``/proc/self/ns/pid``);
``<start>`` is the process's start time in clock ticks since boot (``/proc/<pid>/stat``).
:func:`owner_dead` is true only when all of these prove the owner gone.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import secrets
import signal
import socket
import threading
from pathlib import Path

__all__ = ["hidden_path", "name_hash", "owner_dead", "parse_hidden", "signals_deferred"]

_HIDDEN = re.compile(r"\.md-(?P<kind>partial|old|probe)-(?P<target>[0-9a-f]{8})-"
                     r"(?P<owner>[0-9a-f]{8}|x{8})-(?P<pid>\d+)-(?P<start>\d+)-[0-9a-f]{4}"
                     r"(?P<suffix>\.[^/]*)?")
_UNKNOWN = "x" * 8


def parse_hidden(name: str) -> dict | None:
    """``{"kind", "target", "owner", "pid", "start"}`` of a hidden sibling's name, or None."""
    m = _HIDDEN.fullmatch(name)
    if m is None:
        return None
    return {"kind": m["kind"], "target": m["target"], "owner": m["owner"],
            "pid": int(m["pid"]), "start": int(m["start"])}


def hidden_path(path, kind: str, suffix: str = "") -> Path:
    """A new hidden sibling of ``path``: ``.md-<kind>-<name hash>-<owner>-<pid>-<start>-<rand>``.

    ``<owner>`` hashes the host name, boot id and PID namespace (``xxxxxxxx`` where they
    cannot be read: such a sibling is never taken for stale); ``<start>`` is this process's
    start time in clock ticks since boot.
    """
    path = Path(path)
    me = _me()
    return path.parent / (f".md-{kind}-{name_hash(path.name)}-{me[0]}-{os.getpid()}-"
                          f"{me[1]}-{secrets.token_hex(2)}{suffix}")


def probe_writable(parent: Path, name: str, failure: str) -> None:
    """Make and remove a hidden folder beside ``name`` in ``parent``: the one test that a
    folder can be written there (permissions, a read-only mount, quotas all answer it).

    Raises
    ------
    ValueError
        ``failure`` followed by the reason (``strerror``).
    """
    probe = hidden_path(Path(parent) / name, "probe")
    try:
        probe.mkdir()
    except OSError as exc:
        raise ValueError(f"{failure} ({exc.strerror or exc})") from None
    with contextlib.suppress(OSError):
        probe.rmdir()


def name_hash(name: str) -> str:
    return hashlib.sha1(os.fsencode(name)).hexdigest()[:8]


def _read(path: str) -> str | None:
    try:
        with open(path, encoding="ascii", errors="replace") as f:
            return f.read().strip()
    except OSError:
        return None


def _owner_id() -> str:
    boot = _read("/proc/sys/kernel/random/boot_id")
    try:
        pidns = os.readlink("/proc/self/ns/pid")
    except OSError:
        pidns = None
    if not boot or not pidns:
        return _UNKNOWN
    return hashlib.sha1(f"{socket.gethostname()}\0{boot}\0{pidns}".encode()).hexdigest()[:8]


def _start_time(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (field 22 of /proc/PID/stat)."""
    stat = _read(f"/proc/{pid}/stat")
    if not stat or ")" not in stat:
        return None
    try:
        return int(stat.rsplit(")", 1)[1].split()[19])
    except (IndexError, ValueError):
        return None


_ME: tuple | None = None


def _me() -> tuple:
    global _ME
    if _ME is None or _ME[2] != os.getpid():      # recomputed in a forked child
        _ME = (_owner_id(), _start_time(os.getpid()) or 0, os.getpid())
    return _ME


def owner_dead(owner: str, pid: int, start: int) -> bool:
    """Whether the owner of a hidden sibling is provably gone (same host, boot, PID
    namespace; the PID is free, or now belongs to a process started at another time)."""
    me = _me()
    if owner != me[0] or owner == _UNKNOWN or start == 0:
        return False
    if pid == os.getpid():
        return start != me[1]
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass
    now = _start_time(pid)
    return now is not None and now != start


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
