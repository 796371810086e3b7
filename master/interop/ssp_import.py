"""Read an SSP package made elsewhere into a scenario our master runs (``import``).

Read whole: every element of ``SystemStructure.ssd`` (and of the ``.ssv`` files it binds)
is either honoured or refused with an error naming it; none is dropped. Honoured:

- ``ssc:Enumeration`` connectors and ``ssv:Enumeration`` values (an item's name), by the
  item mapping of the FMU variable's declared type, after checking that the Enumeration the
  SSD or .ssv defines under that name has the same items and numbers;
- ``ssd:Component`` whose source is an FMU (in the package or a path relative to it), in
  document order (the stepping order), with its ``ssd:Connectors`` (type and unit) and the
  Open Simulation Platform ``StepSizeHint`` annotation (the component's rate);
- ``ssd:ParameterBinding`` with inline ``ssv:ParameterSet`` values or an ``.ssv`` file,
  applied in order (a later binding overrides an earlier one); an entry naming an input
  connector becomes that input's value; a Real value with a ``unit`` is converted to the
  connector's unit (a unit on a value of another type is refused, and so is a value of
  another type than its variable's, but an Integer for a Real: none is converted);
- ``ssd:Connection`` with ``ssc:LinearTransformation``, ``ssc:IntegerMappingTransformation``
  or ``ssc:BooleanMappingTransformation``, and the conversion between the units of its two
  connectors (``ssd:Units``: factor and offset to the SI base unit) unless
  ``suppressUnitConversion``;
- ``ssd:DefaultExperiment`` (the start and the stop time) and its OSP
  ``FixedStepAlgorithm`` annotation (the base step);
- our own study annotation (type :data:`STUDY`, which :mod:`master.interop.ssp` writes
  under ``ssd:DefaultExperiment``): the scenario's name, base rate, controller and
  stepping algorithm, and its accuracy metrics (the reference and actual signals and the
  window), so that a package we exported reports the figures of the scenario's run;
  checked whole (anything wrong in it is refused, naming it). A package without it (made
  elsewhere) is measured over the whole run, and :func:`notes` says so;
- geometry and graphical elements (layout only), and annotations of other types (the
  standard lets a tool ignore those).

Refused with the element named: nested systems, signal dictionaries, system connectors and
system-level parameter bindings, ``ssd:ParameterMapping``, binding prefixes, component
sources that are not FMU files (``proxyfmu://`` remote FMUs among them), model exchange
implementations, binary values and arrays, a transformation on a connection that
also converts units, a start time other than 0. The system runs in Jacobi stepping, the
semantics of the tools that write SSP, unless told otherwise.
"""
from __future__ import annotations

import copy
import math
import tempfile
import xml.etree.ElementTree as ET
import zipfile

import defusedxml.ElementTree as SafeET
from dataclasses import dataclass
from pathlib import Path

from master.cosim.errors import ScenarioError

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
_OSP = "com.opensimulationplatform"
#: the type of our own annotation (SSP 1.0: a reverse domain name of the annotation's
#: owner; other tools ignore an annotation whose type they do not know) and the namespace
#: of its element
STUDY = "org.orthoglide-cosim.study"
STUDY_NS = "urn:orthoglide-cosim:study"
NS["oc"] = STUDY_NS
_PREFIX = {v: k for k, v in NS.items()}
STUDY_VERSION = "1"
#: characters a signal's name may not hold in the annotation (they are the scenario's
#: brace expansion)
_EXPANSION = set("{},")
#: elements that only place things on a drawing
_LAYOUT = {"ssd:ElementGeometry", "ssd:ConnectorGeometry", "ssd:ConnectionGeometry",
           "ssd:SystemGeometry", "ssd:GraphicalElements"}
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _tag(e) -> str:
    uri, _, local = e.tag[1:].partition("}") if e.tag.startswith("{") else ("", "", e.tag)
    return f"{_PREFIX.get(uri, uri)}:{local}" if uri else local


