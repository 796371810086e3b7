"""What an FMU file is and can do: for ``inspect``, the variable tables and load-time checks.

A model description is parsed (by fmpy, into a tree of the whole file) only once it is
known to be of a bounded size: at most :data:`MAX_DESCRIPTION_MB` (the size the archive's
directory gives, which is all zipfile reads of it) and :data:`MAX_VARIABLES` model
variables (counted by a streaming parse that keeps no tree), limits the environment
variables ``ORTHOGLIDE_MAX_MODEL_DESCRIPTION_MB`` and ``ORTHOGLIDE_MAX_FMU_VARIABLES``
raise. fmpy's parse takes about 60 us and 3 KB per variable (10^6 variables: 38 s and
3.1 GB).
"""
from __future__ import annotations

import functools
import math
import os
import platform
import sys
import zipfile
from pathlib import Path

from .messages import listed


#: the defaults: our FMUs' model descriptions hold at most 44 variables in 14 KB
MAX_VARIABLES = 100_000
MAX_DESCRIPTION_MB = 64


@functools.lru_cache(maxsize=64)
def _read(path: str, mtime_ns: int, size: int):
    from fmpy import read_model_description

    return read_model_description(path, validate=False)


def _key(path) -> tuple[str, int, int]:
    """A version of a file: (its resolved path, mtime, size)."""
    st = os.stat(path)
    return str(Path(path).resolve()), st.st_mtime_ns, st.st_size


def model_description(path) -> object:
    """fmpy's model description of an FMU file, read once per version of the file (checking
    a scenario, building its loop and loading its instances all need it); ValueError
    with the reason if it is larger than the limits (nothing is parsed then)."""
    trouble = _too_large(path)
    if trouble:
        raise ValueError(trouble)
    return _read(*_key(path))


class _VariableCount:
    """The number of model variables (the children of ModelVariables) in a model
    description, counted by expat as it streams the file (no tree is kept); a file that
    declares entities is refused (they could expand without end)."""

    def __init__(self):
        self.depth, self.inside, self.n = 0, 0, 0

    def start(self, name: str, attrs) -> None:
        self.depth += 1
        if not self.inside:
            if name == "ModelVariables":
                self.inside = self.depth
        elif self.depth == self.inside + 1:
            self.n += 1

    def end(self, name: str) -> None:
        if self.depth == self.inside:
            self.inside = 0
        self.depth -= 1

    @staticmethod
    def entity(name, *_) -> None:
        raise ValueError(f"it declares the XML entity {name!r}")

    def of(self, stream) -> int:
        import pyexpat

        parser = pyexpat.ParserCreate()
        parser.StartElementHandler, parser.EndElementHandler = self.start, self.end
        parser.EntityDeclHandler = self.entity
        try:
            parser.ParseFile(stream)
        except pyexpat.ExpatError as exc:
            raise ValueError(f"malformed XML ({exc})") from None
        return self.n


def _too_large(path) -> str | None:
    """None if the FMU's model description is within the limits (the module docstring),
    else a sentence with its size or its count, the limit and how to raise it."""
    from .archive import env_limit

    return _measured(*_key(path),
                     env_limit("ORTHOGLIDE_MAX_MODEL_DESCRIPTION_MB", MAX_DESCRIPTION_MB),
                     env_limit("ORTHOGLIDE_MAX_FMU_VARIABLES", MAX_VARIABLES))


