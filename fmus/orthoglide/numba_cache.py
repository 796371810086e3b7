"""A numba cache keyed by the content of the source file, not by its folder.

numba stores compiled kernels next to their source file (or under NUMBA_CACHE_DIR, in a
sub-folder named after the source's folder). An FMU is unpacked to a new temporary
folder by most masters, so either way every load of an FMU would recompile (about 10 s).
This locator puts the cache of this package's kernels in one user-wide folder named after
the hash of the package's source text (all of it: a kernel compiles in what it imports),
so every copy of the same source (the repository, an FMU unpacked anywhere, by any tool)
shares one compiled cache.

The folder is ``numba/`` under :func:`native_code.cache_root`, under the cache's trust
rule (numba's cache files are pickles: loading one runs what it names): it is used only
if the cache's root and every folder down to it are owned by the user and writable by no
one else, and each file of it is read only if it is a regular file with the same owner
and mode (:func:`native_code.read_private`). Where the folder cannot be made, written or
trusted, the kernels compile in memory, numba's cache off for them, and one line (on
stderr) says why; an index or a data file that cannot be read back (damaged) is removed
and its kernel compiled again, with one line. What it writes is private (0o600).
If the numba internals it extends change, numba falls back to its own locators.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import os
import pickle
import sys
from pathlib import Path

import native_code

_PACKAGE_DIR = Path(__file__).resolve().parent
#: the folders of this package's numba caches in use, and those that are off (each with
#: why: numba compiles their kernels in memory)
_IN_USE: set[str] = set()
_OFF: dict[str, str] = {}


def _say(text: str) -> None:
    """One line on stderr, once a process (the cache's problem is the user's to know)."""
    if text not in native_code.TOLD:
        native_code.TOLD.append(text)
        print(f"orthoglide: {text}", file=sys.stderr, flush=True)


def _usable(path: Path) -> str | None:
    """Why numba's cache folder ``path`` cannot be used (None: it can; made if missing)."""
    try:
        native_code.make_private(path)
        probe = path / f".probe-{os.getpid()}"
        native_code.write_private(probe, b"")
        os.unlink(probe)
    except native_code.NativeError as e:
        return str(e)
    except OSError as e:
        return f"the cache cannot be written: {path}: {e.strerror}"
    return None


@functools.lru_cache(maxsize=None)
def _digest(package: str) -> str:
    """The hash of every source file of the package: a kernel compiles in the constants
    and functions of the modules it imports (the steps, the layout's offsets), which
    numba's own check of its one source file would not see change."""
    h = hashlib.sha256()
    for f in sorted(Path(package).glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:24]


def _install() -> bool:
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    base = getattr(caching, "_CacheLocator", None)
    mixin = getattr(caching, "_SourceFileBackedLocatorMixin", None)
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    if base is None or mixin is None or impl is None or not hasattr(impl, "_locator_classes") \
            or not all(hasattr(getattr(caching, "IndexDataCacheFile", None), m) for m in
                       ("_load_index", "_load_data", "_open_for_write", "_data_path")):
        return False

    class ContentHashLocator(mixin, base):
        """Cache this package's kernels under a folder named by their source's hash."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            digest = _digest(str(Path(py_file).parent))
            self._cache_path = str(native_code.cache_root() / "numba"
                                   / f"{Path(py_file).stem}-{digest}")
            if self._cache_path not in _IN_USE and self._cache_path not in _OFF:
                why = _usable(Path(self._cache_path))
                if why is None:
                    _IN_USE.add(self._cache_path)
                else:
                    _OFF[self._cache_path] = why
                    if not native_code.TOLD:
                        _say(f"numba's cache is not used ({why}); the model's kernels "
                             "compile in memory")

        def get_cache_path(self):
            return self._cache_path

        def ensure_cache_path(self):
            """Nothing to do: the folder was made, and checked, when the locator was."""

        @classmethod
        def from_function(cls, py_func, py_file):
            # any copy of this package (the repository's, or one unpacked from an FMU)
            parent = Path(py_file).parent
            if parent.name != _PACKAGE_DIR.name or not (parent / "numba_cache.py").is_file():
                return None
            return cls(py_func, py_file)

    class CheckedIndexDataCacheFile(caching.IndexDataCacheFile):
        """numba's index and data files, for this package's folders: read under the
        cache's trust rule, a damaged one removed (its kernel compiled again), written
        private; nothing read or written where the cache is off."""

        def _ours(self) -> bool:
            return self._cache_path in _IN_USE or self._cache_path in _OFF

        def _read(self, path: str) -> bytes | None:
            """The file's bytes; None if the cache is off, or the file missing or not
            trusted (said once)."""
            if self._cache_path in _OFF:
                return None
            try:
                return native_code.read_private(Path(path))
            except FileNotFoundError:
                return None
            except native_code.CacheUnusable as e:
                _say(f"numba's cache file is not used ({e}); its kernel compiles in memory")
            except native_code.NativeError as e:
                self._damaged(path, e)
            return None

        def _damaged(self, path: str, why) -> None:
            _say(f"numba's cache file {path} is damaged ({why}): removed, its kernel "
                 "compiled again")
            with contextlib.suppress(OSError):
                os.unlink(path)

        def _load_index(self):
            if not self._ours():
                return super()._load_index()
            data = self._read(self._index_path)
            if data is None:
                return {}
            try:
                f = io.BytesIO(data)
                if pickle.load(f) != self._version:
                    return {}        # another numba's: not read further
                stamp, overloads = pickle.loads(f.read())
                if not isinstance(overloads, dict):
                    raise TypeError("its overloads are not a table")
            except Exception as e:  # noqa: BLE001 - a damaged pickle raises anything
                self._damaged(self._index_path, e)
                return {}
            return overloads if stamp == self._source_stamp else {}

        def _load_data(self, name):
            if not self._ours():
                return super()._load_data(name)
            path = self._data_path(name)
            data = self._read(path)
            if data is None:
                raise FileNotFoundError(path)    # numba's load: compiled again
            try:
                return pickle.loads(data)
            except Exception as e:  # noqa: BLE001 - a damaged pickle raises anything
                self._damaged(path, e)
                raise FileNotFoundError(path) from None

        @contextlib.contextmanager
        def _open_for_write(self, filepath):
            if not self._ours():
                with super()._open_for_write(filepath) as f:
                    yield f
                return
            buf = io.BytesIO()
            yield buf
            if self._cache_path in _OFF:
                return
            try:
                native_code.write_private(Path(filepath), buf.getvalue())
            except OSError as e:             # a full disk: the kernel stays in memory
                _say(f"numba's cache cannot be written ({filepath}: {e.strerror})")

    if not any(getattr(c, "__name__", "") == "ContentHashLocator" for c in impl._locator_classes):
        impl._locator_classes.insert(0, ContentHashLocator)
        caching.IndexDataCacheFile = CheckedIndexDataCacheFile
    return True


INSTALLED = _install()
