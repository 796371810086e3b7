"""The model's kernels as machine code that loads without numba (:mod:`native_code`).

Loading numba's cache of :mod:`orthoglide.kernels` takes numba itself, about half a
second, more than a single short run spends stepping. So the first process that compiles
the kernels also writes the machine code of one C-callable wrapper per kernel that Python
code calls (:data:`ENTRIES`), and later processes load it without numba
(:mod:`orthoglide.kernel_api` chooses). The code is numba's, so the results are bit for
bit those of the numba dispatchers (``tests/test_native_kernels.py``).

A wrapper's argument types come from the kernel's parameter names (:data:`ARRAY_PARAMS`
are float64 vectors, :data:`INT_PARAMS` integers, the others float64), not from what
numba happens to have compiled in the process: a call with an int where a float goes
compiles another signature. The folder is keyed by the text of the package's sources.
"""
from __future__ import annotations

from pathlib import Path

import native_code
from native_code import CacheDamaged, CacheUnusable, NativeError  # noqa: F401  (re-exported)

_PACKAGE_DIR = Path(__file__).resolve().parent

#: the kernels Python code calls (model, tests); each becomes one wrapper
KERNELS = ("plant_step", "joint_state", "integrate", "ctc_law", "joint_ctc_law",
           "single_axis_law", "joint_reference", "pose_from_joints", "fkm", "ikm", "deltas",
           "inverse_dynamics", "forward_dynamics", "mass_matrix", "_dinv_rows")
#: the components' compiled steps (:mod:`orthoglide.steps`), called as ``step_<name>``
STEPS = ("plant", "encoders", "camera", "camera_image", "trajectory", "single_axis",
         "joint_ctc", "cartesian_ctc", "vision_ctc")
ENTRIES = KERNELS + tuple(f"step_{name}" for name in STEPS)


#: the kernels' parameters that are float64 vectors, and those that are integers (every
#: other parameter is a float64 scalar)
ARRAY_PARAMS = frozenset({"p", "state", "joints", "out", "integral"})
INT_PARAMS = frozenset({"n_sub"})


def folder(root: Path | None = None) -> Path:
    """Where the kernels' machine code lives for this source text and this machine, in
    the cache ``root`` (else :func:`native_code.cache_root`)."""
    # every source of the package: the steps compile in what they import
    return native_code.folder("orthoglide-kernels", sorted(_PACKAGE_DIR.glob("*.py")), root)


def _argument_types(disp) -> tuple:
    import inspect

    from numba import types
    return tuple(types.float64[::1] if param in ARRAY_PARAMS else
                 types.int64 if param in INT_PARAMS else types.float64
                 for param in inspect.signature(disp.py_func).parameters)


def step_argument_types() -> tuple:
    """The argument types of every compiled step: (op, p, x, u, y, t, h)."""
    from numba import types
    v = types.float64[::1]
    return (types.int64, v, v, v, v, types.float64, types.float64)


def dispatchers() -> dict:
    """Each entry of :data:`ENTRIES` as its numba dispatcher (this imports numba)."""
    from . import kernels, steps
    out = {name: getattr(kernels, name) for name in KERNELS}
    out.update({f"step_{name}": getattr(steps, name) for name in STEPS})
    return out


def build() -> Path:
    """Compile the wrappers of :data:`ENTRIES` with numba and write their machine code to
    :func:`folder` (nothing to do if it is there and sound; built again if damaged). Each
    kernel is compiled, or loaded from numba's cache, for its wrapper's argument types
    there. Raises :class:`CacheUnusable` where the cache cannot be written or trusted."""
    fns = dispatchers()
    return native_code.build(folder(), {
        name: (fn, step_argument_types() if name.startswith("step_") else _argument_types(fn))
        for name, fn in fns.items()})


def load(root: Path | None = None) -> dict:
    """The kernels of :data:`ENTRIES` from their machine code in the cache ``root`` (else
    :func:`native_code.cache_root`). Raises :class:`NativeError` if it is not built for
    this source and machine or cannot be linked here, :class:`CacheDamaged` if it is
    damaged, :class:`CacheUnusable` if the cache is not trusted."""
    return native_code.load(folder(root), ENTRIES, root)


if __name__ == "__main__":          # python -m orthoglide.native: build the machine code
    import sys

    try:
        print(build())
    except NativeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)