@functools.lru_cache(maxsize=64)
def _measured(path: str, mtime_ns: int, size: int, max_mb: int, max_vars: int) -> str | None:
    """_too_large for one version of a file under these limits."""
    with zipfile.ZipFile(path) as z:
        nbytes = z.getinfo("modelDescription.xml").file_size
        if nbytes > max_mb * 1048576:
            return (f"its modelDescription.xml is {nbytes / 1048576:,.1f} MB, more than the "
                    f"{max_mb:,} MB this master parses (ORTHOGLIDE_MAX_MODEL_DESCRIPTION_MB "
                    "raises the limit)")
        with z.open("modelDescription.xml") as stream:     # reads at most nbytes
            try:
                n = _VariableCount().of(stream)
            except ValueError as exc:
                return f"its modelDescription.xml cannot be read: {exc}"
    if n > max_vars:
        return (f"its modelDescription.xml declares {n:,} model variables, more than the "
                f"{max_vars:,} this master reads (ORTHOGLIDE_MAX_FMU_VARIABLES raises the "
                "limit)")
    return None


def platform_dir() -> str:
    """The FMI 2.0 binaries folder for this machine (linux64, win64, darwin64)."""
    bits = "64" if sys.maxsize > 2 ** 32 else "32"
    system = {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}.get(platform.system(),
                                                                            "linux")
    return system + bits


def _version(z: zipfile.ZipFile) -> str | None:
    """The fmiVersion attribute of an FMU's model description, read without parsing it
    (an FMI 1.0 description is not one fmpy's FMI 2.0/3.0 reader can report on)."""
    import re

    with z.open("modelDescription.xml") as f:
        head = f.read(4096).decode("utf-8", "replace")
    m = re.search(r"""fmiVersion\s*=\s*["']([^"']*)["']""", head)
    return m.group(1) if m else None


def problem(path: Path) -> str | None:
    """None if our master can run this file, else a sentence saying why not (also when
    an environment variable that sets a limit is wrong)."""
    from .errors import InputError

    try:
        return _problem(path)
    except InputError as exc:
        return str(exc)


def _problem(path: Path) -> str | None:
    from .archive import problem as archive_problem

    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            unsafe = archive_problem(z)
            version = _version(z) if "modelDescription.xml" in names and not unsafe \
                else None
    except (zipfile.BadZipFile, OSError) as exc:
        return f"not an FMU (not a zip archive: {exc})"
    if unsafe:
        return f"refused before unpacking: {unsafe}"
    if "modelDescription.xml" not in names:
        return "not an FMU (no modelDescription.xml in the archive)"
    if version is not None and version not in ("2.0", "3.0"):
        return f"FMI {version} is not supported (this master runs FMI 2.0 and 3.0)"
    trouble = _too_large(path)
    if trouble:
        return trouble
    try:
        md = model_description(path)
    except Exception as exc:
        return f"its modelDescription.xml cannot be read: {str(exc).splitlines()[0]}"
    if md.fmiVersion not in ("2.0", "3.0"):
        return f"FMI {md.fmiVersion} is not supported (this master runs FMI 2.0 and 3.0)"
    if md.coSimulation is None:
        if getattr(md, "scheduledExecution", None) is not None:
            return ("it offers Scheduled Execution" + (" and Model Exchange" if
                    md.modelExchange is not None else "") + " only, no co-simulation "
                    "interface: this master runs co-simulation FMUs and does not implement "
                    "Scheduled Execution")
        return "it has no co-simulation interface (model exchange only)"
    ident = md.coSimulation.modelIdentifier
    lib = {"linux": ".so", "win": ".dll", "darwin": ".dylib"}[platform_dir()[:-2]]
    if md.fmiVersion == "3.0":
        from fmpy import platform_tuple
        want = f"binaries/{platform_tuple}/{ident}{lib}"
    else:
        want = f"binaries/{platform_dir()}/{ident}{lib}"
    if want not in names:
        folder = want.rsplit("/", 1)[0]
        here = sorted(n.rsplit("/", 1)[1] for n in names
                      if n.startswith(folder + "/") and n.endswith(lib))
        if here:
            return (f"its binary for this platform must be {want} (named after the "
                    f"modelIdentifier {ident!r}), but {folder}/ holds {', '.join(here)}")
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/")
                       and n.count("/") >= 2})
        return (f"it has no binary for this platform ({want} missing; it has "
                f"{', '.join(have) or 'no binaries'})")
    if md.fmiVersion == "3.0":
        return _fmi3_problem(md)
    return None


