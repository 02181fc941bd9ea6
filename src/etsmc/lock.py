"""The lock of an output folder: while a command writes a folder, a second one refuses it.

The lock is the file :data:`LOCK_FILE` in the folder, created atomically (``O_CREAT | O_EXCL``:
of two processes that create it at once, exactly one succeeds) and holding, as one line of
JSON, the pid, the host and the command line of its holder. It is removed when the command
ends, also on an error or a Ctrl-C. A lock whose holder is gone (a command killed before it could
remove it) is taken over with a warning; a lock of a live process, or of another host (where
this one cannot tell), is refused.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from etsmc.result import dumps_json

LOCK_FILE = ".etsmc.lock"
"""Name of the lock in its folder (a dot file: the output index does not list it)."""
FRESH = 2.0
"""s: a lock file younger than this whose line is not complete yet is being written by its
holder (between its creation and its first write); an older one is a holder's leftover."""


class FolderLocked(RuntimeError):
    """An output folder locked by another live command; the message is one line naming the
    folder, the holder's pid and its command."""


def _holder(path: Path) -> dict | None:
    """The holder of the lock at ``path``: its record, ``{}`` for a line that cannot be read,
    ``None`` when there is no lock."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError):
        return {}
    try:
        record = json.loads(text)
    except ValueError:
        return {}
    return record if isinstance(record, dict) else {}


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this host (unknown counts as alive: never take over the
    lock of a command that may still write)."""
    try:
        import psutil  # where installed: the same answer on every platform
    except ImportError:
        psutil = None
    if psutil is not None:
        return psutil.pid_exists(pid)
    if os.name == "nt":  # os.kill(pid, 0) would end the process there
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process (EPERM): alive
        return True
    return True


def _live(record: dict, path: Path) -> bool:
    """The holder ``record`` of the lock at ``path`` may still be writing."""
    pid = record.get("pid")
    if not isinstance(pid, int) or isinstance(pid, bool):
        with contextlib.suppress(OSError):  # an unfinished line: its holder is writing it now
            return time.time() - path.stat().st_mtime < FRESH
        return False
    if record.get("host") != socket.gethostname():
        return True
    return pid == os.getpid() or _alive(pid)


def live_holder(folder: str | Path) -> dict | None:
    """The record of the live command holding ``folder``'s lock, or None (no lock, or a
    leftover of a command that is gone)."""
    path = Path(folder) / LOCK_FILE
    record = _holder(path)
    return record if record is not None and _live(record, path) else None


def describe(record: dict) -> str:
    """``pid N: COMMAND`` of a lock's holder (one line)."""
    command = " ".join(str(record.get("command", "?")).split())
    host = record.get("host")
    where = f" on {host}" if host and host != socket.gethostname() else ""
    return f"pid {record.get('pid', '?')}{where}: {command}"


@contextlib.contextmanager
def locked(folder: str | Path, command: str,
           warn: Callable[[str], None] | None = None) -> Iterator[Path]:
    """Hold the lock of the existing folder ``folder`` for ``command`` (its command line) while
    the ``with`` block runs; yields the lock's path.

    Raises :class:`FolderLocked` when a live command holds it. A leftover of a process that is
    gone is taken over, and ``warn`` gets one line saying whose it was.
    """
    folder = Path(folder)
    path = folder / LOCK_FILE
    mine = {"pid": os.getpid(), "host": socket.gethostname(), "command": command,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    deadline = time.monotonic() + FRESH + 1.0
    while time.monotonic() < deadline:  # the holder may remove its lock while we look at it
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is None:
                continue
            if not holder and _live(holder, path):  # created, its line not written yet
                time.sleep(0.01)
                continue
            if _live(holder, path):
                raise FolderLocked(f"{folder}: locked by another etsmc command ({describe(holder)}"
                                   f"); wait for it to end or choose another output folder "
                                   f"(a leftover lock is the file {path})") from None
            if _holder(path) == holder:  # still the same leftover: take it over
                path.unlink(missing_ok=True)
                if warn is not None:
                    warn(f"{folder}: took over the lock left by a command that is no longer "
                         f"running ({describe(holder) if holder else 'unreadable lock file'})")
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(dumps_json(mine, indent=None) + "\n")
        break
    else:
        raise FolderLocked(f"{folder}: could not take the lock {path} (other commands keep "
                           "taking it); retry")
    try:
        yield path
    finally:
        if _holder(path) == mine:  # never remove a lock that another command took over
            path.unlink(missing_ok=True)
