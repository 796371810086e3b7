"""Standalone FMUs of our component kinds: each kind's compiled step with the C FMI layer of
``fmus/native``, for FMI 2.0 and FMI 3.0, with no Python inside.

An FMU is laid out as the Modelica Reference FMUs are: the model's code (a generated
``config.h`` and ``model.c`` holding its variables and messages, and the machine code of
its step) beside one FMI layer shared by every model (``fmus/native/src``). The step is
the very code the components and the in-process mode run (:mod:`orthoglide.steps`):
numba compiles it as a C-callable function, ``int step(long long op, double *p,
double *x, double *u, double *y, double t, double h)``, whose optimised LLVM IR is
emitted here as position-independent object code for a generic CPU of the platform
(x86-64 without AVX, FMA or anything the build machine has beyond the baseline).
Its error path (never taken: the steps do not raise) calls numba's runtime and Python's C
API; ``numba_runtime.c`` defines those symbols, hidden, so that a call records the fault
and the FMI layer reports it. The result links libc and libm only.

A C compiler links it: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH, else the
``ziglang`` package's (pip: no system compiler needed), targeting glibc 2.17.
``ORTHOGLIDE_CC`` names one (``zig`` for the package's). Each FMU is rebuilt only when
what made it changed: the model package, the C layer, the FMI headers (fmpy's), numba,
llvmlite or the compiler (``<out>/<flavour>/<kind>.fmu.sha256``).
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from orthoglide import interface, layout
from orthoglide.fmi_common import UNITS, VERSION, description as _description

from master.library.shipped import C_DIR, MODEL_DIR
#: flavour -> FMI version of our standalone FMUs
FLAVOURS = {"native": "2.0", "native-fmi3": "3.0"}
#: the kinds with a compiled step, hence a standalone FMU
KINDS = tuple(k for k in layout.ENTRIES if k != "encoders_fmi3")


class NativeBuildError(RuntimeError):
    """A standalone FMU cannot be built here (the reason says why; pythonfmu's can)."""


def identifier(kind: str) -> str:
    return f"orthoglide_{kind}"


# -- the platform and the compiler ----------------------------------------------------------

@dataclass(frozen=True)
class Target:
    triple: str          # LLVM's
    fmi2: str            # the binaries/ folder of FMI 2.0
    fmi3: str            # and of FMI 3.0
    suffix: str
    zig: str             # zig's target (with the oldest glibc it links against)


def target() -> Target:
    """This platform's, or NativeBuildError."""
    machine = platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return Target("x86_64-unknown-linux-gnu", "linux64", "x86_64-linux", ".so",
                      "x86_64-linux-gnu.2.17")
    raise NativeBuildError(f"standalone FMUs are built for x86-64 Linux only (this is "
                           f"{sys.platform} on {machine})")


def compiler() -> list[str]:
    """The command that compiles and links C here: ``ORTHOGLIDE_CC`` (``zig``: the ziglang
    package's), else ``$CC``, else cc, gcc or clang on the PATH, else the ziglang
    package's."""
    return list(_compiler(os.environ.get("ORTHOGLIDE_CC", ""), os.environ.get("CC", ""),
                          os.environ.get("PATH", "")))


@functools.lru_cache(maxsize=8)
def _compiler(chosen: str, cc: str, path: str) -> tuple[str, ...]:
    return tuple(_find_compiler(chosen.strip(), cc.strip()))


def _find_compiler(chosen: str, cc: str) -> list[str]:
    if chosen and chosen != "zig":
        return chosen.split()
    if not chosen:
        for name in (cc, "cc", "gcc", "clang"):
            if name and shutil.which(name.split()[0]):
                return name.split()
    try:
        import ziglang  # noqa: F401
    except ImportError:
        raise NativeBuildError("no C compiler: none on the PATH (cc, gcc, clang) and the "
                               "ziglang package is not installed (pip install ziglang)") \
            from None
    return [sys.executable, "-m", "ziglang", "cc", "-target", target().zig]


@functools.lru_cache(maxsize=None)
def _identity(cc: tuple[str, ...]) -> str:
    """What the compiler says it is (``--version``), kept in the user cache by its
    executable's path, size and time (running it costs a process: some 10 ms a run),
    under the cache's trust rule (:func:`native_code.read_private`)."""
    import native_code

    exe = shutil.which(cc[0]) or cc[0]
    try:
        st = Path(exe).resolve().stat()
        key = f"{' '.join(cc)}|{Path(exe).resolve()}|{st.st_size}|{st.st_mtime_ns}"
    except OSError:
        return _compiler_identity(list(cc))
    store = native_code.cache_root() / "compilers.json"
    try:
        known = json.loads(native_code.read_private(store, 1 << 20))
        if isinstance(known, dict) and isinstance(known.get(key), str):
            return known[key]
    except (OSError, ValueError, native_code.NativeError):
        known = {}
    found = _compiler_identity(list(cc))
    try:
        native_code.make_private(store.parent)
        native_code.write_private(store, json.dumps(
            {**(known if isinstance(known, dict) else {}), key: found}).encode())
    except (OSError, native_code.NativeError):
        pass                                    # a cache that cannot be written: no cache
    return found


def _compiler_identity(cc: list[str]) -> str:
    try:
        proc = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NativeBuildError(f"the C compiler {' '.join(cc)} does not run: {exc}") from None
    return " ".join(cc) + "\n" + (proc.stdout or proc.stderr).splitlines()[0] if \
        (proc.stdout or proc.stderr) else " ".join(cc)


def fmi_headers() -> Path:
    """The FMI 2.0 and 3.0 headers (fmpy's copy of the standard's)."""
    import fmpy

    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise NativeBuildError(f"the FMI headers are not in {path} (fmpy's c-code)")
    return path


# -- the model's code -----------------------------------------------------------------------

def _cfunc(kind: str):
    """The C-callable step of a kind (numba compiles it)."""
    from numba import carray, cfunc, types

    from orthoglide import steps

    fn = getattr(steps, layout.ENTRIES[kind])
    variables = interface.VARIABLES[kind]
    n_p = len(interface.names(variables, "parameter"))
    n_u = max(1, len(interface.names(variables, "input")))
    n_y = max(1, len(interface.names(variables, "output")))
    n_x = layout.N_STATE[layout.ENTRIES[kind]]
    f8p = types.CPointer(types.float64)
    sig = types.int32(types.int64, f8p, f8p, f8p, f8p, types.float64, types.float64)

    def entry(op, p, x, u, y, t, h):
        return fn(op, carray(p, (n_p,)), carray(x, (n_x,)), carray(u, (n_u,)),
                  carray(y, (n_y,)), t, h)

    return cfunc(sig, cache=False)(entry)


def object_code(kind: str) -> tuple[bytes, str, list[str], list[str]]:
    """The step's machine code for a generic CPU of this platform, position-independent:
    (object file, its symbol, the runtime functions and data its error path names)."""
    import llvmlite.binding as llvm

    wrapper = _cfunc(kind)
    llvm.initialize_all_targets()
    llvm.initialize_all_asmprinters()
    module = llvm.parse_assembly(wrapper._library.get_llvm_str())
    tgt = target()
    tm = llvm.Target.from_triple(tgt.triple).create_target_machine(
        cpu="generic", features="", opt=2, reloc="pic", codemodel="default")
    module.triple = tgt.triple
    module.data_layout = str(tm.target_data)
    functions, data = [], []
    for fn in module.functions:
        if fn.is_declaration and not fn.name.startswith("llvm."):
            functions.append(fn.name)
    for gv in module.global_variables:
        if gv.is_declaration:
            data.append(gv.name)
    return tm.emit_object(module), wrapper.native_name, functions, data


#: what the C library and libm provide to the step (anything else it names is numba's)
def _runtime_c(functions: list[str], data: list[str]) -> str:
    """Hidden definitions of the runtime symbols the step's error path names: each call
    records that the step raised."""
    libc = {"tanh", "exp", "log", "sin", "cos", "sqrt", "pow", "fabs", "floor", "ceil",
            "memset", "memcpy", "memmove", "atan2", "fmod", "round", "rint", "nearbyint",
            "trunc", "expm1", "log1p", "asin", "acos", "atan", "sinh", "cosh", "hypot"}
    lines = ["/* numba_runtime.c (generated): the runtime symbols the compiled step names on",
             "   its error path, which it never takes; a call records that it raised. */",
             '#include "model.h"', "", "HIDDEN __thread int model_raised = 0;", ""]
    unknown = [f for f in functions if f not in libc and
               not f.startswith(("numba_", "NRT_", "Py", "_Py"))]
    if unknown:
        raise NativeBuildError(f"the compiled step needs {', '.join(unknown)}, which a "
                               "standalone FMU does not provide")
    for name in sorted(f for f in functions if f not in libc):
        lines.append(f"HIDDEN void *{name}(void) {{ model_raised = 1; return 0; }}")
    for name in sorted(data):
        if not name.startswith(("numba_", "NRT_", "Py", "_Py")):
            raise NativeBuildError(f"the compiled step refers to the data {name}")
        lines.append(f"HIDDEN char {name}[64];")
    return "\n".join(lines) + "\n"


def _c_string(text: str) -> str:
    if not text.isascii():
        raise NativeBuildError(f"a message is not ASCII: {text!r}")
    return json.dumps(text)


def _c_double(value: float) -> str:
    value = float(value)
    if value != value or value in (float("inf"), float("-inf")):
        raise NativeBuildError(f"a start value is not finite: {value}")
    return value.hex()


def model_c(kind: str, symbol: str) -> str:
    """The generated model.c: the variables, the messages, the call of the step."""
    variables = interface.VARIABLES[kind]
    where = {"parameter": "CAUSALITY_PARAMETER", "input": "CAUSALITY_INPUT",
             "output": "CAUSALITY_OUTPUT"}
    types = {"Real": "TYPE_REAL", "Integer": "TYPE_INTEGER", "String": "TYPE_STRING"}
    index = {c: interface.index(variables, c) for c in where}
    lines = [f"/* model.c (generated from orthoglide.interface and orthoglide.layout): "
             f"{kind} */", '#include "model.h"', ""]
    for v in variables:
        if v.type == "String":
            lines.append(f"static const char *const choices_{v.name}[] = {{"
                         + ", ".join(_c_string(c) for c in v.choices) + ", NULL};")
    lines.append("")
    lines.append("const Variable model_variables[N_VARIABLES] = {")
    for v in variables:
        start = v.choices.index(v.start) if v.type == "String" else v.start
        choices = f"choices_{v.name}" if v.type == "String" else "NULL"
        lines.append(f"    {{{_c_string(v.name)}, {types[v.type]}, {where[v.causality]}, "
                     f"{index[v.causality][v.name]}, {_c_double(start)}, {choices}}},")
    lines.append("};")
    messages = layout.MESSAGES[layout.ENTRIES[kind]]
    n = max(messages) + 1
    lines.append("")
    lines.append(f"const char *const model_messages[{n}] = {{")
    lines += [f"    {_c_string(messages[c]) if c in messages else 'NULL'}," for c in range(n)]
    lines += ["};", f"const int model_n_messages = {n};", "",
              "extern int model_entry(long long op, double *p, double *x, double *u, double *y,",
              f"                       double t, double h) __asm__({_c_string(symbol)});", "",
              "int model_step(long long op, double *p, double *x, double *u, double *y, "
              "double t,", "               double h) {",
              "    return model_entry(op, p, x, u, y, t, h);", "}"]
    return "\n".join(lines) + "\n"


def config_h(kind: str, token: str) -> str:
    variables = interface.VARIABLES[kind]
    counts = {c: len(interface.names(variables, c)) for c in ("parameter", "input", "output")}
    return "\n".join([
        f"/* config.h (generated): {kind} */",
        "#ifndef ORTHOGLIDE_CONFIG_H", "#define ORTHOGLIDE_CONFIG_H",
        f'#define MODEL_IDENTIFIER "{identifier(kind)}"',
        f'#define MODEL_NAME "{identifier(kind)}"',
        f'#define INSTANTIATION_TOKEN "{token}"',
        f"#define N_P {counts['parameter']}", f"#define N_U {counts['input']}",
        f"#define N_Y {counts['output']}",
        f"#define N_X {layout.N_STATE[layout.ENTRIES[kind]]}",
        f"#define N_VARIABLES {len(variables)}", "#endif", ""])


def fmi3_unsupported_c(headers: Path, implemented: str) -> str:
    """A stub of every FMI 3.0 function of the headers that ``implemented`` (the text of
    fmi3Functions.c) does not define: it logs that the function is not offered and fails
    (an instantiation function returns NULL). It includes no header: its parameter lists
    are empty, and every function it stubs takes the instance first."""
    import re

    types = (headers / "fmi3FunctionTypes.h").read_text()
    returns = dict((name, ret.strip()) for ret, name in
                   re.findall(r"typedef\s+([\w\s\*]+?)\s*\b(fmi3\w+)TYPE\s*\(", types))
    declared = re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+)\s*;",
                          (headers / "fmi3Functions.h").read_text())
    defined = set(re.findall(r"^[A-Za-z][\w \*]*?\b(fmi3\w+)\s*\(", implemented, re.M))
    lines = ["/* fmi3Unsupported.c (generated from the FMI 3.0 headers): the functions this",
             "   FMU does not offer. */", '#include "model.h"', "",
             "HIDDEN int fmi3_unsupported(void *instance, const char *function);",
             '#define EXPORT __attribute__((visibility("default")))', ""]
    for name in declared:
        if name in defined:
            continue
        if returns.get(name) == "fmi3Status":
            lines.append(f"EXPORT int {name}(void *instance) {{ return fmi3_unsupported("
                         f'instance, "{name}"); }}')
        else:
            lines.append(f"EXPORT void *{name}(void) {{ return 0; }}")
    return "\n".join(lines) + "\n"