#: the FMI 3.0 variable types this master exchanges (fmpy has a getter and a setter for
#: each; an Enumeration goes through Int64)
FMI3_TYPES = ("Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
              "Int64", "UInt64", "Boolean", "String")


def _fmi3_problem(md) -> str | None:
    """What of FMI 3.0 this master does not do, found in the model description: clocks
    (and so event mode, which only clocked FMUs need here), types it does not exchange,
    arrays whose size it cannot know before loading. A master that loaded such an FMU
    could only crash or give wrong values. Binary variables are not refused here: the
    scenario's checks refuse one that is connected, recorded or set (unused, it keeps its
    start value, as it does in fmpy)."""
    clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
    clocked = [v.name for v in md.modelVariables if v.type != "Clock"
               and getattr(v, "clocks", None)]
    if clocks or clocked:
        found = " and ".join(f"{what} ({listed(names)})" for what, names in
                             (("clocks", clocks), ("clocked variables", clocked)) if names)
        return (f"it has {found}: this master does not implement FMI 3.0 clocks (no event "
                "mode, no clock ticks), so their variables would never be updated")
    odd = [f"{v.name} ({v.type})" for v in md.modelVariables
           if v.type not in (*FMI3_TYPES, "Enumeration", "Binary")
           and v.causality in ("input", "output", "parameter")]
    if odd:
        return f"it has variables of types this master does not exchange: {listed(odd)}"
    return _array_problem(md)


def _array_problem(md) -> str | None:
    """None if every array's size is known from the model description (a Dimension's start,
    or the start of the structural parameter or constant it names, which this master never
    changes) and its elements, each a variable of the scenario's checks, are at most
    ORTHOGLIDE_MAX_FMU_VARIABLES, else why not."""
    from .archive import env_limit

    by_vr = {v.valueReference: v for v in md.modelVariables}
    names = {v.name for v in md.modelVariables}
    total = 0
    for v in md.modelVariables:
        for d in getattr(v, "dimensions", None) or ():
            if d.start is None:
                ref = by_vr.get(d.valueReference)
                if ref is None or not (ref.causality == "structuralParameter"
                                       or ref.variability == "constant"):
                    return (f"the size of its array variable {v.name} is the value reference "
                            f"{d.valueReference}, which is not a structural parameter or a "
                            "constant: this master cannot know the array's size")
        shape = array_shape(v)
        if not shape:
            continue
        if any(n < 0 for n in shape):
            return f"its array variable {v.name} has a negative size {list(shape)}"
        count = math.prod(shape)
        total += count
        if v.type == "Binary":
            continue                         # never exchanged: refused where it would be
        clash = [e for e in element_names(v.name, shape) if e in names]
        if clash:
            return (f"its array variable {v.name} has an element named like the variable "
                    f"{clash[0]}: the master names array elements {v.name}[i,j]")
    limit = env_limit("ORTHOGLIDE_MAX_FMU_VARIABLES", MAX_VARIABLES)
    if total > limit:
        return (f"its arrays hold {total:,} elements, more than the {limit:,} variables this "
                "master reads (ORTHOGLIDE_MAX_FMU_VARIABLES raises the limit)")
    return None


