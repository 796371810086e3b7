"""Zip archives (FMUs, SSP packages) checked before anything is unpacked from them.

An archive is refused if it has more entries or more uncompressed bytes than the limits
below, or an entry that would land outside the folder it is unpacked into (an absolute
path, a ``..`` component, a drive letter) or that is a symbolic link. The limits can be
raised for one run with the environment variables ``ORTHOGLIDE_MAX_ARCHIVE_MB`` and
``ORTHOGLIDE_MAX_ARCHIVE_ENTRIES``.
"""
from __future__ import annotations

import os
import stat
import zipfile
from pathlib import Path, PurePosixPath

#: the defaults: our FMUs are about 2 MB unpacked, an SSP of them about 15 MB
MAX_MB = 512
MAX_ENTRIES = 20_000


def env_limit(name: str, default: int) -> int:
    """The limit the environment variable ``name`` sets (a whole number >= 1), or
    ``default`` where it is not set; InputError naming it for any other value (a limit
    the user meant to raise is never silently the default)."""
    raw = os.environ.get(name)
    if raw is None:
        return default
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1:
        from .errors import InputError

        raise InputError(f"{name}={raw!r}: expected a whole number >= 1")
    return value


def limits() -> tuple[int, int]:
    """(bytes, entries) an archive may hold unpacked."""
    return env_limit("ORTHOGLIDE_MAX_ARCHIVE_MB", MAX_MB) * 1024 * 1024, \
        env_limit("ORTHOGLIDE_MAX_ARCHIVE_ENTRIES", MAX_ENTRIES)


def problem(z: zipfile.ZipFile) -> str | None:
    """None if the archive may be unpacked, else a sentence saying why not."""
    max_bytes, max_entries = limits()
    infos = z.infolist()
    if len(infos) > max_entries:
        return (f"it has {len(infos):,} entries, more than the {max_entries:,} allowed "
                "(ORTHOGLIDE_MAX_ARCHIVE_ENTRIES)")
    total = sum(i.file_size for i in infos)
    if total > max_bytes:
        return (f"it unpacks to {total / 1048576:,.0f} MB, more than the "
                f"{max_bytes / 1048576:,.0f} MB allowed (ORTHOGLIDE_MAX_ARCHIVE_MB)")
    for i in infos:
        name = i.filename.replace("\\", "/")
        parts = PurePosixPath(name).parts
        if name.startswith("/") or (len(name) > 1 and name[1] == ":") or ".." in parts:
            return f"its entry {i.filename!r} would be unpacked outside its folder"
        if stat.S_ISLNK(i.external_attr >> 16):
            return f"its entry {i.filename!r} is a symbolic link"
    return None


def extract(path: Path, dest: Path) -> None:
    """Unpack a checked archive (raises ValueError with the problem otherwise)."""
    with zipfile.ZipFile(path) as z:
        trouble = problem(z)
        if trouble:
            raise ValueError(trouble)
        z.extractall(dest)
