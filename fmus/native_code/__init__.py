"""numba functions as machine code written once and loaded without numba.

Using numba's own cache takes numba itself: importing it (about 0.2 s) and, at the first
call, building its type registries (about 0.25 s, scipy's import included). A process
that runs little spends more time there than running. This package keeps, for chosen
numba functions, the machine code of one C-callable wrapper each (a numba ``cfunc`` that
calls the function): :func:`build` compiles and writes it, in a process that has numba;
:func:`load` links it in process with llvmlite's JIT linker alone and returns callables
that take and return what the numba function does, in tens of milliseconds.

The code is numba's: the object code numba produced for the wrapper, for this machine's
CPU, so results are bit for bit those of the numba function. A wrapper's C signature is
``int64 w(double *s, int64 *n, void **a, double *out)``: the float arguments in ``s``,
the integer and boolean ones and every array's shape in ``n`` (in argument order), the
arrays' data pointers in ``a``, the results in ``out`` (integers as int64 in their
slots); an integer result is the return value itself.

The error path numba compiles into every wrapper (the function raising, e.g. dividing by
zero) calls numba's runtime helpers; here they are small functions defined in the same JIT
engine that record the error and the pickled exception numba would have raised, which the
Python side raises after the call. A function that allocates memory (it would need
numba's allocator) is refused by :func:`build`.

The cache is trusted as ssh trusts its keys: machine code is loaded, and written, only
where the cache's root, every folder from it down to the files, and the files themselves
are owned by the user and writable by no one else (:func:`check_private`); a cache that
is not is refused whole (:class:`CacheUnusable`), and the caller runs numba instead. What
:func:`build` writes is private (folders 0o700, files 0o600). The manifest is sealed
(``manifest.sha256``: the hash of its text and of the folder's name, the sources' key),
and it holds each object file's hash: a folder whose seal, manifest or objects do not
match is damaged, and built again. A file is read only if it is a regular one, of bounded
size (:func:`read_private`): never a FIFO, a device or a symbolic link.

Used by the Orthoglide model (:mod:`orthoglide.native`, its kernels) and by the master's
compiled tick loop; embedded in our FMUs beside the model package.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import operator
import os
import pickle
import stat
import struct
import sys
import threading
from pathlib import Path

import numpy as np

#: runtime helpers a wrapper may reference only on its error path (stubbed, see above)
_ERROR_PATH_PREFIXES = ("numba_", "NRT_", "Py", "_Py")
#: helpers that mean the function allocates memory: refused
_ALLOCATING = ("NRT_MemInfo_alloc", "NRT_MemInfo_new", "NRT_Allocate", "NRT_MemInfo_varsize")
#: the array element types a wrapper passes
DTYPES = ("float64", "int64", "uint64", "int32", "uint32", "uint8")


#: the largest file the cache reads (a manifest, an object file, a numba index)
MAX_FILE_BYTES = 256 << 20
#: the name of the manifest's seal in a machine code's folder
SEAL = "manifest.sha256"


class NativeError(RuntimeError):
    """The machine code cannot be built, found or loaded here (use numba instead)."""


class CacheUnusable(NativeError):
    """The cache cannot be written, or is not trusted: nothing is loaded from it, nor
    written into it."""


class CacheDamaged(NativeError):
    """The machine code in the cache does not match its seal or its hashes, or is not laid
    out as it is written: :func:`build` writes it again."""


#: the cache problems told to the user in this process (by whoever met them first: the
#: same cause, met again, is not told twice)
TOLD: list[str] = []


def cache_root() -> Path:
    """The user-wide cache folder of this project: ``$ORTHOGLIDE_CACHE_DIR`` if set, else
    ``$XDG_CACHE_HOME/orthoglide-cosim`` (``~/.cache/orthoglide-cosim``)."""
    env = os.environ.get("ORTHOGLIDE_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "orthoglide-cosim"


def _untrusted(st: os.stat_result, path) -> str | None:
    """Why a file or folder with this status is not trusted (None: it is)."""
    if st.st_uid != os.getuid():
        return f"{path} is owned by uid {st.st_uid}, not by this user (uid {os.getuid()})"
    if st.st_mode & stat.S_IWOTH:
        return f"{path} is writable by others (mode {stat.S_IMODE(st.st_mode):o})"
    if st.st_mode & stat.S_IWGRP:
        return f"{path} is writable by its group (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def _distrust(why: str) -> CacheUnusable:
    return CacheUnusable(f"the cache is not trusted: {why} (as ssh does with its keys, "
                         "code is loaded only from folders and files the user owns and no "
                         "one else can write)")


def _chain(path: Path, root: Path | None = None) -> tuple[Path, list[Path]]:
    """The cache's root (``root``, else :func:`cache_root`; symbolic links resolved) and
    the folders from it down to ``path``, which must lie in it."""
    root = Path(root) if root is not None else cache_root()
    path = Path(path)
    try:
        rel = Path(os.path.abspath(path)).relative_to(os.path.abspath(root))
    except ValueError:
        raise NativeError(f"{path} is not in the cache {root}") from None
    real = Path(os.path.realpath(root))
    return real, [real.joinpath(*rel.parts[:i + 1]) for i in range(len(rel.parts))]


def check_private(path: Path, root: Path | None = None) -> bool:
    """Whether the folder ``path`` of the cache exists, having checked that the cache's
    root and every folder down to ``path`` that exists is a folder (not a symbolic link,
    below the root) owned by the user and writable by no one else; raises
    :class:`CacheUnusable` if one is not. ``root``: the cache's (:func:`cache_root`)."""
    root, folders = _chain(path, root)
    for i, p in enumerate([root, *folders]):
        try:
            st = os.stat(p) if i == 0 else os.lstat(p)
        except FileNotFoundError:
            return False
        except OSError as e:
            raise CacheUnusable(f"the cache cannot be read: {p}: {e.strerror}") from None
        if not stat.S_ISDIR(st.st_mode):
            raise CacheUnusable(f"the cache cannot be written: {p} is not a folder")
        why = _untrusted(st, p)
        if why:
            raise _distrust(why)
    return True