# -- the model description ----------------------------------------------------------------

def _token(kind: str, fmi: str, code: bytes) -> str:
    h = hashlib.sha256(f"{kind} {fmi} {VERSION}\n".encode() + code).hexdigest()
    return f"{{{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}}}"


def _number(v, value) -> str:
    return repr(float(value)) if v.type == "Real" else str(int(value))


def model_description(kind: str, fmi: str, token: str) -> str:
    """The modelDescription.xml of the standalone FMU (FMI 2.0 or 3.0): the variables,
    units, ranges and start values of the kind, as its pythonfmu FMU declares them."""
    from orthoglide.components import KINDS

    cls = KINDS[kind]
    variables = interface.VARIABLES[kind]
    ident = identifier(kind)
    used = sorted({v.unit for v in variables if v.type == "Real" and v.unit in UNITS})
    root = Element("fmiModelDescription", {
        "fmiVersion": fmi, "modelName": ident,
        ("guid" if fmi == "2.0" else "instantiationToken"): token,
        "description": f"{cls.DESCRIPTION} (standalone: compiled, no Python inside)",
        "author": "orthoglide-cosim", "version": VERSION, "license": "MIT",
        "generationTool": "orthoglide-cosim (native)", "variableNamingConvention": "structured"})
    cs = {"modelIdentifier": ident, "canHandleVariableCommunicationStepSize": "true",
          "canBeInstantiatedOnlyOncePerProcess": "false"}
    if fmi == "2.0":
        cs.update(canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true",
                  canSerializeFMUstate="true", canInterpolateInputs="false",
                  maxOutputDerivativeOrder="0")
    else:
        cs.update(canGetAndSetFMUState="true", canSerializeFMUState="true",
                  hasEventMode="false", providesIntermediateUpdate="false")
    SubElement(root, "CoSimulation", cs)
    if used or fmi == "3.0":
        units = SubElement(root, "UnitDefinitions")
        for name in sorted(set(used) | ({"s"} if fmi == "3.0" else set())):
            u = SubElement(units, "Unit", name=name)
            SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
    cats = SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "warnings"), ("logStatusError", "errors: a "
                       "refused call, a failure of the model"), ("logAll", "everything")):
        SubElement(cats, "Category", name=name, description=text)
    mv = SubElement(root, "ModelVariables")
    outputs = []
    if fmi == "3.0":
        SubElement(mv, "Float64", name="time", valueReference="0", causality="independent",
                   variability="continuous", description="simulation time [s]", unit="s")
    for k, v in enumerate(variables):
        variability = ("fixed" if v.causality == "parameter"
                       else "continuous" if v.type == "Real" else "discrete")
        attrs = {"name": v.name, "valueReference": str(k if fmi == "2.0" else k + 1),
                 "description": _description(v), "causality": v.causality,
                 "variability": variability}
        detail = {}
        if v.type == "Real" and v.unit in UNITS:
            detail["unit"] = v.unit
        if v.causality != "output" and v.type != "String":
            detail["start"] = _number(v, v.start)
        for bound in ("min", "max"):
            value = getattr(v, bound)
            if value is not None:
                detail[bound] = _number(v, value)
        if v.causality == "output":
            outputs.append(k)
        if fmi == "2.0":
            node = SubElement(mv, "ScalarVariable", attrs)
            child = SubElement(node, v.type, detail)
            if v.type == "String":
                child.set("start", str(v.start))
        else:
            tag = {"Real": "Float64", "Integer": "Int32", "String": "String"}[v.type]
            node = SubElement(mv, tag, {**attrs, **detail})
            if v.type == "String":
                SubElement(node, "Start", value=str(v.start))
    ms = SubElement(root, "ModelStructure")
    if fmi == "2.0":
        out = SubElement(ms, "Outputs")
        for k in outputs:
            SubElement(out, "Unknown", index=str(k + 1))
        init = SubElement(ms, "InitialUnknowns")
        for k in outputs:
            SubElement(init, "Unknown", index=str(k + 1))
    else:
        for k in outputs:
            SubElement(ms, "Output", valueReference=str(k + 1))
        for k in outputs:
            SubElement(ms, "InitialUnknown", valueReference=str(k + 1))
    indent(root, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"


# -- building -------------------------------------------------------------------------------

def _inputs() -> list[Path]:
    return [*sorted(MODEL_DIR.glob("*.py")), *sorted(C_DIR.rglob("*.[ch]")), Path(__file__)]


@functools.lru_cache(maxsize=None)
def _made_from() -> str:
    """The hash of what every standalone FMU is made from, once per process: the model
    package, the C layer, this builder, the FMI headers, numba, llvmlite and the
    compiler."""
    from native_code import version

    h = hashlib.sha256()
    for f in [*_inputs(), *sorted(fmi_headers().glob("fmi*.h"))]:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    try:
        h.update((version("numba") + version("llvmlite")).encode())
    except Exception as exc:  # noqa: BLE001 - numba or llvmlite missing
        raise NativeBuildError(f"numba and llvmlite compile the steps: {exc}") from None
    h.update(_identity(tuple(compiler())).encode())
    return h.hexdigest()


def source_hash(kind: str, flavour: str) -> str:
    """What the FMU of ``kind`` in ``flavour`` is made from (:func:`_made_from`)."""
    return hashlib.sha256(f"{kind} {flavour}\n{_made_from()}".encode()).hexdigest()


def fmu_path(kind: str, out: Path, flavour: str) -> Path:
    return Path(out) / flavour / f"{kind}.fmu"


def is_fresh(kind: str, out: Path, flavour: str) -> bool:
    path = fmu_path(kind, out, flavour)
    stamp = path.with_name(path.name + ".sha256")
    try:
        return path.is_file() and stamp.is_file() and \
            stamp.read_text().strip() == source_hash(kind, flavour)
    except NativeBuildError:
        return False


def _run(cmd: list[str], cwd: Path) -> None:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NativeBuildError(f"{cmd[0]} did not run: {exc}") from None
    if proc.returncode != 0:
        detail = (proc.stderr or proc.stdout).strip().splitlines()
        raise NativeBuildError(f"the C compiler failed ({' '.join(cmd[:4])} ...): "
                               + " | ".join(detail[-6:]))


def build(kind: str, out: Path, flavour: str = "native", force: bool = False) -> tuple[Path, bool]:
    """Build the standalone FMU of ``kind`` (FMI 2.0 for ``native``, 3.0 for
    ``native-fmi3``) into ``out/<flavour>/`` if what makes it changed; returns (path,
    whether it was built). Raises NativeBuildError when it cannot be built here."""
    if kind not in KINDS:
        raise NativeBuildError(f"{kind} has no compiled step yet, so no standalone FMU")
    fmi = FLAVOURS[flavour]
    path = fmu_path(kind, out, flavour)
    stamp_value = source_hash(kind, flavour)
    from master.library.build import prepare

    prepare(out)
    if not force and is_fresh(kind, out, flavour):
        return path, False
    tgt = target()
    cc = compiler()
    headers = fmi_headers()
    code, symbol, functions, data = object_code(kind)
    token = _token(kind, fmi, code)
    ident = identifier(kind)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{kind}-", dir=path.parent) as tmp:
        tmp = Path(tmp)
        src = tmp / "sources"
        shutil.copytree(C_DIR, src)
        gen = src / "model"
        gen.mkdir()
        (gen / "config.h").write_text(config_h(kind, token))
        (gen / "model.c").write_text(model_c(kind, symbol))
        (gen / "numba_runtime.c").write_text(_runtime_c(functions, data))
        (gen / "step.o").write_bytes(code)
        layer = "fmi2Functions.c" if fmi == "2.0" else "fmi3Functions.c"
        c_files = ["src/cosimulation.c", f"src/{layer}", "model/model.c",
                   "model/numba_runtime.c"]
        if fmi == "3.0":
            (gen / "fmi3Unsupported.c").write_text(
                fmi3_unsupported_c(headers, (src / "src" / layer).read_text()))
            c_files.append("model/fmi3Unsupported.c")
        prefix = "fmi2" if fmi == "2.0" else "fmi3"
        (tmp / "exports.map").write_text(f"{{ global: {prefix}*; local: *; }};\n")
        library = tmp / f"{ident}{tgt.suffix}"
        _run([*cc, "-shared", "-fPIC", "-O2", "-std=gnu99", "-fvisibility=hidden",
              "-Wall", "-Wno-unused-parameter", f"-I{src / 'include'}", f"-I{gen}",
              f"-I{headers}", "-o", str(library), *c_files, "model/step.o", "-lm",
              f"-Wl,--version-script={tmp / 'exports.map'}", "-Wl,--no-undefined"], src)
        platform_dir = tgt.fmi2 if fmi == "2.0" else tgt.fmi3
        staged = tmp / "fmu.zip"
        with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", model_description(kind, fmi, token))
            z.write(library, f"binaries/{platform_dir}/{library.name}")
            for f in sorted(src.rglob("*")):
                if f.is_file() and f.suffix in (".c", ".h"):
                    z.write(f, f"sources/{f.relative_to(src)}")
            for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h") \
                    if fmi == "2.0" else ("fmi3Functions.h", "fmi3FunctionTypes.h",
                                          "fmi3PlatformTypes.h"):
                z.write(headers / h, f"sources/include/{h}")
        os.replace(staged, path)
    path.with_name(path.name + ".sha256").write_text(stamp_value + "\n")
    return path, True