class _Reader:
    """Reads one file of a package, unpacked in ``base``: every refusal names the package
    and the file (``where``); the readers of a package's files share its units."""

    def __init__(self, package: str, name: str, base: Path):
        self.package = package
        self.where = f"{package}: {name}"
        self.base = base
        self.units: dict[str, tuple[tuple, float, float]] = {}
        #: the file's Enumerations: name -> ((item name, value), ...)
        self.enums: dict[str, tuple[tuple[str, int], ...]] = {}

    def member(self, name: str) -> "_Reader":
        """A reader of the package's file ``name`` (an .ssv it binds), sharing the units."""
        other = copy.copy(self)
        other.where = f"{self.package}: {name}"
        other.enums = dict(self.enums)      # its own ssv:Enumerations add to the SSD's
        return other

    def inside(self, src: str, at: str) -> Path:
        """The file ``src`` names, which must lie in the package: an SSP never makes the
        master read a file elsewhere on the machine."""
        path = (self.base / src).resolve()
        if not path.is_relative_to(self.base.resolve()):
            self.refuse(at, f"{src!r} lies outside the package (only files in it are read)")
        return path

    def number(self, text, at: str, attr: str, positive: bool = False,
               default: str | None = None) -> float:
        """An attribute's value as a finite float (positive if asked), or refused."""
        raw = default if text is None else text
        try:
            value = float(raw)
        except (TypeError, ValueError):
            self.refuse(at, f"{attr}={raw!r}: expected a number")
        if not math.isfinite(value) or (positive and not value > 0):
            self.refuse(at, f"{attr}={raw!r}: expected a {'positive' if positive else 'finite'}"
                            " number")
        return value

    def exponent(self, b, at: str, name: str) -> int:
        """The exponent of the SI base unit ``name`` in an ssc:BaseUnit (0 if not given):
        an integer, as the standard's xs:int says, or refused."""
        raw = b.get(name, "0")
        try:
            return int(raw)
        except ValueError:
            self.refuse(at, f"ssc:BaseUnit {name}={raw!r}: expected an integer exponent")

    def map_entry(self, m, at: str, boolean: bool) -> tuple:
        """(source, target) of an ssc:MapEntry: integers, or booleans if ``boolean``;
        both must be given."""
        out = []
        for attr in ("source", "target"):
            raw = m.get(attr)
            if raw is None:
                self.refuse(at, f"ssc:MapEntry has no {attr}")
            try:
                out.append({"true": True, "false": False}[raw.strip().lower()] if boolean
                           else int(raw))
            except (ValueError, KeyError):
                self.refuse(at, f"ssc:MapEntry {attr}={raw!r}: expected "
                                f"{'true or false' if boolean else 'an integer'}")
        return tuple(out)

    def refuse(self, at: str, what: str):
        raise ScenarioError(f"{self.where}: {at}: {what}")

    def children(self, e, at: str, allowed: set[str]) -> list:
        """e's children, after refusing any that is neither allowed nor layout/annotation."""
        out = []
        for c in e:
            t = _tag(c)
            if t in allowed:
                out.append(c)
            elif t in _LAYOUT or t == "ssd:Annotations" or t == "ssd:MetaData":
                continue
            else:
                self.refuse(at, f"element {t} is not supported by this master (it would be "
                                "dropped, so the package is refused)")
        return out

    # -- units --------------------------------------------------------------------------
    def read_units(self, e, at: str) -> None:
        for u in e:
            if _tag(u) != "ssc:Unit":
                self.refuse(at, f"element {_tag(u)} in a unit list")
            b = u.find("ssc:BaseUnit", NS)
            where_u = f"unit {u.get('name')!r}"
            exps = tuple(self.exponent(b, where_u, k) for k in _BASE) if b is not None \
                else (0,) * 8
            factor = self.number(b.get("factor"), where_u, "factor", True, "1") \
                if b is not None else 1.0
            offset = self.number(b.get("offset"), where_u, "offset", False, "0") \
                if b is not None else 0.0
            self.units[u.get("name")] = (exps, factor, offset)

    def conversion(self, src: str, dst: str, at: str) -> tuple[float, float]:
        """(factor, offset) taking a value in unit src to unit dst."""
        for u in (src, dst):
            if u not in self.units:
                self.refuse(at, f"unit {u!r} is not defined in ssd:Units, so the conversion "
                                f"from {src!r} to {dst!r} is unknown")
        (e1, f1, o1), (e2, f2, o2) = self.units[src], self.units[dst]
        if e1 != e2:
            self.refuse(at, f"units {src!r} and {dst!r} are not of the same quantity")
        return f1 / f2, (o1 - o2) / f2

    # -- enumerations -------------------------------------------------------------------
    def read_enums(self, e, at: str) -> None:
        """An ssd:Enumerations or ssv:Enumerations element: each ssc:Enumeration's items
        (a name and an integer value each), refused where one is missing or not a number."""
        for en in self.children(e, at, {"ssc:Enumeration"}):
            name = en.get("name")
            eat = f"{at}: ssc:Enumeration {name!r}"
            if not name:
                self.refuse(at, "an ssc:Enumeration has no name")
            items = []
            for it in self.children(en, eat, {"ssc:Item"}):
                try:
                    items.append((it.get("name"), int(it.get("value"))))
                except (TypeError, ValueError):
                    self.refuse(eat, f"ssc:Item name={it.get('name')!r} value="
                                     f"{it.get('value')!r}: expected a name and an integer")
                if not it.get("name"):
                    self.refuse(eat, "an ssc:Item has no name")
            if not items:
                self.refuse(eat, "it has no ssc:Item")
            self.enums[name] = tuple(items)

    def enum_agrees(self, name: str, fmu_enum, at: str, what: str) -> None:
        """Refuses the Enumeration ``name`` (of this file) unless it is defined and its items
        are those of the FMU variable's type ``fmu_enum`` ((type, items), None: the variable
        is no Enumeration): the FMU's numbers are what is exchanged, so an SSP type with
        other numbers for the same names would be read otherwise than it was written."""
        if name not in self.enums:
            self.refuse(at, f"{what} names the Enumeration {name!r}, which no Enumerations "
                            "element of the file defines")
        if fmu_enum is None:
            self.refuse(at, f"{what} is an Enumeration {name!r}, but the FMU's variable is "
                            "not an Enumeration")
        if dict(self.enums[name]) != dict(fmu_enum[1]):
            shown = lambda items: ", ".join(f"{n} = {v}" for n, v in items)
            self.refuse(at, f"{what}: the Enumeration {name!r} has {shown(self.enums[name])}, "
                            f"the FMU's type {fmu_enum[0]!r} {shown(fmu_enum[1])}")

    # -- parameter values -----------------------------------------------------------------
    def parameter_set(self, root, at: str) -> list[tuple[str, str, object, str | None]]:
        """(name, type, value, unit) of every entry of an ssv:ParameterSet."""
        if _tag(root) != "ssv:ParameterSet":
            self.refuse(at, f"expected an ssv:ParameterSet, found {_tag(root)}")
        out = []
        for part in self.children(root, at, {"ssv:Parameters", "ssv:Units",
                                             "ssv:Enumerations"}):
            if _tag(part) == "ssv:Units":
                self.read_units(part, at)
                continue
            if _tag(part) == "ssv:Enumerations":
                self.read_enums(part, at)
                continue
            for p in self.children(part, at, {"ssv:Parameter"}):
                name = p.get("name")
                pat = f"{at}: parameter {name!r}"
                values = self.children(p, pat, {"ssv:Real", "ssv:Integer", "ssv:Boolean",
                                                "ssv:String", "ssv:Enumeration",
                                                "ssv:Binary"})
                if len(values) != 1:
                    self.refuse(pat, "expected exactly one value element")
                kind = _tag(values[0]).split(":")[1]
                raw = values[0].get("value")
                if kind == "Binary":
                    self.refuse(pat, f"ssv:{kind} values are not supported by this master")
                if kind == "Enumeration" and (values[0].get("name") is not None
                                              or list(values[0])):
                    if list(values[0]):
                        self.refuse(pat, "ssv:Enumeration Value elements (arrays) are not "
                                         "supported by this master")
                    ename = values[0].get("name")
                    if ename not in self.enums:
                        self.refuse(pat, f"ssv:Enumeration name={ename!r}: no Enumerations "
                                         "element of the file defines it")
                if raw is None:
                    self.refuse(pat, "the value element has no value attribute")
                unit = values[0].get("unit")
                if unit is not None and kind != "Real":
                    self.refuse(pat, f"ssv:{kind} unit={unit!r}: only an ssv:Real value has "
                                     "a unit")
                try:
                    value = {"Real": float, "Integer": int, "String": str,
                             # the item's name and its type's (mapped by the FMU's type)
                             "Enumeration": lambda v: (v, values[0].get("name")),
                             "Boolean": lambda v: {"true": True, "false": False, "1": True,
                                                   "0": False}[v.strip().lower()]}[kind](raw)
                except (ValueError, KeyError):
                    self.refuse(pat, f"{raw!r} is not a {kind} value")
                out.append((name, kind, value, unit, self))
        return out

    def binding(self, b, at: str) -> list:
        """(name, type, value, unit, the reader of the file that gave it) of every value
        the ssd:ParameterBinding ``b`` binds, in order."""
        for attr in ("prefix",):
            if b.get(attr):
                self.refuse(at, f"ssd:ParameterBinding {attr}={b.get(attr)!r} is not "
                                "supported by this master")
        kind = b.get("type", "application/x-ssp-parameter-set")
        if kind != "application/x-ssp-parameter-set":
            self.refuse(at, f"ssd:ParameterBinding type {kind!r} is not supported (only "
                            "SSP parameter sets)")
        if b.get("sourceBase", "SSD") != "SSD":
            self.refuse(at, f"ssd:ParameterBinding sourceBase={b.get('sourceBase')!r} is not "
                            "supported by this master")
        parts = self.children(b, at, {"ssd:ParameterValues", "ssd:ParameterMapping"})
        if any(_tag(p) == "ssd:ParameterMapping" for p in parts):
            self.refuse(at, "ssd:ParameterMapping is not supported by this master")
        src = b.get("source")
        if src:
            path = self.inside(src, at)
            if not path.is_file():
                self.refuse(at, f"parameter binding source {src!r}: no such file")
            try:
                root = SafeET.parse(path).getroot()
            except (ET.ParseError, ValueError) as exc:
                self.refuse(at, f"{src}: malformed XML ({exc})")
            return self.member(src).parameter_set(root, at)
        values = [p for p in parts if _tag(p) == "ssd:ParameterValues"]
        out = []
        for v in values:
            for ps in v:
                out += self.parameter_set(ps, at)
        return out


