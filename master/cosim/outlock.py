"""An output folder held by one command at a time.

A run, a sweep or a sensitivity study writing into a folder holds an exclusive ``flock``
on ``<folder>/.orthoglide.lock`` for as long as it writes there; the file says who holds it
(command, process id, start time). A second command given the same folder is refused
before it writes anything, naming the holder. The lock is the kernel's: it ends with the
process that holds it, however that process ends (a kill -9 included), so a stale lock
file never blocks anyone; only its text stays behind, and the next holder replaces it.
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


def _holder(fd: int) -> str:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode() or "{}")
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(info["started"]))
        return f"{info['command']} (process {info['pid']}, since {started})"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


@contextlib.contextmanager
def hold(folder: Path, what: str, where: str = "--out"):
    """Hold ``folder`` (created if missing) for the block; ``what`` names the command in
    the lock file. Raises :class:`InputError` naming ``where`` and the holder if another
    process holds it, or if the folder cannot be written."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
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
        info = {"command": what, "pid": os.getpid(), "started": time.time(),
                "argv": sys.argv}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        yield folder
    finally:
        os.close(fd)                      # releases the lock
