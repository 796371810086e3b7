"""The model's kernels as machine code that loads without numba.

numba compiles the kernels of :mod:`orthoglide.kernels` and caches them on disk, but using
its cache takes numba itself: importing it (about 0.2 s) and, at the first call, building
its type registries (about 0.25 s, scipy's import included). A single short run spends
more time there than stepping. So the first process that compiles the kernels also
writes, under :func:`cache_root`, the machine code of one C-callable wrapper per kernel
that Python code calls (:data:`ENTRIES`); later processes load that code with llvmlite's
JIT linker alone and call it through ctypes (:func:`load`), in tens of milliseconds.

The code is numba's: each wrapper is a numba ``cfunc`` that calls the kernel's compiled
function, and the object code written is the one numba produced for it, for this machine's
CPU. Results are therefore bit for bit those of the numba dispatchers
(``tests/test_native_kernels.py`` runs every shipped scenario both ways).

A wrapper's C signature is ``int64 w(double *s, int64 *n, double **a, double *out)``: the
kernel's scalar arguments in ``s`` (integers as exact doubles), its arrays as pointers in
``a`` with their lengths in ``n``, its results in ``out`` (a status as an exact double);
an integer result is the return value. The error path numba compiles into every wrapper
(a kernel raising, e.g. dividing by zero) calls numba's runtime helpers; here they are
small functions defined in the same JIT engine that record the error (and the pickled
exception numba would have raised), which the Python side re-raises after the call. A
kernel that allocates (it would need numba's allocator) is refused when the code is
built, and the kernels then stay on numba.

The folder is keyed by the hash of the kernels' source files, the versions of numba and
llvmlite that built the code, and the CPU's name and features; it is written once, by
whichever process gets there first (written aside, then renamed into place).
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import operator
import os
import pickle
import struct
import sys
import threading
from pathlib import Path

import numpy as np

_PACKAGE_DIR = Path(__file__).resolve().parent

#: the kernels Python code calls (components, model); each becomes one wrapper
ENTRIES = ("plant_step", "joint_state", "integrate", "ctc_law", "joint_ctc_law",
           "single_axis_law", "joint_reference", "pose_from_joints", "fkm", "ikm", "deltas",
           "inverse_dynamics", "forward_dynamics", "mass_matrix", "_dinv_rows")

#: the source files whose text the machine code depends on
_SOURCES = ("kernels.py", "params.py", "status.py", "native.py")

#: runtime helpers a wrapper may reference only on its error path (stubbed, see above)
_ERROR_PATH_PREFIXES = ("numba_", "NRT_", "Py", "_Py")
#: helpers that mean the kernel allocates memory: refused
_ALLOCATING = ("NRT_MemInfo_alloc", "NRT_MemInfo_new", "NRT_Allocate", "NRT_MemInfo_varsize")


class NativeError(RuntimeError):
    """The machine code cannot be built or loaded here (the kernels stay on numba)."""


def cache_root() -> Path:
    """The user-wide cache folder of this project: ``$ORTHOGLIDE_CACHE_DIR`` if set, else
    ``$XDG_CACHE_HOME/orthoglide-cosim`` (``~/.cache/orthoglide-cosim``)."""
    env = os.environ.get("ORTHOGLIDE_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "orthoglide-cosim"


def _llvm():
    import llvmlite.binding as llvm
    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    return llvm


def _version(dist: str) -> str:
    """A distribution's version read from its metadata file (faster than importlib.metadata
    and without importing the package)."""
    import importlib.util
    spec = importlib.util.find_spec(dist)
    if spec is None or not spec.submodule_search_locations:
        raise NativeError(f"{dist} is not installed")
    path = Path(next(iter(spec.submodule_search_locations))) / "_version.py"
    text = path.read_text() if path.is_file() else ""
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def folder() -> Path:
    """Where this source's machine code lives for this machine and these compilers."""
    llvm = _llvm()
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update((_PACKAGE_DIR / name).read_bytes())
    for part in (_version("numba"), _version("llvmlite"), llvm.get_host_cpu_name(),
                 llvm.get_host_cpu_features().flatten(), sys.platform):
        h.update(part.encode())
    return cache_root() / "native" / h.hexdigest()[:24]


# --- building (needs numba) -------------------------------------------------------------

def _kind(t, what: str) -> str:
    from numba import types
    t = types.unliteral(t)
    if t == types.float64:
        return "f"
    if t == types.int64:
        return "i"
    if isinstance(t, types.Array) and t.dtype == types.float64 and t.ndim == 1 \
            and t.layout == "C" and t.mutable:
        return "a"
    raise NativeError(f"{what}: type {t} has no native wrapper (float64, int64 or a "
                      f"C-contiguous float64 vector)")