def enumerations(fmu) -> dict[str, tuple[str, tuple[tuple[str, int], ...]]]:
    """{variable: (its declared type's name, its items (name, value) in order)} of every
    Enumeration variable of the FMU file ``fmu`` (None: a library component, none). Our
    scenario's variables carry an Enumeration as an Integer (the FMI calls are the same);
    SSP writes and reads it by its type and item names, so both sides read the FMU."""
    if fmu is None:
        return {}
    from master.cosim.fmu_info import model_description

    return {v.name: (v.declaredType.name,
                     tuple((i.name, int(i.value)) for i in v.declaredType.items))
            for v in model_description(fmu).modelVariables
            if v.type == "Enumeration" and v.declaredType is not None}


def _enum_value(r: _Reader, at: str, value: tuple, fmu_enum) -> tuple[int, str]:
    """(the number, "Integer") of an ssv:Enumeration value (item name, its type's name or
    None), by the item mapping of the FMU variable's type, as the standard has it; refused
    if the variable is no Enumeration, the item is not among its type's, or the type the
    value names gives the item another number."""
    item, ename = value
    if fmu_enum is None:
        r.refuse(at, f"an ssv:Enumeration value ({item!r}) for a variable that is not an "
                     "Enumeration of the FMU")
    if ename is not None:
        r.enum_agrees(ename, fmu_enum, at, "its ssv:Enumeration")
    items = dict(fmu_enum[1])
    if item not in items:
        r.refuse(at, f"ssv:Enumeration value={item!r} is no item of the FMU's type "
                     f"{fmu_enum[0]!r} (expected one of {', '.join(items)})")
    return items[item], "Integer"


