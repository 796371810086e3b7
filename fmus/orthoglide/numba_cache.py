"""A numba cache keyed by the content of the source file, not by its folder.

numba stores compiled kernels next to their source file (or under NUMBA_CACHE_DIR, in a
sub-folder named after the source's folder). An FMU is unpacked to a new temporary
folder by most masters, so either way every load of an FMU would recompile (about 10 s).
This locator puts the cache of this package's kernels in one user-wide folder named after
the hash of the package's source text (all of it: a kernel compiles in what it imports),
so every copy of the same source (the repository, an FMU unpacked anywhere, by any tool)
shares one compiled cache.

The folder is ``numba/`` under :func:`native_code.cache_root`.
If the numba internals it extends change, numba falls back to its own locators.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from native_code import cache_root

_PACKAGE_DIR = Path(__file__).resolve().parent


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
    if base is None or mixin is None or impl is None or not hasattr(impl, "_locator_classes"):
        return False

    class ContentHashLocator(mixin, base):
        """Cache this package's kernels under a folder named by their source's hash."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            digest = _digest(str(Path(py_file).parent))
            self._cache_path = str(cache_root() / "numba" / f"{Path(py_file).stem}-{digest}")

        def get_cache_path(self):
            return self._cache_path

        @classmethod
        def from_function(cls, py_func, py_file):
            # any copy of this package (the repository's, or one unpacked from an FMU)
            parent = Path(py_file).parent
            if parent.name != _PACKAGE_DIR.name or not (parent / "numba_cache.py").is_file():
                return None
            return super().from_function(py_func, py_file)

    if not any(getattr(c, "__name__", "") == "ContentHashLocator" for c in impl._locator_classes):
        impl._locator_classes.insert(0, ContentHashLocator)
    return True


INSTALLED = _install()