def _leaves(ret, path=""):
    """(index expression, kind) of each scalar of a result spec, in order."""
    if isinstance(ret, str):
        return [(path, ret)]
    return [leaf for j, r in enumerate(ret) for leaf in _leaves(r, f"{path}[{j}]")]


def _result_spec(t, what: str):
    """A kernel result type as a spec: "f", "i", or a (nested) list of them."""
    from numba import types
    if isinstance(t, types.BaseTuple):
        return [_result_spec(e, f"{what}[{j}]") for j, e in enumerate(t)]
    kind = _kind(t, what)
    if kind == "a":
        raise NativeError(f"{what} is an array")
    return kind


def _wrapper_source(args: list[str], ret) -> str:
    """The Python text of the cfunc that calls the kernel (called K in it)."""
    s = n = 0
    call = []
    for kind in args:
        if kind == "a":
            call.append(f"carray(a[{n}], (n[{n}],))")
            n += 1
        else:
            call.append(f"s[{s}]" if kind == "f" else f"int(s[{s}])")
            s += 1
    lines = [f"r = K({', '.join(call)})"]
    if ret == "i":
        lines.append("return r")
    else:
        # an integer result goes to its slot as an int64 (iout is out seen as int64)
        lines.append("iout = carray(out, (%d,)).view(np.int64)" % len(_leaves(ret)))
        lines += [f"{'iout' if kind == 'i' else 'out'}[{j}] = r{path}"
                  for j, (path, kind) in enumerate(_leaves(ret))]
        lines.append("return 0")
    return "def w(s, n, a, out):\n" + "".join(f"    {line}\n" for line in lines)


#: the kernels' parameters that are float64 vectors, and those that are integers (every
#: other parameter is a float64 scalar); a kernel's types are read from these names, not
#: from what numba compiled in this process (a call with an int where a float goes
#: compiles another signature)
ARRAY_PARAMS = frozenset({"p", "state", "joints", "out", "integral"})
INT_PARAMS = frozenset({"n_sub"})


def _argument_types(disp, name: str) -> tuple:
    import inspect

    from numba import types
    out = []
    for param in inspect.signature(disp.py_func).parameters:
        out.append(types.float64[::1] if param in ARRAY_PARAMS else
                   types.int64 if param in INT_PARAMS else types.float64)
    return tuple(out)


def build(kernels=None) -> Path:
    """Compile the wrappers of :data:`ENTRIES` with numba and write their machine code to
    :func:`folder` (nothing to do if it is there). Raises :class:`NativeError` if a kernel
    cannot have a wrapper."""
    target = folder()
    if (target / "manifest.json").is_file():
        try:
            _read(target)
            return target
        except NativeError:              # damaged: built again
            import shutil
            shutil.rmtree(target, ignore_errors=True)
    llvm = _llvm()
    from numba import carray, cfunc, types
    if kernels is None:
        from . import kernels
    kernels.warm_up()
    sig = types.int64(types.CPointer(types.float64), types.CPointer(types.int64),
                      types.CPointer(types.CPointer(types.float64)),
                      types.CPointer(types.float64))
    manifest = {"entries": {}, "stubs": set(), "data": set(), "libc": set()}
    objects = {}
    for name in ENTRIES:
        disp = getattr(kernels, name)
        argtypes = _argument_types(disp, name)
        disp.compile(argtypes)           # (from numba's cache) whatever else was compiled
        nsig = disp.overloads[argtypes].signature
        args = [_kind(t, f"kernel {name}, argument {i}") for i, t in enumerate(nsig.args)]
        ret = _result_spec(nsig.return_type, f"kernel {name}, result")
        scope = {"K": disp, "carray": carray, "np": np}
        exec(compile(_wrapper_source(args, ret), f"<native wrapper of {name}>", "exec"),
             scope)
        wrapper = cfunc(sig, cache=False)(scope["w"])
        lib = wrapper._library
        module = llvm.parse_assembly(lib.get_llvm_str())
        for fn in module.functions:
            if not fn.is_declaration or fn.name.startswith("llvm."):
                continue
            if fn.name.startswith(_ALLOCATING):
                raise NativeError(f"kernel {name} allocates memory ({fn.name})")
            (manifest["stubs"] if fn.name.startswith(_ERROR_PATH_PREFIXES)
             else manifest["libc"]).add(fn.name)
        for gv in module.global_variables:
            if gv.is_declaration:
                if not gv.name.startswith(_ERROR_PATH_PREFIXES):
                    raise NativeError(f"kernel {name} refers to the external data {gv.name}")
                manifest["data"].add(gv.name)
        objects[name] = lib.serialize_using_object_code()[2][0]
        manifest["entries"][name] = {"symbol": wrapper.native_name, "args": args, "ret": ret,
                                     "object": f"{name}.o",
                                     "sha256": hashlib.sha256(objects[name]).hexdigest()}
    for key in ("stubs", "data", "libc"):
        manifest[key] = sorted(manifest[key])
    tmp = target.with_name(f"{target.name}.tmp-{os.getpid()}")
    tmp.mkdir(parents=True, exist_ok=True)
    for name, code in objects.items():
        (tmp / f"{name}.o").write_bytes(code)
    (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1))
    try:
        os.rename(tmp, target)
    except OSError:  # another process wrote it first
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
    return target