def array_shape(v) -> tuple[int, ...]:
    """An FMI 3.0 variable's array shape as the model description fixes it (fmpy's ``shape``:
    each Dimension's start, or the start of the variable it names); () for a scalar."""
    return tuple(int(n) for n in (getattr(v, "shape", None) or ()))


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The names this master gives an array variable's elements, in the row-major order the
    FMI 3.0 standard serialises arrays in: ``A[1,1]``, ``A[1,2]``, ... (1-based, as the
    standard's structured naming convention indexes arrays), for an array ``name`` of
    ``shape``."""
    import itertools

    return [f"{name}[{','.join(str(i + 1) for i in idx)}]"
            for idx in itertools.product(*(range(n) for n in shape))]


def array_start(v) -> list | None:
    """An array variable's start values, one per element in row-major order, of its Python
    type (float, int, bool, str); None where it declares none or not one per element (one
    value is given to every element)."""
    raw = getattr(v, "start", None)
    n = math.prod(array_shape(v))
    if raw is None:
        return None
    items = raw.split() if isinstance(raw, str) and v.type != "String" else (
        list(raw) if isinstance(raw, (list, tuple)) else [raw])
    if len(items) == 1 and n != 1:
        items = items * n
    if len(items) != n:
        return None
    if v.type == "Boolean":
        return [x in ("true", "1", True) for x in items]
    if v.type.startswith("Float"):
        return [float(x) for x in items]
    if v.type == "String":
        return [str(x) for x in items]
    return [int(x) for x in items]


def describe(path: Path) -> dict:
    """The FMU's identity, capabilities, default experiment and variables (for ``inspect``
    and the tables), and whether this master can run it: ``runs_here``, and ``why_not``
    (:func:`problem`'s sentence, None where it can)."""
    md = model_description(path)
    why_not = problem(Path(path))
    cs = md.coSimulation
    caps = {}
    if cs is not None:
        for name in ("modelIdentifier", "canHandleVariableCommunicationStepSize",
                     "canInterpolateInputs", "maxOutputDerivativeOrder",
                     "canBeInstantiatedOnlyOncePerProcess", "canGetAndSetFMUstate",
                     "canSerializeFMUstate", "needsExecutionTool"):
            if hasattr(cs, name):
                caps[name] = getattr(cs, name)
    de = md.defaultExperiment
    return {
        "file": str(path),
        "fmi_version": md.fmiVersion,
        "model_name": md.modelName,
        "description": md.description,
        "generation_tool": md.generationTool,
        "guid": getattr(md, "guid", None) or getattr(md, "instantiationToken", None),
        "co_simulation": caps if cs is not None else None,
        "model_exchange": md.modelExchange is not None,
        "runs_here": why_not is None,
        "why_not": why_not,
        "default_experiment": ({k: _number(v) for k, v in (
            ("start", de.startTime), ("stop", de.stopTime), ("step", de.stepSize),
            ("tolerance", de.tolerance))} if de else None),
        "variables": [{"name": v.name, "causality": v.causality, "variability": v.variability,
                       "type": v.type, "shape": list(array_shape(v)) or None,
                       "unit": v.unit or (v.declaredType.unit if v.declaredType
                                                         is not None else None) or "",
                       "start": v.start,
                       "range": _range(v),
                       "description": v.description or ""} for v in md.modelVariables],
    }


def _number(text):
    """A default experiment's attribute as a number (None if absent; as written if it is
    not a number, for the reader to see)."""
    if text is None:
        return None
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def _range(v) -> str:
    """A variable's declared [min, max] as text ('' if it declares neither)."""
    lo, hi = getattr(v, "min", None), getattr(v, "max", None)
    if lo is None and hi is None:
        return ""
    return f"[{'' if lo is None else lo}, {'' if hi is None else hi}]"


def variables_md(info: dict, title: str | None = None) -> str:
    """A markdown table of one FMU's variables."""
    lines = [f"### {title or info['model_name']}", "",
             (info["description"] or "").strip(), "",
             "| name | causality | variability | type | unit | start | range | description |",
             "|---|---|---|---|---|---|---|---|"]
    for v in info["variables"]:
        start = "" if v["start"] is None else str(v["start"])
        lines.append(f"| `{v['name']}` | {v['causality']} | {v['variability']} | {v['type']} | "
                     f"{v['unit']} | {start} | {v['range']} | "
                     f"{v['description'].replace('|', '/')} |")
    return "\n".join(lines) + "\n"
