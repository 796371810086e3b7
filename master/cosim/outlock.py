"""An output folder held by one command at a time.

A run, a sweep or a sensitivity study writing into a folder holds an exclusive ``flock``
on ``<folder>/.orthoglide.lock`` for as long as it writes there; the file says who holds it
(command, process id, start time). A second command given the same folder is refused
before it writes anything, naming the holder. The lock is the kernel's: it ends with the
process that holds it, however that process ends (a kill -9 included), so a stale lock
file never blocks anyone; only its text stays behind, and the next holder replaces it.
That text says which command wrote the folder last: a command that replaces only its
own files (``import``: ``hold(..., own_only=True)``) is refused a folder another command
wrote, before anything in it is touched.
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sys
import time
from pathlib import Path

from .errors import InputError

NAME = ".orthoglide.lock"


def _record(fd: int) -> dict:
    """What the lock file says of its (last) holder; {} if nothing readable."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode() or "{}")
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}


def _holder(fd: int, since: str = "since") -> str:
    info = _record(fd)
    try:
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(info["started"]))
        return f"{info['command']} (process {info['pid']}, {since} {started})"
    except (OSError, ValueError, KeyError, TypeError, OverflowError):
        return "another process"


@contextlib.contextmanager
def hold(folder: Path, what: str, where: str = "--out", own_only: bool = False):
    """Hold ``folder`` (created if missing) for the block; ``what`` names the command in
    the lock file. Raises :class:`InputError` naming ``where`` and the holder if another
    process holds it, or if the folder cannot be written. With ``own_only``, a folder
    that holds anything (besides the lock file) that ``what`` did not write last (the lock
    file names another command, or none) is refused too, and left as it was."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        had_lock = os.path.lexists(folder / NAME)
        fd = os.open(folder / NAME, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as exc:
        raise InputError(f"{where} {folder}: cannot write there "
                         f"({exc.strerror or exc})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"{where} {folder}: in use by {_holder(fd)}; give another "
                             "folder or wait for it to end") from None
        if own_only and _record(fd).get("command") != what:
            try:
                others = sorted(p.name for p in folder.iterdir() if p.name != NAME)
            except OSError as exc:
                raise InputError(f"{where} {folder}: cannot read it "
                                 f"({exc.strerror or exc})") from None
            if others:
                who = (_holder(fd, "from") if _record(fd) else
                       f"another command (no {NAME} says which)")
                if not had_lock:
                    with contextlib.suppress(OSError):
                        os.unlink(folder / NAME)
                shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
                raise InputError(f"{where} {folder}: holds the files of {who}: {shown}; "
                                 f"{what} never replaces another command's files: give a "
                                 "new folder")
        info = {"command": what, "pid": os.getpid(), "started": time.time(),
                "argv": sys.argv}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        yield folder
    finally:
        os.close(fd)                      # releases the lock