# --- loading (no numba) -----------------------------------------------------------------

_PROTO = ctypes.PYFUNCTYPE(ctypes.c_int64, ctypes.c_void_p, ctypes.c_void_p,
                           ctypes.c_void_p, ctypes.c_void_p)


def _stub_module(stubs: list[str], data: list[str]) -> str:
    """LLVM IR of the error-path helpers: each records that it ran; numba_unpickle also
    keeps the pickled exception it was given."""
    out = ["@orthoglide_error = global i32 0",
           "@orthoglide_pickle = global i8* null",
           "@orthoglide_pickle_len = global i32 0"]
    for name in stubs:
        if name == "numba_unpickle":
            out.append("define i8* @numba_unpickle(i8* %d, i32 %n, i8* %h) {\n"
                       "  store i32 1, i32* @orthoglide_error\n"
                       "  store i8* %d, i8** @orthoglide_pickle\n"
                       "  store i32 %n, i32* @orthoglide_pickle_len\n"
                       "  ret i8* null\n}")
        else:
            out.append(f"define i8* @{name}(...) {{\n  store i32 1, i32* @orthoglide_error\n"
                       f"  ret i8* null\n}}")
    out += [f"@{name} = global [64 x i8] zeroinitializer" for name in data]
    return "\n".join(out) + "\n"


#: one kernel call at a time in a process: a kernel's buffers and the error record are
#: shared, and threads of one process may step FMUs of ours at once (as libcosim does)
_CALLS = threading.Lock()


class Kernel:
    """One kernel's machine code, called like the numba dispatcher it was built from.

    A call packs the scalars, the arrays' pointers and their lengths into one buffer
    (one ``struct.pack_into``), calls the wrapper, and reads the results, floats and
    integers, from a second buffer in one ``struct.unpack_from``."""

    _ARRAYS: dict[int, tuple] = {}   # id(array) -> (array, pointer, length)

    def __init__(self, name: str, address: int, args: list[str], ret, error):
        self.__name__ = name
        self._fn = _PROTO(address)
        self._nargs = len(args)
        self._ret = ret
        self._error = error
        scalars = [i for i, k in enumerate(args) if k != "a"]
        self._arrays = [i for i, k in enumerate(args) if k == "a"]
        self._pick = (lambda a: ()) if not scalars else (
            (lambda a, i=scalars[0]: (a[i],)) if len(scalars) == 1
            else operator.itemgetter(*scalars))
        ns, na = len(scalars), len(self._arrays)
        self._fmt = f"={ns}d{na}Q{na}q"
        self._in = ctypes.create_string_buffer(max(8, struct.calcsize(self._fmt)))
        base = ctypes.addressof(self._in)
        leaves = _leaves(ret)
        self._out_fmt = "=" + "".join("q" if kind == "i" else "d" for _, kind in leaves)
        self._out = ctypes.create_string_buffer(max(8, 8 * len(leaves)))
        self._ptrs = (base, base + 8 * (ns + na), base + 8 * ns, ctypes.addressof(self._out))
        self._flat = not isinstance(ret, str) and all(isinstance(r, str) for r in ret)
        self._lock = _CALLS

    def _pointer(self, a, i: int) -> tuple:
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 1
                and a.flags.c_contiguous and a.flags.writeable):
            got = type(a).__name__ + (f" {a.dtype}{a.shape}" if isinstance(a, np.ndarray)
                                      else "")
            raise TypeError(f"{self.__name__}: argument {i} must be a writeable "
                            f"C-contiguous float64 vector, got {got}")
        if len(self._ARRAYS) > 256:
            self._ARRAYS.clear()
        hit = self._ARRAYS[id(a)] = (a, a.ctypes.data, a.shape[0])
        return hit

    def __call__(self, *args):
        if len(args) != self._nargs:
            raise TypeError(f"{self.__name__}() takes {self._nargs} arguments, "
                            f"{len(args)} given")
        ptrs, lens = [], []
        for i in self._arrays:
            a = args[i]
            hit = self._ARRAYS.get(id(a))
            if hit is None or hit[0] is not a:
                hit = self._pointer(a, i)
            ptrs.append(hit[1])
            lens.append(hit[2])
        with self._lock:
            struct.pack_into(self._fmt, self._in, 0, *self._pick(args), *ptrs, *lens)
            r = self._fn(*self._ptrs)
            if self._error[0].value:
                self._raise()
            if self._ret == "i":
                return r
            out = struct.unpack_from(self._out_fmt, self._out)
        if self._flat:
            return out
        return _rebuild(iter(out), self._ret)

    def _raise(self):
        flag, data, size = self._error
        flag.value = 0
        exc = None
        if data.value and size.value > 0:
            try:
                got = pickle.loads(ctypes.string_at(data.value, size.value))
                cls, exc_args = got[0], got[1]
                if isinstance(cls, type) and issubclass(cls, BaseException):
                    exc = cls(*exc_args)
            except Exception:  # noqa: BLE001 - fall back to the generic error below
                exc = None
            data.value = None
            size.value = 0
        if exc is None:
            exc = RuntimeError(f"{self.__name__}: the compiled kernel raised an error; run with ORTHOGLIDE_KERNELS=numba to "
                               f"see numba's message")
        raise exc