def _article(word: str) -> str:
    return "an" if word[:1] in "AEIOU" else "a"


def _osp(e, name: str):
    """The OSP annotation element ``name`` under e's ssd:Annotations, or None."""
    for a in e.iterfind("ssd:Annotations/ssc:Annotation", NS):
        if a.get("type") == _OSP:
            found = a.find(f".//osp:{name}", NS)
            if found is not None:
                return found
    return None


@dataclass(frozen=True)
class Study:
    """What our study annotation said (see :data:`STUDY`)."""

    scenario: str
    algorithm: str                      # the scenario's own stepping algorithm
    rate_hz: float
    controller: str | None
    #: the metrics window (s) the import measures over; None: the scenario had no metrics
    window: tuple[float, float] | None
    #: the annotation's window where --stop-time cut it (else None)
    cut_from: tuple[float, float] | None = None


def _study(r: _Reader, root, comps: dict, variables: dict, package_stop: float | None,
           stop_time: float) -> tuple[Study, list[list[str]]] | None:
    """Our study annotation, checked whole, and its (reference, actual) signal pairs; None
    if the package has none."""
    parents = {c: p for p in root.iter() for c in p}
    found = [a for a in root.iter(f"{{{NS['ssc']}}}Annotation") if a.get("type") == STUDY]
    if not found:
        return None
    at = f"ssc:Annotation type={STUDY!r}"
    if len(found) > 1:
        r.refuse(at, f"{len(found)} of them; expected one, under ssd:DefaultExperiment")
    ann = found[0]
    block = parents.get(ann)
    if block is None or _tag(block) != "ssd:Annotations" \
            or _tag(parents.get(block, block)) != "ssd:DefaultExperiment" \
            or parents.get(parents[block]) is not root:
        r.refuse(at, "expected under ssd:DefaultExperiment's ssd:Annotations")
    body = list(ann)
    if len(body) != 1 or _tag(body[0]) != "oc:Study":
        r.refuse(at, f"expected one element Study in namespace {STUDY_NS!r}, found "
                     + (", ".join(_tag(e) for e in body) or "none"))
    study = body[0]
    _attributes(r, study, at, "oc:Study", {"version", "scenario", "rateHz", "algorithm"},
                {"controller"})
    if study.get("version") != STUDY_VERSION:
        r.refuse(at, f"oc:Study version={study.get('version')!r}: expected "
                     f"{STUDY_VERSION!r} (a later version of this master wrote it?)")
    name = study.get("scenario").strip()
    if not name:
        r.refuse(at, "oc:Study scenario='': expected the scenario's name")
    rate = r.number(study.get("rateHz"), at, "oc:Study rateHz", positive=True)
    from master.cosim.scenario import ALGORITHMS

    algorithm = study.get("algorithm")
    if algorithm not in ALGORITHMS:
        r.refuse(at, f"oc:Study algorithm={algorithm!r}: expected "
                     + " or ".join(map(repr, ALGORITHMS)))
    controller = study.get("controller")
    if controller is not None and controller not in comps:
        r.refuse(at, f"oc:Study controller={controller!r}: expected one of the system's "
                     f"components ({', '.join(comps)})")
    parts = list(study)
    if any(_tag(p) != "oc:Metrics" for p in parts) or len(parts) > 1:
        r.refuse(at, "oc:Study: expected at most one element oc:Metrics in it, found "
                     + ", ".join(_tag(p) for p in parts))
    if not parts:                        # the scenario had no accuracy metrics
        return Study(name, algorithm, rate, controller, None), []
    m = parts[0]
    _attributes(r, m, at, "oc:Metrics", {"start", "stop"})
    lo = r.number(m.get("start"), at, "oc:Metrics start")
    hi = r.number(m.get("stop"), at, "oc:Metrics stop")
    end = package_stop if package_stop is not None else stop_time
    if not 0.0 <= lo < hi <= end + 1e-12:
        r.refuse(at, f"oc:Metrics start={m.get('start')!r} stop={m.get('stop')!r}: expected "
                     f"0 <= start < stop <= the stop time ({end:g} s)")
    pairs = []
    for p in m:
        if _tag(p) != "oc:Signal":
            r.refuse(at, f"oc:Metrics: expected oc:Signal elements in it, found {_tag(p)}")
        _attributes(r, p, at, "oc:Signal", {"reference", "actual"})
        pair = []
        for role in ("reference", "actual"):
            text = p.get(role)
            comp, _, var = text.partition(".")
            what = f"oc:Signal {role}={text!r}"
            if comp not in comps or not var:
                r.refuse(at, f"{what}: expected component.output of one of the system's "
                             f"components ({', '.join(comps)})")
            if _EXPANSION & set(text):
                r.refuse(at, f"{what}: a name with ',', '{{' or '}}' cannot be measured by "
                             "this master")
            v = variables.get(comp, {}).get(var)
            if variables.get(comp) and (v is None or v.causality != "output"):
                r.refuse(at, f"{what}: {comp} has no output {var!r}")
            pair.append(text)
        pairs.append(pair)
    if not pairs:
        r.refuse(at, "oc:Metrics: expected at least one oc:Signal in it")
    cut = None
    if stop_time < hi - 1e-12:
        if lo >= stop_time:
            r.refuse(at, f"the metrics window starts at {lo:g} s, not before --stop-time "
                         f"{stop_time:g} s: give a later --stop-time")
        cut, hi = (lo, hi), stop_time
    return Study(name, algorithm, rate, controller, (lo, hi), cut), pairs