def make_private(path: Path, root: Path | None = None) -> Path:
    """The folder ``path`` of the cache, made where missing (with its parents, 0o700)
    and checked as :func:`check_private` does; raises :class:`CacheUnusable` if it cannot
    be made or is not trusted."""
    root, folders = _chain(path, root)
    missing = [p for p in [*reversed(root.parents), root, *folders] if not os.path.lexists(p)]
    for p in missing:
        try:
            os.mkdir(p, 0o700)
        except FileExistsError:          # made by another process meanwhile
            pass
        except OSError as e:
            raise CacheUnusable(f"the cache cannot be written: {p}: {e.strerror}") from None
    check_private(path, root)
    return Path(path)


def read_private(path: Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a file of the cache, read only if it is a regular file (never a
    symbolic link, a FIFO or a device: it is opened without following links and without
    blocking, then looked at), of at most ``limit`` bytes, owned by the user and writable
    by no one else. Raises FileNotFoundError if it is missing, :class:`CacheUnusable` if
    it is not trusted, :class:`NativeError` if it is not a regular file or too large."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise
    except OSError as e:
        what = "is a symbolic link" if e.errno == errno.ELOOP else "cannot be opened"
        raise NativeError(f"{Path(path).name} is not a regular file: it {what} "
                          f"({e.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise NativeError(f"{Path(path).name} is not a regular file")
        why = _untrusted(st, path)
        if why:
            raise _distrust(why)
        if st.st_size > limit:
            raise NativeError(f"{Path(path).name} is larger than {limit} bytes")
        chunks, left = [], st.st_size + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        data = b"".join(chunks)
    finally:
        os.close(fd)
    if len(data) > limit:
        raise NativeError(f"{Path(path).name} is larger than {limit} bytes")
    return data


def write_private(path: Path, data: bytes) -> None:
    """Write a file of the cache whole (a temporary file beside it, renamed over it),
    readable and writable by the user alone (0o600)."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")
    with contextlib.suppress(FileNotFoundError):     # left by a dead process of this id
        os.unlink(tmp)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC,
                 0o600)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _seal(target: Path, manifest: bytes) -> str:
    """The seal of a manifest: the hash of the folder's name (the key of what made it)
    and of its text."""
    return hashlib.sha256(Path(target).name.encode() + b"\0" + manifest).hexdigest()


def _llvm():
    import llvmlite.binding as llvm
    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    return llvm


def version(dist: str) -> str:
    """A hash of a distribution's ``_version.py`` (found without importing the package)."""
    import importlib.util
    spec = importlib.util.find_spec(dist)
    if spec is None or not spec.submodule_search_locations:
        raise NativeError(f"{dist} is not installed")
    path = Path(next(iter(spec.submodule_search_locations))) / "_version.py"
    text = path.read_text() if path.is_file() else ""
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def folder(name: str, sources, root: Path | None = None) -> Path:
    """Where the machine code named ``name`` lives for these source files (their text),
    this package, the installed numba and llvmlite, and this machine's CPU, in the cache
    ``root`` (else :func:`cache_root`)."""
    llvm = _llvm()
    h = hashlib.sha256()
    for path in (*sources, Path(__file__)):
        h.update(Path(path).read_bytes())
    for part in (version("numba"), version("llvmlite"), llvm.get_host_cpu_name(),
                 llvm.get_host_cpu_features().flatten(), sys.platform):
        h.update(part.encode())
    return Path(root or cache_root()) / "native" / f"{name}-{h.hexdigest()[:24]}"


def built(target: Path) -> bool:
    """Whether :func:`build` has written ``target`` (not whether it is sound)."""
    return (Path(target) / "manifest.json").is_file()


# --- building (needs numba) -------------------------------------------------------------

def _kind(t, what: str, result: bool = False) -> str:
    """An argument's or a result's kind: f (float64), b (boolean), an integer's dtype
    (``int64``; ``i`` for any integer result), or an array ``dtype[ndim]``."""
    from numba import types
    t = types.unliteral(t)
    if t == types.float64:
        return "f"
    if isinstance(t, types.Integer):
        return "i" if result else str(t)
    if isinstance(t, types.Boolean):
        return "b"
    if isinstance(t, types.Array) and str(t.dtype) in DTYPES and t.layout == "C" \
            and t.mutable:
        return f"{t.dtype}[{t.ndim}]"
    raise NativeError(f"{what}: type {t} has no native wrapper (float64, an integer, a "
                      f"boolean, or a C-contiguous array of {', '.join(DTYPES)})")


def _leaves(ret, path=""):
    """(index expression, kind) of each scalar of a result spec, in order."""
    if isinstance(ret, str):
        return [(path, ret)]
    return [leaf for j, r in enumerate(ret) for leaf in _leaves(r, f"{path}[{j}]")]


def _result_spec(t, what: str):
    """A result type as a spec: "f", "i", "b", or a (nested) list of them."""
    from numba import types
    if isinstance(t, types.BaseTuple):
        return [_result_spec(e, f"{what}[{j}]") for j, e in enumerate(t)]
    kind = _kind(t, what, result=True)
    if "[" in kind:
        raise NativeError(f"{what} is an array")
    return kind


def _ndim(kind: str) -> int:
    return int(kind[kind.index("[") + 1:-1])


def _wrapper_source(args: list[str], ret) -> str:
    """The Python text of the cfunc that calls the function (called K in it)."""
    s = n = a = 0
    call = []
    for kind in args:
        if kind == "f":
            call.append(f"s[{s}]")
            s += 1
        elif "[" not in kind:           # an integer of its own type, or a boolean
            call.append(f"n[{n}] != 0" if kind == "b" else f"np.{kind}(n[{n}])")
            n += 1
        else:
            dtype, ndim = kind[:kind.index("[")], _ndim(kind)
            shape = ", ".join(f"n[{n + d}]" for d in range(ndim))
            call.append(f"carray(a[{a}], ({shape},), np.{dtype})")
            n += ndim
            a += 1
    lines = [f"r = K({', '.join(call)})"]
    if ret == "i":
        lines.append("return r")
    else:
        leaves = _leaves(ret)
        # an integer result goes to its slot as an int64 (iout is out seen as int64)
        lines.append(f"iout = carray(out, ({len(leaves)},)).view(np.int64)")
        lines += [f"{'out' if kind == 'f' else 'iout'}[{j}] = r{path}"
                  for j, (path, kind) in enumerate(leaves)]
        lines.append("return 0")
    return "def w(s, n, a, out):\n" + "".join(f"    {line}\n" for line in lines)


def build(target: Path, functions: dict, root: Path | None = None) -> Path:
    """Compile a wrapper of each numba function of ``functions`` (name -> (dispatcher,
    tuple of numba argument types)) and write their machine code to ``target`` (nothing
    to do if it is there and sound; built again if it is damaged), in the cache ``root``
    (else :func:`cache_root`). Raises :class:`NativeError` if a function cannot have a
    wrapper, :class:`CacheUnusable` if the cache cannot be written or is not trusted."""
    import shutil

    target = Path(target)
    make_private(target.parent, root)    # before compiling: a cache it cannot write
    if check_private(target, root) and built(target):
        try:
            _read(target, functions, root)
            return target
        except CacheDamaged:             # built again
            shutil.rmtree(target, ignore_errors=True)
    llvm = _llvm()
    from numba import carray, cfunc, types
    sig = types.int64(types.CPointer(types.float64), types.CPointer(types.int64),
                      types.CPointer(types.voidptr), types.CPointer(types.float64))
    manifest = {"entries": {}, "stubs": set(), "data": set(), "libc": set()}
    objects = {}
    for name, (disp, argtypes) in functions.items():
        argtypes = tuple(argtypes)
        disp.compile(argtypes)           # (from numba's cache) whatever else was compiled
        nsig = disp.overloads[argtypes].signature
        args = [_kind(t, f"{name}, argument {i}") for i, t in enumerate(nsig.args)]
        ret = _result_spec(nsig.return_type, f"{name}, result")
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
                raise NativeError(f"{name} allocates memory ({fn.name})")
            (manifest["stubs"] if fn.name.startswith(_ERROR_PATH_PREFIXES)
             else manifest["libc"]).add(fn.name)
        for gv in module.global_variables:
            if gv.is_declaration:
                if not gv.name.startswith(_ERROR_PATH_PREFIXES):
                    raise NativeError(f"{name} refers to the external data {gv.name}")
                manifest["data"].add(gv.name)
        objects[name] = lib.serialize_using_object_code()[2][0]
        manifest["entries"][name] = {"symbol": wrapper.native_name, "args": args, "ret": ret,
                                     "object": f"{name}.o",
                                     "sha256": hashlib.sha256(objects[name]).hexdigest()}
    for key in ("stubs", "data", "libc"):
        manifest[key] = sorted(manifest[key])
    _write(target, manifest, objects)
    return target


def _write(target: Path, manifest: dict, objects: dict[str, bytes]) -> None:
    """The folder ``target``: its object files, manifest and seal written to a private
    folder beside it, renamed to it whole."""
    import shutil

    tmp = target.with_name(f"{target.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)           # left by a dead process of this id
    text = json.dumps(manifest, indent=1).encode()
    try:
        os.mkdir(tmp, 0o700)
        for name, code in objects.items():
            write_private(tmp / f"{name}.o", code)
        write_private(tmp / "manifest.json", text)
        write_private(tmp / SEAL, _seal(target, text).encode())
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise CacheUnusable(f"the cache cannot be written: {e.filename or tmp}: "
                            f"{e.strerror or e}") from None
    try:
        os.rename(tmp, target)
    except OSError:  # another process wrote it first
        shutil.rmtree(tmp, ignore_errors=True)


# --- loading (no numba) -----------------------------------------------------------------

_PROTO = ctypes.PYFUNCTYPE(ctypes.c_int64, ctypes.c_void_p, ctypes.c_void_p,
                           ctypes.c_void_p, ctypes.c_void_p)



def _stub_module(stubs: list[str], data: list[str]) -> str:
    """LLVM IR of the error-path helpers: each records that it ran; numba_unpickle also
    keeps the pickled exception it was given."""
    out = ["@native_code_error = global i32 0",
           "@native_code_pickle = global i8* null",
           "@native_code_pickle_len = global i32 0"]
    for name in stubs:
        if name == "numba_unpickle":
            out.append("define i8* @numba_unpickle(i8* %d, i32 %n, i8* %h) {\n"
                       "  store i32 1, i32* @native_code_error\n"
                       "  store i8* %d, i8** @native_code_pickle\n"
                       "  store i32 %n, i32* @native_code_pickle_len\n"
                       "  ret i8* null\n}")
        else:
            out.append(f"define i8* @{name}(...) {{\n  store i32 1, i32* @native_code_error\n"
                       f"  ret i8* null\n}}")
    out += [f"@{name} = global [64 x i8] zeroinitializer" for name in data]
    return "\n".join(out) + "\n"


class Function:
    """One function's machine code, called like the numba dispatcher it was built from.

    A call packs the floats, the integers and shapes, and the arrays' pointers into one
    buffer (one ``struct.pack_into``), calls the wrapper, and reads the results from a
    second buffer in one ``struct.unpack_from``."""

    _ARRAYS: dict[int, tuple] = {}   # id(array) -> (array, pointer, shape)

    def __init__(self, name: str, address: int, args: list[str], ret, error, lock):
        self.__name__ = name
        self._lock = lock
        #: the wrapper's address, for compiled callers (the C signature of the module
        #: docstring); ``error_address``: the int32 a call that raised sets to 1
        self.address = address
        self.error_address = ctypes.addressof(error[0])
        self._fn = _PROTO(address)
        self._nargs = len(args)
        self._ret = ret
        self._error = error
        floats = [i for i, k in enumerate(args) if k == "f"]
        self._pick = (lambda a: ()) if not floats else (
            (lambda a, i=floats[0]: (a[i],)) if len(floats) == 1
            else operator.itemgetter(*floats))
        # the other arguments in order: (position, kind, dtype and ndim of an array)
        self._others = [(i, k, None, 0) if "[" not in k else
                        (i, k, np.dtype(k[:k.index("[")]), _ndim(k))
                        for i, k in enumerate(args) if k != "f"]
        n_ints = sum(1 if "[" not in k else _ndim(k) for k in args if k != "f")
        n_ptrs = sum(1 for k in args if "[" in k)
        self._fmt = f"={len(floats)}d{n_ints}q{n_ptrs}Q"
        self._in = ctypes.create_string_buffer(max(8, struct.calcsize(self._fmt)))
        base = ctypes.addressof(self._in)
        leaves = _leaves(ret)
        self._out_fmt = "=" + "".join("d" if kind == "f" else "q" for _, kind in leaves)
        self._out = ctypes.create_string_buffer(max(8, 8 * len(leaves)))
        self._ptrs = (base, base + 8 * len(floats), base + 8 * (len(floats) + n_ints),
                      ctypes.addressof(self._out))
        self._bools = [j for j, (_, kind) in enumerate(leaves) if kind == "b"]
        self._flat = not isinstance(ret, str) and all(isinstance(r, str) for r in ret)

    def _array(self, a, i: int, dtype, ndim: int) -> tuple:
        if not (isinstance(a, np.ndarray) and a.dtype == dtype and a.ndim == ndim
                and a.flags.c_contiguous and a.flags.writeable):
            got = type(a).__name__ + (f" {a.dtype}{a.shape}" if isinstance(a, np.ndarray)
                                      else "")
            raise TypeError(f"{self.__name__}: argument {i} must be a writeable "
                            f"C-contiguous {ndim}-D {dtype} array, got {got}")
        if len(self._ARRAYS) > 256:
            self._ARRAYS.clear()
        hit = self._ARRAYS[id(a)] = (a, a.ctypes.data, a.shape)
        return hit

    def bound(self, *args, free=()):
        """A caller of this function on these arguments, with the scalar ones at the
        positions ``free`` given at each call: ``bound(op, p, x, u, y, 0.0, 0.0,
        free=(0, 5, 6))(STEP, t, h)``. The arrays' pointers and shapes are packed once, so
        a call writes its free values into its own buffers and calls the machine code:
        about a third of a plain call's cost. For a function whose result is an integer;
        the arrays must outlive the caller."""
        if self._ret != "i":
            raise TypeError(f"{self.__name__}: bound() serves functions that return an "
                            "integer")
        if len(args) != self._nargs:
            raise TypeError(f"{self.__name__}() takes {self._nargs} arguments, "
                            f"{len(args)} given")
        others = {i: kind for i, kind, _, _ in self._others}
        floats = [i for i in range(self._nargs) if i not in others]
        s = (ctypes.c_double * max(1, len(floats)))()
        n_vals, ptrs, slots = [], [], {}
        for i, kind, dtype, ndim in self._others:
            a = args[i]
            if dtype is None:
                slots[i] = ("n", len(n_vals))
                n_vals.append((1 if a else 0) if kind == "b" else operator.index(a))
            else:
                _, data, shape = self._array(a, i, dtype, ndim)
                ptrs.append(data)
                n_vals.extend(shape)
        for j, i in enumerate(floats):
            slots[i] = ("s", j)
            s[j] = float(args[i])
        n = (ctypes.c_int64 * max(1, len(n_vals)))(*n_vals)
        a = (ctypes.c_void_p * max(1, len(ptrs)))(*ptrs)
        out = ctypes.create_string_buffer(8)
        for i in free:
            if others.get(i, "f") == "b" or "[" in others.get(i, "f"):
                raise TypeError(f"{self.__name__}: argument {i} is not a float or an "
                                "integer, so it cannot be free")
        where = [slots[i] for i in free]
        fn, error, keep = self._fn, self._error, (args, s, n, a, out)
        setters = [(s if kind == "s" else n, k) for kind, k in where]
        addresses = tuple(ctypes.addressof(b) for b in (s, n, a, out))

        flag = error[0]
        if len(setters) == 3:          # the steps' (op, t, h): unrolled
            (b0, k0), (b1, k1), (b2, k2) = setters

            def call(v0, v1, v2):
                # no lock: the buffers are this caller's own, and the error flag is read
                # under the GIL the call holds (the machine code runs with it held)
                b0[k0] = v0
                b1[k1] = v1
                b2[k2] = v2
                r = fn(*addresses)
                if flag.value:
                    self._raise()
                return r
        else:
            def call(*values):
                for (buf, k), v in zip(setters, values):
                    buf[k] = v
                r = fn(*addresses)
                if flag.value:
                    self._raise()
                return r

        call.keep = keep                  # the buffers and the arrays live as long as it
        return call

    def __call__(self, *args):
        if len(args) != self._nargs:
            raise TypeError(f"{self.__name__}() takes {self._nargs} arguments, "
                            f"{len(args)} given")
        ints, ptrs = [], []
        for i, kind, dtype, ndim in self._others:
            a = args[i]
            if dtype is None:
                ints.append((1 if a else 0) if kind == "b" else operator.index(a))
                continue
            hit = self._ARRAYS.get(id(a))
            if hit is None or hit[0] is not a:
                hit = self._array(a, i, dtype, ndim)
            ptrs.append(hit[1])
            ints.extend(hit[2])
        with self._lock:
            struct.pack_into(self._fmt, self._in, 0, *self._pick(args), *ints, *ptrs)
            r = self._fn(*self._ptrs)
            if self._error[0].value:
                self._raise()
            if self._ret == "i":
                return r
            out = struct.unpack_from(self._out_fmt, self._out)
        if self._bools:
            out = list(out)
            for j in self._bools:
                out[j] = bool(out[j])
        if self._flat:
            return tuple(out)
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
            exc = RuntimeError(f"{self.__name__}: the compiled code raised an error (its "
                               f"numba version gives the message)")
        raise exc


def _rebuild(leaves, ret):
    """The (nested) tuple of spec ``ret`` from an iterator over its leaves."""
    if isinstance(ret, str):
        return next(leaves)
    return tuple(_rebuild(leaves, r) for r in ret)


_ENGINES: list = []    # the JIT engines stay alive as long as the process


def _read(target: Path, names, root: Path | None = None) -> tuple[dict, dict[str, bytes]]:
    """The manifest and the object code of each entry, read from a trusted folder
    (:func:`check_private`), the manifest checked against its seal and the objects
    against the hashes it holds (linking damaged object code would crash the process)."""
    if not (check_private(target, root) and os.path.lexists(target / "manifest.json")):
        raise NativeError(f"no machine code built yet in {target}")
    try:
        text = _read_part(target, "manifest.json")
        if _read_part(target, SEAL, 256).decode("ascii", "replace").strip() != \
                _seal(target, text):
            raise ValueError("manifest.json does not match its seal")
        manifest = json.loads(text)
        _check_manifest(manifest, names)
        code = {}
        for name, entry in manifest["entries"].items():
            code[name] = _read_part(target, entry["object"])
            if hashlib.sha256(code[name]).hexdigest() != entry["sha256"]:
                raise ValueError(f"{entry['object']} does not match its hash")
    except CacheUnusable:
        raise
    except (NativeError, ValueError) as e:
        raise CacheDamaged(f"the machine code in {target} is damaged ({e}); the next run "
                           "that loads numba builds it again") from None
    return manifest, code


def _read_part(target: Path, name: str, limit: int = MAX_FILE_BYTES) -> bytes:
    try:
        return read_private(target / name, limit)
    except FileNotFoundError:
        raise ValueError(f"{name} is missing") from None
    except CacheUnusable:
        raise
    except OSError as e:
        raise ValueError(f"{name} cannot be read: {e.strerror}") from None


def _check_manifest(manifest, names) -> None:
    """Raise ValueError unless ``manifest`` is laid out as :func:`build` writes it, with an
    entry for each of ``names`` (its seal matched: this guards what a seal cannot, a
    manifest of another layout written whole)."""
    entries = manifest.get("entries") if isinstance(manifest, dict) else None
    if not isinstance(entries, dict):
        raise ValueError("its entries are not a table")
    if sorted(entries) != sorted(names):
        raise ValueError(f"it holds {', '.join(sorted(entries))}, not "
                         f"{', '.join(sorted(names))}")
    for key in ("stubs", "data", "libc"):
        if not (isinstance(manifest.get(key), list)
                and all(isinstance(v, str) for v in manifest[key])):
            raise ValueError(f"its {key} are not a list of names")
    for name, e in entries.items():
        if not (isinstance(e, dict) and isinstance(e.get("symbol"), str)
                and isinstance(e.get("args"), list) and isinstance(e.get("sha256"), str)
                and e.get("object") == f"{name}.o" and "ret" in e):
            raise ValueError(f"its entry {name} is not one it writes")


def load(target: Path, names, root: Path | None = None) -> dict[str, Function]:
    """The functions ``names`` from their machine code in ``target`` (in the cache
    ``root``, else :func:`cache_root`). Raises :class:`NativeError` if it is not built or
    cannot be linked here, :class:`CacheDamaged` if it is damaged,
    :class:`CacheUnusable` if the cache is not trusted."""
    if os.name != "posix":
        raise NativeError("the machine code is linked in process on POSIX systems only")
    target = Path(target)
    manifest, code = _read(target, names, root)
    try:
        return _link(manifest, code)
    except RuntimeError as e:           # llvmlite's errors
        raise NativeError(f"the machine code in {target} cannot be linked here: {e}") \
            from None


def _link(manifest: dict, code: dict[str, bytes]) -> dict[str, Function]:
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
    error = (ctypes.c_int32.from_address(engine.get_global_value_address("native_code_error")),
             ctypes.c_void_p.from_address(engine.get_global_value_address("native_code_pickle")),
             ctypes.c_int32.from_address(
                 engine.get_global_value_address("native_code_pickle_len")))
    # one call at a time into this engine's functions: their buffers and the error record
    # are shared, and threads of one process may step FMUs of ours at once (as libcosim
    # does); reentrant, as one of them may call, through an FMU, another's
    lock = threading.RLock()
    out = {}
    for name, entry in manifest["entries"].items():
        address = engine.get_function_address(entry["symbol"])
        if not address:
            raise RuntimeError(f"the symbol of {name} is not found after linking")
        ret = entry["ret"] if isinstance(entry["ret"], str) else list(entry["ret"])
        out[name] = Function(name, address, entry["args"], ret, error, lock)
    return out