def _rebuild(leaves, ret):
    """The (nested) tuple of spec ``ret`` from an iterator over its leaves."""
    if isinstance(ret, str):
        return next(leaves)
    return tuple(_rebuild(leaves, r) for r in ret)


_ENGINES: list = []    # the JIT engines stay alive as long as the process


def _read(target: Path) -> tuple[dict, dict[str, bytes]]:
    """The manifest and the object code of each entry, checked against the hashes the
    manifest holds (linking damaged object code would crash the process)."""
    path = target / "manifest.json"
    if not path.is_file():
        raise NativeError(f"no machine code built yet in {target}")
    try:
        manifest = json.loads(path.read_text())
        entries = manifest["entries"]
        if sorted(entries) != sorted(ENTRIES):
            raise ValueError("the kernels listed differ from this source's")
        code = {}
        for name, entry in entries.items():
            code[name] = (target / entry["object"]).read_bytes()
            if hashlib.sha256(code[name]).hexdigest() != entry["sha256"]:
                raise ValueError(f"{entry['object']} does not match its hash")
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise NativeError(f"the machine code in {target} is damaged ({e}); the next run "
                          "that loads numba builds it again") from None
    return manifest, code


def load() -> dict[str, Kernel]:
    """The kernels of :data:`ENTRIES` from their machine code. Raises :class:`NativeError`
    if it is not built for this source and machine, is damaged, or cannot be linked here."""
    if os.name != "posix":
        raise NativeError("the machine code is linked in process on POSIX systems only")
    target = folder()
    manifest, code = _read(target)
    try:
        return _link(manifest, code)
    except RuntimeError as e:           # llvmlite's errors
        raise NativeError(f"the machine code in {target} cannot be linked here: {e}") \
            from None


def _link(manifest: dict, code: dict[str, bytes]) -> dict[str, Kernel]:
    llvm = _llvm()
    process = ctypes.CDLL(None)
    for name in manifest["libc"]:
        try:
            llvm.add_symbol(name, ctypes.cast(getattr(process, name), ctypes.c_void_p).value)
        except AttributeError:
            raise NativeError(f"the C library symbol {name} is not in this process") from None
    tm = llvm.Target.from_default_triple().create_target_machine(jit=True)
    stubs = llvm.parse_assembly(_stub_module(manifest["stubs"], manifest["data"]))
    engine = llvm.create_mcjit_compiler(stubs, tm)
    for name in manifest["entries"]:
        engine.add_object_file(llvm.ObjectFileRef.from_data(code[name]))
    engine.finalize_object()
    _ENGINES.append(engine)
    error = (ctypes.c_int32.from_address(engine.get_global_value_address("orthoglide_error")),
             ctypes.c_void_p.from_address(engine.get_global_value_address("orthoglide_pickle")),
             ctypes.c_int32.from_address(
                 engine.get_global_value_address("orthoglide_pickle_len")))
    out = {}
    for name, entry in manifest["entries"].items():
        address = engine.get_function_address(entry["symbol"])
        if not address:
            raise RuntimeError(f"the symbol of {name} is not found after linking")
        ret = entry["ret"] if isinstance(entry["ret"], str) else list(entry["ret"])
        out[name] = Kernel(name, address, entry["args"], ret, error)
    return out
