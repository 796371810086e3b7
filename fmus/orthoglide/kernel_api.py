"""The compiled kernels as the package's Python code calls them.

``from . import kernel_api as k`` then ``k.plant_step(...)``: the first use of a kernel
picks, once per process, where all of them come from.

- ``native``: their machine code, loaded without numba (:mod:`orthoglide.native`), when it
  has been built for this source and this machine;
- ``numba``: numba's dispatchers of :mod:`orthoglide.kernels` (its on-disk cache, or a
  compilation); that process then writes the machine code for the next ones.

The two give the same results bit for bit. The caller of :func:`load` says which it
prefers; ``ORTHOGLIDE_KERNELS`` overrides it: ``auto`` (the default: the caller's
choice, native falling back to numba if it is not built), ``native`` (fail if it cannot
load) or ``numba``; another value is a :class:`ChoiceError`. :func:`origin` says which
was taken, and why.

Where the machine code's cache cannot be written or is not trusted (see
:mod:`native_code`), the kernels are numba's, compiled in memory, and one line says why
(a process that must not load numba builds the machine code in a private folder of its
own, then loads it); where it is damaged, numba's kernels build it again, and one line
says so.
"""
from __future__ import annotations

import os

import native_code

from . import native
from .status import OK, SINGULAR, STATUS_TEXT, UNREACHABLE  # noqa: F401  (re-exported)

ENV = "ORTHOGLIDE_KERNELS"
#: the values ``ORTHOGLIDE_KERNELS`` takes
CHOICES = ("auto", "native", "numba")
_ORIGIN: list[str] = []
#: set in a process where numba must not be loaded (inside a pythonfmu FMU's call: see
#: :func:`keep_numba_out`)
_NO_NUMBA: list[str] = []


def keep_numba_out(why: str) -> None:
    """Never load numba in this process: where the machine code is not built, build it in
    a process of its own, then load it. Our pythonfmu FMUs ask for it: numba first loaded
    inside an FMU's call (fmpy's simulate_fmu: the FMU's Python runs in the host's
    interpreter, called from C through the GIL) corrupts the heap, and the process aborts
    at its exit ("corrupted double-linked list" in scipy's libgfortran's destructor, which
    numba's import loads): measured 20 of 20 times with ``fmpy simulate`` on the camera FMU
    with numba's kernels, 0 of 400 on the machine code."""
    if why not in _NO_NUMBA:
        _NO_NUMBA.append(why)


class ChoiceError(ValueError):
    """``ORTHOGLIDE_KERNELS`` holds a value it does not take."""


def choice() -> str:
    """What ``ORTHOGLIDE_KERNELS`` asks for: ``auto`` (also where unset or empty),
    ``native`` or ``numba``; raises :class:`ChoiceError` for any other value."""
    raw = os.environ.get(ENV, "")
    mode = raw.strip().lower() or "auto"
    if mode not in CHOICES:
        raise ChoiceError(f"{ENV}: {raw!r}: expected {', '.join(CHOICES[:-1])} or "
                          f"{CHOICES[-1]}")
    return mode


def _build_elsewhere(private: bool) -> dict:
    """The machine code built by a fresh interpreter on this copy of the model package
    (``python -m orthoglide.native``), then loaded here; ``private``: in a private folder
    of its own (the user's cache is not usable), removed once loaded."""
    import shutil
    import tempfile
    from pathlib import Path

    package_root = str(Path(native.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [package_root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    env.pop(ENV, None)
    root = None
    if private:
        try:
            root = Path(tempfile.mkdtemp(prefix="orthoglide-cache-"))
        except OSError as exc:
            raise native.NativeError(f"no private folder for the model's machine code: "
                                     f"{exc}") from None
        env["ORTHOGLIDE_CACHE_DIR"] = str(root)
    try:
        return _build_in_child(env, root)
    finally:
        if root is not None:
            shutil.rmtree(root, ignore_errors=True)


def _build_in_child(env: dict, root) -> dict:
    import subprocess
    import sys

    try:
        done = subprocess.run([sys.executable, "-m", "orthoglide.native"], env=env,
                              capture_output=True, text=True, timeout=1800)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise native.NativeError(f"building the model's machine code in a process of its "
                                 f"own failed: {exc}") from None
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no message"]
        raise native.NativeError(f"building the model's machine code in a process of its "
                                 f"own failed: {tail[0]}")
    return native.load(root)


def _numba_line(exc) -> str:
    """What a run is told when the kernels are numba's because of ``exc``, why the
    machine code did not load (None: the caller prefers numba)."""
    if isinstance(exc, native.CacheUnusable):
        return f"{exc}: the model's kernels run on numba, compiled in memory ..."
    if isinstance(exc, native.CacheDamaged):
        return (f"{str(exc).split('; ')[0]}: loading the model's kernels with numba and "
                "building it again ...")
    return ("loading the model's kernels with numba, and writing their machine code for "
            "the next runs (the first run also compiles them: about 15 s, once) ...")


def _choose(prefer: str, report=None) -> dict:
    mode = choice()
    strict = mode != "auto"
    if not strict:
        mode = "native" if _NO_NUMBA else prefer
    why = f"{ENV}=numba" if strict else "preferred by the caller"
    failed = None
    if mode == "native":
        try:
            fns = native.load()
            _ORIGIN.append("native")
            return fns
        except native.NativeError as e:
            if strict:
                raise native.NativeError(f"{ENV}=native: {e}") from None
            why, failed = str(e), e
            if _NO_NUMBA:                  # numba must stay out of this process
                private = isinstance(e, native.CacheUnusable)
                fns = _build_elsewhere(private)
                _ORIGIN.append(f"native (built by a process of its own"
                               f"{' in a private folder: ' + why if private else ''}: "
                               f"{_NO_NUMBA[0]})")
                return fns
    if not strict:
        line = _numba_line(failed)
        if isinstance(failed, native.CacheUnusable):
            native_code.TOLD.append(line)  # numba's cache, of the same cause: not told
        if report is not None:
            report(line)
    from . import kernels
    kernels.warm_up()
    try:
        native.build()                 # for the next process
    except native.CacheUnusable as e:
        if str(e) != why:
            why = f"{why}; the machine code cannot be built: {e}"
    except native.NativeError as e:
        why = f"{why}; the machine code cannot be built: {e}"
    _ORIGIN.append(f"numba ({why})")
    return native.dispatchers()


def load(prefer: str = "native", report=None) -> str:
    """Resolve every kernel now (before a run's clock starts) and say where from
    (:func:`origin`). ``prefer``: ``native`` (the default: no numba to load, for a process
    that runs little) or ``numba`` (calls about 1 us faster, for a process that runs
    many); ``ORTHOGLIDE_KERNELS``, when set to other than auto, overrides it. Only the
    first call of a process chooses. ``report(text)`` hears of a slow load (numba's)."""
    if prefer not in ("native", "numba"):
        raise ValueError(f"prefer={prefer!r}: expected native or numba")
    if not _ORIGIN:
        globals().update(_choose(prefer, report))
    return _ORIGIN[0]


def origin() -> str | None:
    """``native``, or ``numba (why not native)``, or None before the first use."""
    return _ORIGIN[0] if _ORIGIN else None


def __getattr__(name: str):
    if name in native.ENTRIES:
        load()
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