def _attributes(r: _Reader, e, at: str, what: str, required: set, optional: set = set()):
    """Refuses an element of our annotation without a required attribute or with another."""
    for a in sorted(required):
        if e.get(a) is None:
            r.refuse(at, f"{what} has no {a} attribute")
    extra = sorted(set(e.attrib) - required - optional)
    if extra:
        r.refuse(at, f"{what} attribute {extra[0]!r}: expected only "
                     + ", ".join(sorted(required | optional)))


def _expansion(names: list[str]) -> str:
    """One scenario reference string for the signals ``names`` (``{a.x,b.y}``)."""
    return names[0] if len(names) == 1 else "{" + ",".join(names) + "}"


def read(ssp: Path, workdir: Path | None = None, step: float | None = None,
         stop_time: float | None = None, algorithm: str = "jacobi") -> tuple[dict, Path]:
    """The scenario dict of an SSP package (unpacked into ``workdir``) and the folder its
    files are in (the package's folder, or ``workdir``); see :func:`read_package`."""
    raw, base, _ = read_package(ssp, workdir, step, stop_time, algorithm)
    return raw, base


def read_package(ssp: Path, workdir: Path | None = None, step: float | None = None,
                 stop_time: float | None = None,
                 algorithm: str = "jacobi") -> tuple[dict, Path, Study | None]:
    """The scenario dict of an SSP package (unpacked into ``workdir``), the folder its
    files are in (the package's folder, or ``workdir``) and what our study annotation
    says (None: the package has none)."""
    from master.cosim.scenario import fmu_variables

    ssp = Path(ssp)
    where = str(ssp)
    for option, value in (("--step", step), ("--stop-time", stop_time)):
        if value is not None and not (value > 0 and value != float("inf")):
            raise ScenarioError(f"{option} {value:g}: expected a positive, finite time in s")
    if ssp.is_dir():
        base = ssp
    else:
        from master.cosim.archive import problem as archive_problem

        try:
            z = zipfile.ZipFile(ssp)
        except (zipfile.BadZipFile, OSError) as exc:
            raise ScenarioError(f"{where}: not an SSP package ({exc})") from None
        with z:
            unsafe = archive_problem(z)
            if unsafe:
                raise ScenarioError(f"{where}: refused before unpacking: {unsafe}")
            base = Path(workdir or tempfile.mkdtemp(prefix="ssp-"))
            z.extractall(base)
    ssd = base / "SystemStructure.ssd"
    if not ssd.is_file():
        raise ScenarioError(f"{where}: no SystemStructure.ssd in the package")
    try:
        root = SafeET.parse(ssd).getroot()   # no DTD entities: they could expand without end
    except (ET.ParseError, ValueError) as exc:
        raise ScenarioError(f"{where}: SystemStructure.ssd: malformed XML ({exc})") from None
    r = _Reader(where, "SystemStructure.ssd", base)
    top = r.children(root, "ssd:SystemStructureDescription",
                     {"ssd:System", "ssd:Units", "ssd:Enumerations", "ssd:DefaultExperiment",
                      "ssd:Signature"})
    for e in top:
        if _tag(e) == "ssd:Units":
            r.read_units(e, "ssd:Units")
        if _tag(e) == "ssd:Enumerations":
            r.read_enums(e, "ssd:Enumerations")
    system = root.find("ssd:System", NS)
    if system is None:
        raise ScenarioError(f"{where}: SystemStructure.ssd has no ssd:System")
    sys_at = f"ssd:System {system.get('name')!r}"
    parts = r.children(system, sys_at, {"ssd:Elements", "ssd:Connections", "ssd:Connectors",
                                        "ssd:ParameterBindings", "ssd:SignalDictionaries"})
    for p in parts:
        if _tag(p) == "ssd:ParameterBindings":
            r.refuse(sys_at, "system-level ssd:ParameterBindings are not supported by this "
                             "master (bind the values to the components)")
        if _tag(p) == "ssd:SignalDictionaries":
            r.refuse(sys_at, "ssd:SignalDictionaries are not supported by this master")

    comps: dict[str, dict] = {}
    units: dict[tuple[str, str], str] = {}       # connector units
    enum_types: dict[tuple[str, str], str] = {}  # Enumeration connectors' types
    variables: dict[str, dict] = {}
    elements = system.find("ssd:Elements", NS)
    for c in (r.children(elements, f"{sys_at}: ssd:Elements",
                         {"ssd:Component", "ssd:System", "ssd:SignalDictionaryReference"})
              if elements is not None else []):
        name = c.get("name")
        at = f"component {name!r}"
        if _tag(c) != "ssd:Component":
            r.refuse(at, f"{_tag(c)} elements (nested systems, signal dictionaries) are not "
                         "supported by this master")
        src = c.get("source", "")
        if src.startswith("proxyfmu://"):
            r.refuse(at, f"source {src!r} is a remote FMU served by FMU-proxy, which this "
                         "master cannot run (give the FMU file itself)")
        if "://" in src or src.startswith("file:"):
            r.refuse(at, f"source {src!r}: only FMU files in the package or relative to it "
                         "are supported")
        if not src.endswith(".fmu"):
            r.refuse(at, f"source {src!r} is not an FMU")
        kind = c.get("type", "application/x-fmu-sharedlibrary")
        if kind != "application/x-fmu-sharedlibrary":
            r.refuse(at, f"type {kind!r} is not supported (only FMUs)")
        if c.get("implementation", "any") not in ("any", "CoSimulation"):
            r.refuse(at, f"implementation {c.get('implementation')!r} is not supported (this "
                         "master runs co-simulation FMUs)")
        fmu = r.inside(src, at)
        entry: dict = {"fmu": str(fmu)}
        try:
            variables[name] = fmu_variables(fmu) if fmu.is_file() else {}
            fmu_enums = enumerations(fmu) if fmu.is_file() else {}
        except Exception:                  # the scenario check reports the FMU's problem
            variables[name], fmu_enums = {}, {}
        inner = r.children(c, at, {"ssd:Connectors", "ssd:ParameterBindings"})
        kinds: dict[str, str] = {}
        types: dict[str, str] = {}        # the connectors' types (Real, Integer, ...)
        for part in inner:
            if _tag(part) == "ssd:Connectors":
                for con in r.children(part, at, {"ssd:Connector"}):
                    cat = f"{at}: connector {con.get('name')!r}"
                    typed = r.children(con, cat, {"ssc:Real", "ssc:Integer", "ssc:Boolean",
                                                  "ssc:String", "ssc:Enumeration",
                                                  "ssc:Binary"})
                    if typed and _tag(typed[0]) == "ssc:Binary":
                        r.refuse(cat, f"{_tag(typed[0])} connectors are not supported by this "
                                      "master")
                    if typed and _tag(typed[0]) == "ssc:Enumeration":
                        r.enum_agrees(typed[0].get("name"), fmu_enums.get(con.get("name")),
                                      cat, "its type")
                        enum_types[(name, con.get("name"))] = typed[0].get("name")
                    if typed and typed[0].get("unit"):
                        units[(name, con.get("name"))] = typed[0].get("unit")
                    if typed:
                        types[con.get("name")] = _tag(typed[0]).split(":")[1]
                    kinds[con.get("name")] = con.get("kind", "")
        params, inputs = {}, {}
        for part in inner:
            if _tag(part) != "ssd:ParameterBindings":
                continue
            for b in r.children(part, at, {"ssd:ParameterBinding"}):
                for pname, ptype, value, unit, file in r.binding(b, at):
                    var = variables[name].get(pname)
                    pat = f"{at}: parameter {pname!r}"
                    if ptype == "Enumeration":
                        value, ptype = _enum_value(file, pat, value, fmu_enums.get(pname))
                    vtype = var.type if var else types.get(pname)
                    if vtype and ptype != vtype and (ptype, vtype) != ("Integer", "Real"):
                        file.refuse(pat, f"an ssv:{ptype} value for {_article(vtype)} "
                                         f"{vtype} variable (no value is converted between "
                                         "types)")
                    have = units.get((name, pname)) or (var.unit if var else "") or None
                    if unit and have and unit != have:
                        f, o = file.conversion(unit, have, pat)
                        value = value * f + o
                    causality = var.causality if var else kinds.get(pname, "parameter")
                    (inputs if causality == "input" else params)[pname] = value
        if params:
            entry["parameters"] = params
        if inputs:
            entry["inputs"] = inputs
        hint = _osp(c, "StepSizeHint")
        if hint is not None and hint.get("value"):
            entry["rate_hz"] = 1.0 / r.number(hint.get("value"), at, "StepSizeHint value",
                                              positive=True)
        comps[name] = entry
    if not comps:
        raise ScenarioError(f"{where}: the system has no FMU component")

    conns: list = []
    block = system.find("ssd:Connections", NS)
    for e in (r.children(block, f"{sys_at}: ssd:Connections", {"ssd:Connection"})
              if block is not None else []):
        a, b = e.get("startElement"), e.get("endElement")
        text = f"{a}.{e.get('startConnector')} -> {b}.{e.get('endConnector')}"
        at = f"connection {text!r}"
        if not a or not b:
            r.refuse(at, "connections to the system's own connectors are not supported by "
                         "this master")
        tf = r.children(e, at, {"ssc:LinearTransformation", "ssc:IntegerMappingTransformation",
                                "ssc:BooleanMappingTransformation",
                                "ssc:EnumerationMappingTransformation"})
        item: dict = {"from": f"{a}.{e.get('startConnector')}",
                      "to": f"{b}.{e.get('endConnector')}"}
        t1, t2 = (enum_types.get((a, e.get("startConnector"))),
                  enum_types.get((b, e.get("endConnector"))))
        if t1 and t2 and dict(r.enums[t1]) != dict(r.enums[t2]):
            r.refuse(at, f"it joins the Enumerations {t1!r} and {t2!r}, whose items differ; "
                         "whether a value passes as its number or its item's name is not "
                         "settled here")
        if tf:
            t = _tag(tf[0])
            if t == "ssc:EnumerationMappingTransformation":
                r.refuse(at, "ssc:EnumerationMappingTransformation is not supported")
            if t == "ssc:LinearTransformation":
                item["factor"] = r.number(tf[0].get("factor"), at, "factor", default="1")
                item["offset"] = r.number(tf[0].get("offset"), at, "offset", default="0")
            else:
                entries = r.children(tf[0], at, {"ssc:MapEntry"})
                item["map"] = dict(r.map_entry(m, f"{at}: {t}",
                                               t == "ssc:BooleanMappingTransformation")
                                   for m in entries)
        u1, u2 = units.get((a, e.get("startConnector"))), units.get((b, e.get("endConnector")))
        if u1 and u2 and u1 != u2 and e.get("suppressUnitConversion", "false") != "true":
            if tf:
                r.refuse(at, f"it has a transformation and joins units {u1!r} and {u2!r}; "
                             "which applies first is not settled here (set "
                             "suppressUnitConversion or fold the conversion in)")
            item["factor"], item["offset"] = r.conversion(u1, u2, at)
        conns.append(text if len(item) == 2 else item)

    exp = root.find("ssd:DefaultExperiment", NS)
    start_time = (r.number(exp.get("startTime"), "ssd:DefaultExperiment", "startTime",
                           default="0") if exp is not None else 0.0)
    stop = exp.get("stopTime") if exp is not None else None
    package_stop = (r.number(stop, "ssd:DefaultExperiment", "stopTime", positive=True)
                    if stop is not None else None)
    if stop_time is None:
        if package_stop is None:
            raise ScenarioError(f"{where}: no DefaultExperiment stopTime; give --stop-time")
        stop_time = package_stop
    found = _study(r, root, comps, variables, package_stop, stop_time)
    study, pairs = found if found is not None else (None, None)
    fixed = root.find(".//osp:FixedStepAlgorithm", NS)
    base_step = (r.number(fixed.get("baseStepSize"), "osp:FixedStepAlgorithm",
                          "baseStepSize", positive=True)
                 if fixed is not None and fixed.get("baseStepSize") is not None else None)
    if study is not None and base_step is not None \
            and abs(base_step * study.rate_hz - 1.0) > 1e-12:
        r.refuse(f"ssc:Annotation type={STUDY!r}", f"oc:Study rateHz={study.rate_hz!r} "
                 f"disagrees with osp:FixedStepAlgorithm baseStepSize={base_step!r}")
    if step is not None:
        rate_hz = 1.0 / step
    elif study is not None:
        rate_hz = study.rate_hz          # the scenario's rate itself, not 1 / (1 / rate)
    elif base_step is not None:
        rate_hz = 1.0 / base_step
    else:
        raise ScenarioError(f"{where}: no fixed step in the package; give --step")
    raw = {"name": root.get("name") or ssp.stem, "start_time": start_time,
           "stop_time": stop_time,
           "rate_hz": rate_hz, "algorithm": algorithm, "components": comps,
           "connections": conns}
    if study is not None:
        raw["name"] = study.scenario
        if study.controller is not None:
            raw["controller"] = study.controller
        raw["metrics"] = None if study.window is None else {
            "reference": _expansion([ref for ref, _ in pairs]),
            "actual": _expansion([act for _, act in pairs]),
            "window": list(study.window)}
    return raw, base, study


