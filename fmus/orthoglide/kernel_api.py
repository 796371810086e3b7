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
load) or ``numba``. :func:`origin` says which was taken, and why.
"""
from __future__ import annotations

import os

from . import native
from .status import OK, SINGULAR, STATUS_TEXT, UNREACHABLE  # noqa: F401  (re-exported)

ENV = "ORTHOGLIDE_KERNELS"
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


def _build_elsewhere() -> dict:
    """The machine code built by a fresh interpreter on this copy of the model package
    (``python -m orthoglide.native``), then loaded here."""
    import subprocess
    import sys
    from pathlib import Path

    package_root = str(Path(native.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [package_root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    env.pop(ENV, None)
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
    return native.load()


def _choose(prefer: str, report=None) -> dict:
    mode = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if mode not in ("auto", "native", "numba"):
        raise ValueError(f"{ENV}={mode!r}: expected auto, native or numba")
    strict = mode != "auto"
    if not strict:
        mode = "native" if _NO_NUMBA else prefer
    why = f"{ENV}=numba" if strict else "preferred by the caller"
    if mode == "native":
        try:
            fns = native.load()
            _ORIGIN.append("native")
            return fns
        except native.NativeError as e:
            if strict:
                raise native.NativeError(f"{ENV}=native: {e}") from None
            why = str(e)
            if _NO_NUMBA:                  # numba must stay out of this process
                fns = _build_elsewhere()
                _ORIGIN.append(f"native (built by a process of its own: {_NO_NUMBA[0]})")
                return fns
    if report is not None and not strict:
        report("loading the model's kernels with numba, and writing their machine code for "
               "the next runs (the first run also compiles them: about 15 s, once) ...")
    from . import kernels
    kernels.warm_up()
    try:
        native.build()                 # for the next process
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