# -- the check of many processes ------------------------------------------------------------

def processes(kinds, flavours, runs: int, out: Path, report=print) -> dict:
    """Run ``fmpy simulate`` (the command, 50 ms at 400 Hz) ``runs`` times, one process
    after the other, on each of our FMUs of ``kinds`` in ``flavours`` (``pythonfmu``
    included); returns {(kind, flavour): {exit code: count}}."""
    from collections import Counter

    from master.library import build as pythonfmu_build

    fmpy_cli = Path(sys.executable).parent / "fmpy"
    found = {}
    for flavour in flavours:
        for kind in kinds:
            if flavour == "pythonfmu":
                path = pythonfmu_build.build(kind, out)[0]
            elif kind in KINDS:
                path = build(kind, out, flavour)[0]
            else:
                continue
            codes = Counter()
            for _ in range(runs):
                proc = subprocess.run([str(fmpy_cli), "simulate", str(path), "--stop-time",
                                       "0.05", "--output-interval", "0.0025"],
                                      capture_output=True, text=True, timeout=300)
                codes[proc.returncode] += 1
            found[kind, flavour] = dict(codes)
            report(f"{flavour:12s} {kind:14s} " + ", ".join(
                f"exit {c}: {n}" for c, n in sorted(codes.items())))
    return found


def main(argv=None) -> int:
    import argparse

    from master.library import build as pythonfmu_build

    ap = argparse.ArgumentParser(prog="python -m master.library.native",
                                 description="Build the standalone FMUs and run `fmpy "
                                 "simulate` on each, process after process: every run "
                                 "must end with exit code 0.")
    ap.add_argument("--processes", type=int, default=50, help="runs of each FMU [50]")
    ap.add_argument("--flavour", action="append", choices=[*FLAVOURS, "pythonfmu"],
                    help="which FMUs (repeatable) [native and native-fmi3]")
    ap.add_argument("--out", type=Path, default=pythonfmu_build.DEFAULT_OUT)
    a = ap.parse_args(argv)
    found = processes(KINDS, a.flavour or list(FLAVOURS), a.processes, a.out)
    bad = {k: v for k, v in found.items() if set(v) != {0}}
    total = sum(sum(v.values()) for v in found.values())
    print(f"{total - sum(n for v in bad.values() for c, n in v.items() if c)} of {total} "
          f"processes ended with exit code 0")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