def default_folder(name: str) -> Path:
    """Where ``import`` writes without ``--out``: ``results/<name>-ssp``, beside the
    scenario's own ``results/<name>``."""
    from master.cosim import results

    return results.default_folder(f"{name}-ssp")


def notes(study: Study | None, sc, package, algorithm_given: bool) -> list[str]:
    """What the import says of the study's settings before it runs, one line each: where
    the metrics window comes from when the package has no study annotation, a window that
    --stop-time cut, a scenario that stepped otherwise than the import does."""
    lines = []
    if study is None:
        if sc.reference:
            lo, hi = sc.window
            lines.append(f"{package}: no {STUDY} annotation (a package made elsewhere): "
                         f"accuracy over the whole run, {lo:g} to {hi:g} s")
        return lines
    if study.cut_from is not None:
        lo, hi = study.cut_from
        lines.append(f"{package}: the study's metrics window {lo:g} to {hi:g} s ends after "
                     f"--stop-time {sc.stop_time:g} s: accuracy over {lo:g} to "
                     f"{sc.stop_time:g} s")
    if not algorithm_given and study.algorithm != sc.algorithm:
        lines.append(f"{package}: the scenario {study.scenario} steps {study.algorithm}; this "
                     f"import steps {sc.algorithm}, as the tools that read SSP do (--algorithm "
                     f"{study.algorithm} for the scenario's own)")
    return lines
