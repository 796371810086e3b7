"""Read a scenario YAML file and check all of it before anything is loaded.

A scenario lists components (each an FMU: one of ours by kind, or an ``.fmu`` file), the
connections between their variables, the rates, the stop time, the seed and what to
record. :func:`load` returns an immutable :class:`Scenario` whose every connection has
been resolved against the components' declared variables, or raises
:class:`~master.cosim.errors.ScenarioError` listing every problem found, each naming the file
and the key (with a close match where there is one).
"""
from __future__ import annotations

import csv
import math
import re
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError
from pydantic_core import PydanticCustomError

from . import kinds
from .variables import Variable
from .errors import ScenarioError
from .messages import close, listed, shown
from .fmu_info import model_description

ALGORITHMS = ("gauss-seidel", "jacobi")


class Strict(BaseModel):
    """The base of every file's schema (a scenario's, a sweep's, a study's): an unknown
    key is an error, and the parsed file is immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def _not_a_boolean(value):
    """pydantic's check before a number: YAML's true and false are not numbers (Python
    would take True for 1)."""
    if isinstance(value, bool):
        raise PydanticCustomError("bool_for_number", "expected a number, not true or false")
    return value


#: a number of a scenario, sweep or study file: an int or a float, never a Boolean
Number = Annotated[float, BeforeValidator(_not_a_boolean)]
Finite = Annotated[Number, Field(allow_inf_nan=False)]
Seed = Annotated[int, BeforeValidator(_not_a_boolean), Field(ge=0, le=2 ** 31 - 1)]


class SeriesSpec(Strict):
    """An input's values over time, from a CSV file with a header row."""

    file: str
    column: str
    time: str = "time"
    interpolation: Literal["linear", "hold"] = "linear"


class ConnectionSpec(Strict):
    """A connection with a transformation of the value on its way (SSP's connection
    transformations): ``factor * value + offset`` (Real, Integer), or a value ``map``
    (Integer, Boolean; a value the map does not name passes unchanged)."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
    src: str = Field(alias="from")
    dst: str = Field(alias="to")
    factor: Finite | None = None
    offset: Finite | None = None
    map: dict[int | bool, int | bool] | None = None


class ComponentSpec(Strict):
    fmu: str
    flavour: str | None = None
    rate_hz: Number | None = Field(default=None, gt=0, allow_inf_nan=False)
    parameters: dict[str, float | int | str | bool | list] = Field(default_factory=dict)
    inputs: dict[str, bool | int | Finite | str | SeriesSpec] = Field(default_factory=dict)
    isolation: Literal["none", "process"] | None = None
    timeout_s: Number | None = Field(default=None, gt=0, allow_inf_nan=False)


class MetricsSpec(Strict):
    """The error between two groups of signals over a window (a library may supply a
    default for its systems: :func:`master.library.default_metrics`)."""

    reference: str
    actual: str
    window: tuple[Finite | str, Finite | str | None] = (0.0, None)


class ScenarioSpec(Strict):
    name: str | None = None
    description: str | None = None
    start_time: Finite = 0.0
    stop_time: Number = Field(gt=0, allow_inf_nan=False)
    #: the base tick as a rate (default 400 Hz) or as a step in seconds, not both
    rate_hz: Number | None = Field(default=None, gt=0, allow_inf_nan=False)
    step: Number | None = Field(default=None, gt=0, allow_inf_nan=False)
    seed: Seed = 0
    algorithm: Literal["gauss-seidel", "jacobi"] = "gauss-seidel"
    flavour: str | None = None
    controller: str = "controller"
    components: dict[str, ComponentSpec] = Field(min_length=1)
    connections: list[str | ConnectionSpec] = Field(default_factory=list)
    record: list[str] | None = None
    metrics: MetricsSpec | None = None


# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Component:
    name: str
    kind: str | None            # a library's component kind (master.cosim.kinds), or None
    fmu_path: Path | None       # None: built from our sources on demand
    every: int                  # steps every `every` base ticks
    parameters: dict[str, Any]
    variables: dict[str, Variable]
    isolation: str = "none"         # "process": the FMU runs in a process of its own
    timeout_s: float | None = None  # an isolated FMU's longest call, s
    #: which build of a library kind's FMU runs in FMU mode (one of its library's
    #: ``flavours``); None for an FMU file
    flavour: str | None = None

    @property
    def label(self) -> str:
        return self.kind or (self.fmu_path.name if self.fmu_path else self.name)

    def value(self, name: str):
        """A parameter's value: the scenario's, else the variable's start value."""
        return self.parameters.get(name, self.variables[name].start)


@dataclass(frozen=True)
class Connection:
    src: str
    src_var: str
    dst: str
    dst_var: str
    factor: float = 1.0              # the destination gets factor * value + offset
    offset: float = 0.0
    mapping: tuple = ()              # (from, to) pairs: Integer and Boolean values

    @property
    def transformed(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0 or bool(self.mapping)

    def transform(self, value):
        """The value the destination gets."""
        if self.mapping:
            return dict(self.mapping).get(value, value)
        return value * self.factor + self.offset if self.transformed else value


@dataclass(frozen=True)
class InputValue:
    """An unconnected input given a value by the scenario: a constant, or a series sampled
    at every base tick (``values[n]`` at t = n / rate_hz)."""

    component: str
    variable: str
    constant: float | int | bool | str | None
    values: tuple | None = None
    source: str = ""                # how the scenario gave it, for messages and tables
    #: a series' value in initialisation mode, where it differs from ``values[0]`` (the
    #: value before a step change at the start time: see :func:`series_samples`)
    initial: float | int | bool | None = None


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    stop_time: float
    rate_hz: float              # the base tick's rate (1 / step)
    step: float                 # base tick, s
    n_ticks: int
    seed: int
    algorithm: str
    controller: str | None
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    record: tuple[tuple[str, str], ...]
    reference: tuple[tuple[str, str], ...]
    actual: tuple[tuple[str, str], ...]
    window: tuple[float, float]
    inputs: tuple[InputValue, ...] = ()
    description: str | None = None
    #: the dict the scenario was given as (before any transform)
    spec: dict = field(default_factory=dict, compare=False, repr=False)
    start_time: float = 0.0
    #: the clock: tick n is at ``(a + b * n) / c + s0`` (:func:`clock`)
    clock: tuple[float, float, float, float] = (0.0, 1.0, 400.0, 0.0)

    def time(self, n):
        """Communication point of tick ``n`` (an int or an integer array): the correctly
        rounded value of the exact instant start + n * step (:func:`clock`), never an
        accumulated sum."""
        return clock_time(self.clock, n)

    def component(self, name: str) -> Component:
        return next(c for c in self.components if c.name == name)

    def with_flavour(self, flavour: str) -> "Scenario":
        """The same scenario with every library component in ``flavour`` (ValueError if a
        component's library does not offer it); FMU files are left as they are."""
        from dataclasses import replace

        comps = []
        for c in self.components:
            if c.kind is not None:
                offered = tuple(getattr(kinds.library_of(c.kind), "flavours", ()) or ())
                if flavour not in offered:
                    raise ValueError(f"flavour {flavour!r}: {c.name}'s library offers "
                                     f"{', '.join(offered) or 'none'}")
                c = replace(c, flavour=flavour)
            comps.append(c)
        return replace(self, components=tuple(comps))

    @property
    def flavours(self) -> tuple[str, ...]:
        """The flavours its library components run in (FMU mode), sorted."""
        return tuple(sorted({c.flavour for c in self.components if c.flavour}))


# ------------------------------------------------------------------------------------------
_BRACES = re.compile(r"\{([^{}]*)\}")


def expand(text: str) -> list[str]:
    """Brace expansion: ``plant.{x,y}`` -> ``plant.x``, ``plant.y`` (one group)."""
    m = _BRACES.search(text)
    if not m:
        return [text.strip()]
    items = [s.strip() for s in m.group(1).split(",")]
    return [text[:m.start()].strip() + it + text[m.end():].strip() for it in items]


def normal_type(t: str) -> str:
    """FMI 3.0's types as FMI 2.0's, for connection checks (Float64 -> Real, Int32 -> Integer)."""
    if t.startswith("Float"):
        return "Real"
    if t.startswith(("Int", "UInt")) or t == "Enumeration":
        return "Integer"
    return t


def _bound(v, attr: str) -> float | None:
    """A variable's min or max from fmpy's model description (its declared type's if the
    variable has none), as a float; None if there is none or it is not a number."""
    raw = getattr(v, attr, None)
    if raw is None and getattr(v, "declaredType", None) is not None:
        raw = getattr(v.declaredType, attr, None)
    try:
        return float(raw) if raw is not None else None
    except (TypeError, ValueError):
        return None


def fmu_variables(path: Path) -> dict[str, Variable]:
    """Variables of an FMU file, read from its model description (nothing is loaded)."""
    md = model_description(path)
    if md.coSimulation is None:
        raise ValueError("it has no co-simulation interface (model exchange only)")
    from dataclasses import replace

    from .fmu_info import array_shape, array_start, element_names

    out = {}
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
        shape = array_shape(v)
        if shape:        # the whole array, then each element as a variable of its own
            start = array_start(v)
            whole = Variable(v.name, v.causality, normal_type(v.type), unit,
                             v.variability or "", start, _bound(v, "min"), _bound(v, "max"),
                             shape)
            out[v.name] = whole
            for k, name in enumerate(element_names(v.name, shape)):
                out[name] = replace(whole, name=name, shape=(),
                                    start=None if start is None else start[k])
            continue
        out[v.name] = Variable(v.name, v.causality, normal_type(v.type), unit,
                               v.variability or "", v.start, _bound(v, "min"), _bound(v, "max"))
    return out


def file_at(base: Path, name: str) -> Path:
    """A file a scenario names (an FMU, an input's series), as every reader of the scenario
    finds it: relative to ``base``, the scenario file's folder."""
    return (base / name).resolve()


def named_files(raw: dict, path: Path) -> list[tuple[tuple[str, ...], Path]]:
    """The files a scenario's dict names, as (key path, file) pairs found as the checker
    finds them (:func:`file_at`): each component's ``fmu`` that is an ``.fmu`` file and
    each input's series ``file``; what a run on another machine needs sent with it
    (:mod:`master.study.carry`). Entries that are not of the expected types are left to
    the checker."""
    comps = raw.get("components") if isinstance(raw, dict) else None
    base, out = Path(path).parent, []
    for name, cs in (comps.items() if isinstance(comps, dict) else ()):
        if not isinstance(cs, dict):
            continue
        fmu = cs.get("fmu")
        if isinstance(fmu, str) and fmu.endswith(".fmu") and kinds.get(fmu) is None:
            out.append((("components", name, "fmu"), file_at(base, fmu)))
        inputs = cs.get("inputs")
        for var, value in (inputs.items() if isinstance(inputs, dict) else ()):
            if isinstance(value, dict) and isinstance(value.get("file"), str):
                out.append((("components", name, "inputs", var, "file"),
                            file_at(base, value["file"])))
    return out


def foreign(raw: dict) -> list[str]:
    """The components of a scenario's dict that are not a library's kind (an FMU file, or
    an entry the checker refuses): those that cannot run in-process."""
    comps = raw.get("components") if isinstance(raw, dict) else None
    if not isinstance(comps, dict):
        return []
    return [name for name, cs in comps.items()
            if not (isinstance(cs, dict) and isinstance(cs.get("fmu"), str)
                    and kinds.get(cs["fmu"]) is not None)]


def component_variables(fmu: str, base: Path) -> tuple[str | None, Path | None, dict]:
    """What a component's ``fmu`` names: (kind, None, its variables) for a library's kind,
    (None, the file, its variables) for an FMU file relative to ``base``; ValueError with
    what is wrong otherwise (nothing is loaded)."""
    kind = kinds.get(fmu)
    if kind is not None:
        return fmu, None, dict(kind.variables)
    if not fmu.endswith(".fmu"):
        names = kinds.names()
        raise ValueError(f"expected one of {', '.join(names)} or a path to an .fmu file "
                         f"instead of {fmu!r}{close(fmu, names)}" if names else
                         f"expected a path to an .fmu file instead of {fmu!r} (no component "
                         "library is installed: pip install -e .)")
    try:
        fmu_path = file_at(base, fmu)
        found = fmu_path.is_file()
    except (OSError, ValueError) as exc:          # a NUL byte, a name too long
        raise ValueError(f"not a usable path {fmu!r} ({exc})") from None
    if not found:
        raise ValueError(f"no such FMU file {str(fmu_path)!r}")
    from .fmu_info import problem as fmu_problem

    trouble = fmu_problem(fmu_path)
    if trouble:
        raise ValueError(f"{fmu_path.name}: {trouble}")
    return None, fmu_path, fmu_variables(fmu_path)


def component_seed(scenario_seed: int, name: str, stream: int = 0) -> int:
    """A 31-bit seed for one component, derived from the scenario seed and its name."""
    ss = np.random.SeedSequence([scenario_seed, zlib.crc32(name.encode()), stream])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)


def _loc(loc) -> str:
    """A key path as the file spells it; a key that is not plain text is quoted (a control
    character in a key must not split the one-line message)."""
    return ".".join(str(p) if re.fullmatch(r"[\w\-]+", str(p)) else repr(p) for p in loc)


#: limits on what a scenario or sweep file may be and ask for (documented in the README)
MAX_FILE_BYTES = 1_000_000
MAX_YAML_NODES = 100_000        # values after alias expansion
MAX_DEPTH = 64                  # levels of nesting (a scenario has 5)
MAX_TICKS = 10_000_000          # base ticks of one run (7 h at 400 Hz)
MAX_RECORDED = 50_000_000       # recorded values of one run (400 MB in memory)
INT_MIN, INT_MAX = -2 ** 31, 2 ** 31 - 1     # an FMI 2.0 Integer (C int)
#: whether another tool's FMU runs in a process of its own unless the scenario says
#: (isolation: none | process); see the README's "Isolation" for the measured cost
FOREIGN_ISOLATED = False


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a key given twice in one mapping (the last would
    silently win)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {key!r} is given twice (first on line "
                        f"{seen[key] + 1})", key_node.start_mark)
                seen[key] = key_node.start_mark.line
            except TypeError:
                pass                              # an unhashable key: the checks refuse it
        return super().construct_mapping(node, deep)


def check_tree(obj, where: str, what: str = "scenario") -> None:
    """Refuse (ScenarioError naming ``where``) a file's content or a dict given to the API
    that is not a tree of at most MAX_YAML_NODES values (YAML aliases expanded) nested at
    most MAX_DEPTH deep: one that contains itself, is nested too deeply or holds too many
    values. Walked without recursion, so that nothing later recurses without end."""
    count, inside, stack = 0, set(), [(obj, 1)]
    while stack:
        item, depth = stack.pop()
        if depth == 0:                        # leaving the container whose id is item
            inside.discard(item)
            continue
        count += 1
        if count > MAX_YAML_NODES:
            raise ScenarioError(f"{where}: more than {MAX_YAML_NODES:,} values once its YAML "
                                f"aliases are expanded; a {what} needs a few hundred")
        if depth > MAX_DEPTH:
            raise ScenarioError(f"{where}: nested too deeply to be a {what} (more than "
                                f"{MAX_DEPTH} levels)")
        if isinstance(item, (dict, list, tuple)):
            if id(item) in inside:
                raise ScenarioError(f"{where}: it contains itself (a mapping or a list "
                                    f"within itself); a {what} is a tree of values")
            inside.add(id(item))
            stack.append((id(item), 0))
            children = [*item.keys(), *item.values()] if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)


def read_yaml(path: Path, what: str = "scenario") -> dict:
    """A YAML mapping from a file, or a ScenarioError naming the file and the line."""
    where = str(path)
    path = Path(path)
    try:
        if not path.exists():
            raise FileNotFoundError
        if not path.is_file():
            raise ScenarioError(f"{where}: not a regular file (expected a {what} YAML file)")
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(f"{where}: no such {what} file") from None
    except OSError as exc:
        raise ScenarioError(f"{where}: cannot read it ({exc.strerror})") from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError(f"{where}: larger than {MAX_FILE_BYTES:,} bytes; a {what} file "
                            "is a few kilobytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{where}: not UTF-8 text (byte {exc.start}: "
                            f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None
    try:
        raw = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"{where}:{at}: malformed YAML: {problem}") from None
    except RecursionError:
        raise ScenarioError(f"{where}: nested too deeply to be a {what}") from None
    check_tree(raw, where, what)
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: expected a mapping of {what} keys at the top level")
    return raw


def merge(base: dict, over: dict) -> dict:
    """``over`` laid on ``base``: mappings merge key by key, anything else is replaced."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def read_raw(path: str | Path, _seen: tuple = ()) -> dict:
    """A scenario file as a dict, with its ``base`` files merged under it.

    ``base: other.yaml`` (relative to the file) starts from that scenario and lays this
    file's keys over it; ``name`` is not inherited.
    """
    path = Path(path)
    raw = read_yaml(path)
    if "base" not in raw:
        return raw
    base = raw.pop("base")
    if not isinstance(base, str):
        raise ScenarioError(f"{path}: base: expected the path of a scenario file")
    base_path = (path.parent / base).resolve()
    if base_path in _seen:
        raise ScenarioError(f"{path}: base: {base!r} includes itself")
    if not base_path.is_file():
        raise ScenarioError(f"{path}: base: no such scenario file {str(base_path)!r}")
    under = read_raw(base_path, (*_seen, path.resolve(), base_path))
    under.pop("name", None)
    under.pop("description", None)
    return merge(under, raw)


def load(path: str | Path) -> Scenario:
    """Parse and check a scenario file; raises ScenarioError with every problem found."""
    path = Path(path)
    return from_dict(read_raw(path), path)


def from_dict(raw: dict, path: Path) -> Scenario:
    """Check a scenario given as a dict (``path`` locates relative FMU files and names it)."""
    where = str(path)
    if "grid" in raw and "components" not in raw:
        raise ScenarioError(f"{where}: this is a sweep file (it has a grid, no components); "
                            f"run it with: python -m master sweep {where}")
    source, problems = raw, []
    for transform in kinds.transforms():      # e.g. the study's identification
        raw, found = transform(raw, path)
        problems += found
    try:
        spec = ScenarioSpec.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(problems + validation_problems(exc, where)) from None
    return _resolve(spec, path, raw, source, problems)


def validation_problems(exc: ValidationError, where: str, at: tuple = (),
                        model: type[BaseModel] | None = None) -> list[str]:
    """One sentence per problem pydantic found, each naming the file and the key (``at``:
    where in the file the model that was validated sits)."""
    problems = []
    for err in _merge_unions(exc.errors()):
        loc = _loc((*at, *err["loc"]))
        if err["type"] == "extra_forbidden":
            parent_fields = (_fields_at(err["loc"][:-1]) if model is None
                             else list(model.model_fields))
            key = str(err["loc"][-1])
            problems.append(f"{where}: {loc}: unknown key{close(key, parent_fields)}")
        elif err["type"] == "missing":
            problems.append(f"{where}: {loc}: required key is missing")
        else:
            problems.append(f"{where}: {loc}: {err['msg']} (got {shown(err.get('input'))})")
    return problems


#: pydantic's names of the members of a union in an error's location, and what they mean
_UNION_TAGS = {"bool": "true/false", "int": "an integer", "float": "a number",
               "str": "a string", "list[any]": "a list (an array's values)",
               "SeriesSpec": "a series {file, column, time, interpolation}",
               "ConnectionSpec": "a connection {from, to, factor, offset, map}"}


def _member(part) -> str | None:
    """The union member a part of an error's location names (``float`` for pydantic's
    ``function-after[..., function-before[_not_a_boolean(), float]]``), or None if the
    part is a key."""
    if isinstance(part, str) and part.startswith("function-"):
        part = re.sub(r"\W+$", "", part).rsplit(" ", 1)[-1].rsplit("[", 1)[-1]
    return part if part in _UNION_TAGS else None


def _merge_unions(errors: list[dict]) -> list[dict]:
    """pydantic reports a value that fits no member of a union once per member: keep one
    error per location, saying what was expected; a mapping is judged against the union's
    mapping member alone (whose errors name the key), where the union has one."""
    def clean(loc):
        return tuple(p for p in loc if _member(p) is None)

    deep = [clean(e["loc"]) for e in errors
            if any(_member(p) for p in e["loc"][:-1])]
    mapped = {clean(e["loc"][:i]) for e in errors for i, p in enumerate(e["loc"])
              if _member(p) in ("SeriesSpec", "ConnectionSpec")}
    out, merged = [], {}
    for err in errors:
        loc = err["loc"]
        if not loc or _member(loc[-1]) is None:
            out.append({**err, "loc": clean(loc)})
            continue
        at = clean(loc)
        if any(d[:len(at)] == at and len(d) > len(at) for d in deep) \
                or isinstance(err.get("input"), dict) and at in mapped \
                and _member(loc[-1]) not in ("SeriesSpec", "ConnectionSpec"):
            continue              # the mapping member's own errors say what is wrong
        if at not in merged:
            merged[at] = {"loc": at, "type": "union", "input": err.get("input"), "_w": []}
            out.append(merged[at])
        merged[at]["_w"].append(_UNION_TAGS[_member(loc[-1])])
    for m in merged.values():
        w = list(dict.fromkeys(m.pop("_w")))
        m["msg"] = "expected " + (", ".join(w[:-1]) + " or " + w[-1] if len(w) > 1 else w[0])
    return out


def _fields_at(loc) -> list[str]:
    """The allowed keys at a pydantic error location (for 'did you mean')."""
    model: Any = ScenarioSpec
    for part in loc:
        if isinstance(part, int):
            continue
        if model is ScenarioSpec and part == "components":
            model = "components"
            continue
        if model == "components":
            model = ComponentSpec
            continue
        fld = getattr(model, "model_fields", {}).get(part)
        if fld is None:
            return []
        ann = fld.annotation
        candidates = [a for a in getattr(ann, "__args__", (ann,)) if isinstance(a, type)
                      and issubclass(a, BaseModel)]
        model = candidates[0] if candidates else None
        if model is None:
            return []
    return list(getattr(model, "model_fields", {}) or [])


def _resolve(spec: ScenarioSpec, path: Path, raw: dict, source: dict,
             problems: list[str]) -> Scenario:
    """The checked scenario, phase by phase (:class:`_Checker`); every problem of every
    phase is reported at once."""
    check = _Checker(spec, path, problems)
    spec = check.spec                    # with its base tick's rate (_Checker.__init__)
    for name, cs in spec.components.items():
        check.component(name, cs)
    check.once_per_process()
    conns = check.connections()
    given = check.input_values()
    record = check.record()
    reference, actual, window = check.metrics(raw)
    check.size(len(record))
    if problems:
        raise ScenarioError(problems)
    comps = check.comps
    return Scenario(
        path=path, name=spec.name or path.stem, stop_time=spec.stop_time,
        start_time=spec.start_time, clock=check.clock,
        rate_hz=spec.rate_hz, step=check.step, n_ticks=int(round(check.n_ticks)),
        seed=spec.seed, algorithm=spec.algorithm,
        controller=spec.controller if spec.controller in comps else None,
        components=tuple(comps.values()), connections=tuple(conns), record=record,
        reference=reference, actual=actual, window=window, inputs=tuple(given),
        description=spec.description, spec=source)


def clock(start: float, step: float | None, rate_hz: float, n_ticks: int
          ) -> tuple[float, float, float, float]:
    """The clock of a run: ``(a, b, c, s0)``, tick n at ``(a + b * n) / c + s0``.

    The start and the step are taken as the decimals they are written as (a step of 0.3 s
    is 3/10 s; a rate of 400 Hz a step of 1/400 s), and tick n is the correctly rounded
    double of the exact instant ``start + n * step``: with a common denominator c, the
    integers ``a + b * n`` and c are exact doubles (below 2**53) and one division rounds
    their quotient correctly, so 3 ticks of 0.1 s are at 0.3, where fmpy's
    ``start + n * step`` gives 0.30000000000000004, and a start of 0 with a whole rate
    gives ``n / rate_hz``, the clock of every earlier release. A rate that is not whole
    (no exact step) keeps ``n / rate_hz + start``, and so does a clock whose integers would
    not be exact doubles."""
    from fractions import Fraction
    from math import lcm

    s = Fraction(repr(float(start)))
    if step is not None:
        h = Fraction(repr(float(step)))
    elif float(rate_hz).is_integer():
        h = Fraction(1, int(rate_hz))
    else:
        return 0.0, 1.0, float(rate_hz), float(start)
    c = lcm(s.denominator, h.denominator)
    a, b = int(s * c), int(h * c)
    if max(abs(a) + abs(b) * max(n_ticks, 1), c) < 2 ** 53:
        return float(a), float(b), float(c), 0.0
    return 0.0, float(step or 1.0 / rate_hz), 1.0, float(start)


def clock_time(clock_: tuple, n):
    """The communication point of tick ``n`` (an int or an integer array) on a
    :func:`clock`."""
    a, b, c, s0 = clock_
    return (a + b * n) / c + s0


def tick_times(clock_: tuple, n_ticks: int) -> np.ndarray:
    """Every communication point of a run, ticks 0 to n_ticks (as ``Scenario.time``)."""
    return clock_time(clock_, np.arange(n_ticks + 1, dtype=np.float64))


def finite_number(value) -> bool:
    """Whether ``value`` is a number (an int or a float; a Boolean is not one) that a
    double holds as a finite value."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:                 # an int beyond a double's range
        return False


def _value_problem(var: Variable, value) -> str:
    """'' if a value fits a variable's type and declared range, else what was expected
    (the same check for a parameter and for an input's constant)."""
    if var.type == "Real" and not finite_number(value):
        return f"expected a finite number instead of {shown(value)}"
    if var.type == "Integer":
        whole = isinstance(value, int) or finite_number(value) and float(value).is_integer()
        if isinstance(value, bool) or not whole:
            return f"expected an integer instead of {shown(value)}"
        if not INT_MIN <= int(value) <= INT_MAX:
            return f"{shown(int(value))} is outside the FMI Integer range [{INT_MIN}, " \
                   f"{INT_MAX}]"
    if var.type == "Boolean" and not isinstance(value, bool):
        return f"expected true or false instead of {shown(value)}"
    if var.type == "String":
        if not isinstance(value, str):
            return f"expected a string (quote it) instead of {shown(value)}"
        return _text_problem(value)
    return _out_of_range(var, value)


def _text_problem(value: str) -> str:
    """'' if an FMU can be given the text as an FMI String (UTF-8 bytes ended by a NUL),
    else why not."""
    if "\0" in value:
        return "a String cannot hold a NUL character (\\0): the FMU would see it end there"
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return f"{shown(value)} is not text that UTF-8 can encode (a lone surrogate)"
    return ""


class _Checker:
    """The checks of a validated spec against the components' declared variables, one
    method per phase; each appends its problems (naming the file and the key) and goes
    on, so that one run of the checks reports them all."""

    def __init__(self, spec: ScenarioSpec, path: Path, problems: list[str]):
        self.where, self.base = str(path), Path(path).parent
        self.problems = problems
        self.comps: dict[str, Component] = {}
        self.fed: dict[tuple[str, str], str] = {}     # input -> the output that feeds it
        if spec.rate_hz is not None and spec.step is not None:
            self.say("step", f"give the base tick as rate_hz ({spec.rate_hz:g} Hz) or as "
                     f"step ({spec.step:g} s), not both")
        if spec.stop_time <= spec.start_time:
            self.say("stop_time", f"expected a stop time after the start time "
                     f"({spec.start_time:g} s) instead of {spec.stop_time:g} s")
        self.step, rate = ((spec.step, 1.0 / spec.step) if spec.step is not None else
                           (1.0 / (spec.rate_hz or 400.0), spec.rate_hz or 400.0))
        # the spec with its rate: the checks below read it there
        self.spec = spec = spec.model_copy(update={"rate_hz": rate})
        self.n_ticks = (spec.stop_time - spec.start_time) / self.step
        self.clock = clock(spec.start_time, spec.step, spec.rate_hz,
                           int(round(self.n_ticks)) if self.n_ticks < MAX_TICKS else 0)

    def say(self, key: str, text: str) -> None:
        self.problems.append(f"{self.where}: {key}: {text}")

    # components ---------------------------------------------------------------------------
    def _variables(self, key: str, fmu: str) -> tuple[str | None, Path | None, dict] | None:
        """A component's kind or FMU file and its declared variables; None (the problem
        recorded) if neither."""
        try:
            return component_variables(fmu, self.base)
        except ValueError as exc:
            self.say(f"{key}.fmu", str(exc))
            return None

    def _every(self, key: str, rate_hz: float | None) -> int:
        """How many base ticks one step of a component spans."""
        if rate_hz is None:
            return 1
        ratio = self.spec.rate_hz / rate_hz
        every = int(round(ratio))
        if every < 1 or abs(ratio - every) > 1e-9 * max(1.0, ratio):
            self.say(f"{key}.rate_hz", f"{rate_hz:g} Hz is not the base rate "
                     f"{self.spec.rate_hz:g} Hz divided by a whole number")
        return every

    def _parameters(self, key: str, what: str, variables: dict, given: dict) -> None:
        for pname, value in given.items():
            var = variables.get(pname)
            at = f"{key}.parameters.{pname}"
            if var is None:
                self.say(at, f"{what} has no such variable{_no_such(pname, variables)}")
            elif var.causality == "structuralParameter":
                self.say(at, "is a structural parameter (it sets array sizes): this master "
                         "keeps its start value, the size the model description gives")
            elif var.causality != "parameter" or var.variability == "constant":
                is_ = "a constant" if var.variability == "constant" else f"an {var.causality}"
                self.say(at, f"is {is_}, not a parameter the scenario may set"
                         + (f"; give it a value under {key}.inputs"
                            if var.causality == "input" else ""))
            elif var.type == "Binary":
                self.say(at, "is a Binary parameter: this master does not set Binary values "
                         "(it keeps its start value)")
            elif var.shape or isinstance(value, list):
                self._array_value(at, var, value, given)
            elif _value_problem(var, value):
                self.say(at, _value_problem(var, value))

    def _array_value(self, at: str, var: Variable, value, given: dict) -> None:
        """Check a whole array parameter's value: a list of its elements in row-major order,
        flat or nested as its shape (none of its elements also given on its own)."""
        if not var.shape:
            self.say(at, _value_problem(var, value))
            return
        shape = "[" + ",".join(map(str, var.shape)) + "]"
        if not isinstance(value, list):
            self.say(at, f"is an array of shape {shape}: expected a list of its "
                     f"{math.prod(var.shape)} values (row-major) instead of {shown(value)}")
            return

        both = [k for k in given if k.startswith(var.name + "[")]
        if both:
            self.say(at, f"is given whole and by element ({listed(both)}): give one or "
                     "the other")
            return
        flat = _flat(value, var.shape)
        if flat is None:
            self.say(at, f"is an array of shape {shape}: expected {math.prod(var.shape)} "
                     "values, flat in row-major order or nested as its shape")
            return
        element = replace_shape(var)
        for k, item in enumerate(flat):
            trouble = _value_problem(element, item)
            if trouble:
                self.say(at, f"element {k + 1} of {len(flat)}: {trouble}")
                return

    def component(self, name: str, cs: ComponentSpec) -> None:
        key = f"components.{name}"
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            self.say(_loc(("components", name)), "component names must be identifiers")
            return
        found = self._variables(key, cs.fmu)
        if found is None:
            return
        kind, fmu_path, variables = found
        every = self._every(key, cs.rate_hz)
        self._parameters(key, label(kind, fmu_path), variables, cs.parameters)
        params = dict(cs.parameters)
        # a 'seed' parameter the scenario does not set: derived from the scenario's seed
        if "seed" in variables and variables["seed"].causality == "parameter" \
                and "seed" not in params:
            params["seed"] = component_seed(self.spec.seed, name)
        isolation = cs.isolation or ("process" if kind is None and FOREIGN_ISOLATED
                                     else "none")
        if cs.timeout_s is not None and isolation != "process":
            self.say(f"{key}.timeout_s", "a timeout needs the FMU in a process of its own "
                     "(isolation: process): a call in this process cannot be interrupted")
        flavour = self._flavour(key, kind, cs.flavour)
        comp = Component(name, kind, fmu_path, every, params, variables, isolation,
                         cs.timeout_s, flavour)
        self.comps[name] = comp
        if kind is not None and not any(p.startswith(f"{self.where}: {key}.")
                                        for p in self.problems):
            values = {v: comp.value(v) for v, var in variables.items()
                      if var.causality == "parameter"}
            for pname, text in kinds.get(kind).problems(values, self.spec.rate_hz / every,
                                                        self.spec.stop_time):
                self.say(f"{key}.parameters.{pname}", text)

    def _flavour(self, key: str, kind: str | None, given: str | None) -> str | None:
        """The flavour of a component: its own, else the scenario's, else its library's
        first (a library kind); None for an FMU file."""
        if kind is None:
            if given is not None:
                self.say(f"{key}.flavour", "a flavour picks the build of a library's "
                         "component kind; an FMU file is what it is")
            return None
        offered = tuple(getattr(kinds.library_of(kind), "flavours", ()) or ())
        want = given if given is not None else self.spec.flavour
        if want is None:
            return offered[0] if offered else None
        if want not in offered:
            where = f"{key}.flavour" if given is not None else "flavour"
            self.say(where, f"expected one of {', '.join(offered) or '(none)'} instead of "
                     f"{want!r}{close(want, offered)}")
            return None
        return want

    def once_per_process(self) -> None:
        """An FMU that may be instantiated only once per process is used once."""
        users: dict[Path, list[str]] = {}
        for c in self.comps.values():
            if c.fmu_path is not None and \
                    model_description(c.fmu_path).coSimulation.canBeInstantiatedOnlyOncePerProcess:
                users.setdefault(c.fmu_path, []).append(c.name)
        for fmu, names in users.items():
            if len(names) > 1:
                self.say(f"components.{names[1]}.fmu", f"{fmu.name} can be instantiated only "
                         f"once per process, and {names[0]} uses it already")

    # references and connections -----------------------------------------------------------
    def ref(self, text: str, key: str, want: tuple[str, ...]) -> tuple[str, str] | None:
        """``component.variable`` of one of the causalities ``want``, or None (reported)."""
        if "." not in text:
            self.say(key, f"expected component.variable instead of {text!r}")
            return None
        cname, vname = text.split(".", 1)
        if cname not in self.comps:
            if cname not in self.spec.components:     # else: its own problem is reported
                self.say(key, f"no component {cname!r}{close(cname, self.comps)}")
            return None
        var = self.comps[cname].variables.get(vname)
        if var is None:
            self.say(key, f"{cname} has no variable {vname!r}"
                     f"{_no_such(vname, self.comps[cname].variables)}")
            return None
        if var.causality not in want:
            self.say(key, f"{cname}.{vname} is an {var.causality}, expected an "
                     f"{' or '.join(want)}")
            return None
        if var.type == "Binary":
            self.say(key, f"{cname}.{vname} is a Binary variable: this master does not "
                     "exchange or record Binary values (unused, an input keeps its start "
                     "value)")
            return None
        return cname, vname

    def refs(self, texts, key: str, want) -> tuple[tuple[str, str], ...]:
        """The references of ``texts`` (brace groups expanded), a whole array as its
        elements in row-major order."""
        return tuple((r[0], e) for t in texts for item in expand(t)
                     if (r := self.ref(item, key, want)) is not None
                     for e in self._elements(*r))

    def _elements(self, cname: str, vname: str) -> list[str]:
        """A variable's name, or an array's element names in row-major order."""
        from .fmu_info import element_names

        var = self.comps[cname].variables[vname]
        return element_names(vname, var.shape) if var.shape else [vname]

    def _whole(self, text: str) -> Variable | None:
        """The variable ``text`` names if it is a whole array (None otherwise, or unknown)."""
        cname, _, vname = text.partition(".")
        var = self.comps[cname].variables.get(vname) if cname in self.comps else None
        return var if var is not None and var.shape else None

    def _element_pairs(self, key: str, s_text: str, d_text: str) -> list[tuple[str, str]]:
        """A connection's (source, destination) pairs: itself, or for two whole arrays of
        the same shape, element to element; a whole array on one side only, or arrays of
        two shapes, are refused (none)."""
        sa, da = self._whole(s_text), self._whole(d_text)
        if sa is None and da is None:
            return [(s_text, d_text)]

        def what(text, var):
            return (f"{text} is an array of shape [{','.join(map(str, var.shape))}]"
                    if var is not None else f"{text} is not a whole array")
        if sa is None or da is None or sa.shape != da.shape:
            self.say(key, f"{what(s_text, sa)} and {what(d_text, da)}: a whole connection "
                     "needs two arrays of the same shape (or connect elements, "
                     "a.y[1] -> b.u[1])")
            return []
        if self.ref(s_text, key, ("output",)) is None or \
                self.ref(d_text, key, ("input",)) is None:
            return []
        sc, dc = s_text.partition(".")[0], d_text.partition(".")[0]
        return [(f"{sc}.{a}", f"{dc}.{b}") for a, b in
                zip(self._elements(sc, sa.name), self._elements(dc, da.name))]

    def connections(self) -> list[Connection]:
        conns: list[Connection] = []
        for i, item in enumerate(self.spec.connections):
            key = f"connections[{i}]"
            if isinstance(item, ConnectionSpec):
                left, right = item.src.strip(), item.dst.strip()
            elif "->" not in item:
                self.say(key, f"expected 'a.out -> b.in' instead of {item!r}")
                continue
            else:
                left, right = (s.strip() for s in item.split("->", 1))
                item = None
            srcs, dsts = expand(left), expand(right)
            if len(srcs) != len(dsts):
                self.say(key, f"{len(srcs)} outputs for {len(dsts)} inputs")
                continue
            for s_text, d_text in (p for pair in zip(srcs, dsts)
                                   for p in self._element_pairs(key, *pair)):
                conn = self._connection(key, item, s_text, d_text)
                if conn is not None:
                    conns.append(conn)
        return conns

    def _connection(self, key, item, s_text: str, d_text: str) -> Connection | None:
        s = self.ref(s_text, key, ("output",))
        d = self.ref(d_text, key, ("input",))
        if s is None or d is None:
            return None
        sv, dv = self.comps[s[0]].variables[s[1]], self.comps[d[0]].variables[d[1]]
        if sv.type != dv.type:
            self.say(key, f"{s_text} is {sv.type}, {d_text} is {dv.type}")
            return None
        extra = _transformation(item, sv.type, f"{self.where}: {key}", self.problems)
        if extra is None:
            return None
        linear = extra.get("factor", 1.0) != 1.0 or extra.get("offset", 0.0) != 0.0
        if sv.unit and dv.unit and sv.unit != dv.unit and not linear:
            self.say(key, f"unit mismatch, {s_text} is in {sv.unit} and {d_text} in {dv.unit} "
                     "(give the conversion as a factor and an offset if it is meant)")
            return None
        if d in self.fed:
            self.say(key, f"{d_text} is already fed by {self.fed[d]}")
            return None
        self.fed[d] = s_text
        return Connection(s[0], s[1], d[0], d[1], **extra)

    def input_values(self) -> list[InputValue]:
        """The values the scenario gives to inputs no connection feeds."""
        given: list[InputValue] = []
        for name, cs in self.spec.components.items():
            if name not in self.comps:
                continue
            comp = self.comps[name]
            for vname, value in cs.inputs.items():
                at = f"components.{name}.inputs.{vname}"
                var = comp.variables.get(vname)
                if var is None:
                    self.say(at, f"{comp.label} has no such variable"
                             f"{close(vname, comp.variables)}")
                elif var.causality != "input":
                    article = "an" if var.causality[0] in "aeiou" else "a"
                    self.say(at, f"is {article} {var.causality}, not an input"
                             + ("; set it under parameters" if var.causality == "parameter"
                                else ""))
                elif (name, vname) in self.fed:
                    self.say(at, f"is already fed by {self.fed[(name, vname)]}; an input "
                             "takes a value or a connection, not both")
                elif var.shape:
                    self.say(at, f"is an array input: give its elements values ({vname}[1], "
                             "...), each a constant or a series")
                else:
                    item = _input_value(name, vname, var, value, f"{self.where}: {at}",
                                        self.base, self.clock, self.n_ticks,
                                        self.problems)
                    if item is not None:
                        given.append(item)
        return given

    # record, metrics and size -------------------------------------------------------------
    def record(self) -> tuple[tuple[str, str], ...]:
        if self.spec.record is None:       # every output of a type the results can hold
            return tuple((c.name, v.name) for c in self.comps.values()
                         for v in c.variables.values()
                         if v.causality == "output" and v.type in ("Real", "Integer", "Boolean")
                         and not v.shape)        # an array: its elements are recorded
        return self.refs(self.spec.record, "record", ("output",))

    def metrics(self, raw: dict):
        """The reference and actual signals and the window (s) of the metrics; none when
        the scenario has no ``metrics`` (a library's transform may have given one)."""
        spec, m = self.spec, self.spec.metrics
        if m is None:
            reference = actual = ()
        else:
            reference = self.refs([m.reference], "metrics.reference", ("output",))
            actual = self.refs([m.actual], "metrics.actual", ("output",))
            broken = any(t.split(".", 1)[0] in spec.components
                         and t.split(".", 1)[0] not in self.comps
                         for t in [*expand(m.reference), *expand(m.actual)])
            if len(reference) != len(actual) and not broken:
                self.say("metrics", f"{len(reference)} reference signals for {len(actual)} "
                         "actual ones")
        if spec.controller not in spec.components and "controller" in raw:
            self.say("controller", f"no component {spec.controller!r}"
                     f"{close(spec.controller, self.comps)}")
        for key, pairs in (("metrics.reference", reference), ("metrics.actual", actual)):
            for cname, vname in pairs:
                if self.comps[cname].variables[vname].type == "String":
                    self.say(key, f"{cname}.{vname} is a String; the metrics measure numbers")
        # the error is measured at every base tick: a reference or an actual pose held
        # between the steps of a slower component would be compared stale
        for key, pairs in (("metrics.reference", reference), ("metrics.actual", actual)):
            for cname in dict.fromkeys(c for c, _ in pairs):
                if self.comps[cname].every > 1:
                    self.say(key, f"{cname} steps at "
                             f"{spec.rate_hz / self.comps[cname].every:g} Hz, slower than the "
                             f"base tick ({spec.rate_hz:g} Hz): its output is held between "
                             "its steps, so the error would be measured against stale "
                             f"values; step {cname} at the base rate (remove its rate_hz)")
        if m is None:
            return reference, actual, (spec.start_time, spec.stop_time)
        lo, hi = self._bound(m.window[0], 0), self._bound(m.window[1], 1)
        if lo is not None and hi is not None and not (
                spec.start_time <= lo < hi <= spec.stop_time + 1e-12):
            self.say("metrics.window", f"expected start_time <= start < end <= stop_time "
                     f"({spec.start_time:g}, {spec.stop_time:g} s) instead of "
                     f"[{lo:g}, {hi:g}] s"
                     + (f" (from {list(m.window)})" if any(isinstance(b, str)
                                                           for b in m.window) else ""))
        return reference, actual, (lo, hi)

    def _bound(self, value, i: int) -> float | None:
        """A window bound: a number (s), null (the stop time) or a component's parameter."""
        if value is None:
            return self.spec.stop_time if i == 1 else self.spec.start_time
        if not isinstance(value, str):
            return float(value)
        key = f"metrics.window[{i}]"
        cname, _, pname = value.partition(".")
        comp = self.comps.get(cname)
        var = comp.variables.get(pname) if comp else None
        if comp is None:
            if cname not in self.spec.components:
                self.say(key, f"expected a number, null or component.parameter instead of "
                         f"{value!r}{close(cname, self.comps)}")
            return None
        if var is None or var.causality != "parameter" or var.type != "Real":
            self.say(key, f"{value!r} is not a Real parameter of {cname}"
                     f"{close(pname, comp.variables) if var is None else ''}")
            return None
        try:
            return float(comp.value(pname))
        except (TypeError, ValueError):
            return None                  # the parameter's own problem is reported

    def size(self, n_record: int) -> None:
        """The run's length and what it records, against the limits (whatever the stop
        time and the rate: their product may be beyond a double's range)."""
        spec, n = self.spec, self.n_ticks
        if n > MAX_TICKS:
            run = f"{spec.stop_time - spec.start_time:g} s at {spec.rate_hz:g} Hz"
            if math.isfinite(n):
                count = f"{n:,.0f}" if n < 1e15 else f"{n:.3g}"
                self.say("stop_time", f"{run} is {count} ticks, more than the "
                         f"{MAX_TICKS:,} a run may have")
            else:
                self.say("stop_time", f"{run} is more than {sys.float_info.max:.3g} ticks; "
                         f"a run may have at most {MAX_TICKS:,}")
            return
        if n * (n_record + 1) > MAX_RECORDED:
            self.say("record", f"{n_record} columns over {n:,.0f} ticks are "
                     f"{n * (n_record + 1):,.0f} values, more than the {MAX_RECORDED:,} a run "
                     "may keep; record fewer (record: [...]) or shorten stop_time")
        if abs(n - round(n)) > 1e-6:
            run = (f"{spec.stop_time:g} s" if not spec.start_time else
                   f"{spec.start_time:g} to {spec.stop_time:g} s")
            self.say("stop_time", f"{run} is not a whole number of base ticks "
                     f"of {self.step:g} s" if spec.step is not None else
                     f"{run} is not a whole number of base ticks of 1/{spec.rate_hz:g} s")


def _no_such(name: str, variables: dict) -> str:
    """What to say after '... has no such variable': an array's range of elements where the
    name indexes one (1-based), else a close match."""
    base = name.rpartition("[")[0]
    var = variables.get(base) if name.endswith("]") else None
    if var is not None and var.shape:
        shape = ",".join(map(str, var.shape))
        return (f" ({base} is an array of shape [{shape}]: its elements are {base}[" +
                ",".join("1" * len(var.shape)) + f"] to {base}[{shape}], 1-based)")
    return close(name, variables)


def replace_shape(var: Variable) -> Variable:
    """An array variable as one of its elements (its checks: type, range)."""
    from dataclasses import replace

    return replace(var, shape=(), start=None)


def _flat(value: list, shape: tuple[int, ...]) -> list | None:
    """An array parameter's list value as its elements in row-major order: a flat list of
    them all, or lists nested as the shape; None if it is neither."""
    n = math.prod(shape)
    if len(value) == n and not any(isinstance(x, list) for x in value):
        return list(value)

    def walk(item, dims):
        if not dims:
            return None if isinstance(item, list) else [item]
        if not isinstance(item, list) or len(item) != dims[0]:
            return None
        out = []
        for x in item:
            got = walk(x, dims[1:])
            if got is None:
                return None
            out += got
        return out
    return walk(value, shape)


def _out_of_range(var: Variable, value) -> str:
    """'' if a number is within the variable's declared range, else a sentence."""
    if var.type not in ("Real", "Integer") or isinstance(value, (str, bool)):
        return ""
    if var.min is not None and value < var.min:
        return f"{value:g} is below its minimum {var.min:g} (declared by the FMU)"
    if var.max is not None and value > var.max:
        return f"{value:g} is above its maximum {var.max:g} (declared by the FMU)"
    return ""




def _transformation(item, vtype: str, key: str, problems: list[str]) -> dict | None:
    """The Connection fields of a connection's transformation ({} for none), or None with
    the problem recorded."""
    if item is None:
        return {}
    if item.map is not None:
        if item.factor is not None or item.offset is not None:
            problems.append(f"{key}: give a map or a factor and offset, not both")
            return None
        if vtype not in ("Integer", "Boolean"):
            problems.append(f"{key}.map: a value map is for Integer and Boolean connections; "
                            f"this one is {vtype} (use factor and offset)")
            return None
        want = bool if vtype == "Boolean" else int
        pairs = tuple(item.map.items())
        if any(type(a) is not want or type(b) is not want for a, b in pairs):
            problems.append(f"{key}.map: expected {vtype} values on both sides")
            return None
        return {"mapping": pairs}
    if item.factor is None and item.offset is None:
        return {}
    if vtype not in ("Real", "Integer"):
        problems.append(f"{key}: factor and offset apply to Real and Integer connections, not "
                        f"{vtype} (use a map)")
        return None
    factor = 1.0 if item.factor is None else item.factor
    offset = 0.0 if item.offset is None else item.offset
    if vtype == "Integer" and not (float(factor).is_integer() and float(offset).is_integer()):
        problems.append(f"{key}: an Integer connection takes a whole factor and offset")
        return None
    return {"factor": factor, "offset": offset}


def _input_value(comp: str, vname: str, var: Variable, value, key: str, base: Path,
                 clock_: tuple, n_ticks: float, problems: list[str]) -> InputValue | None:
    """One input's value, checked against its type, or None with the problem recorded
    (``clock_`` and ``n_ticks``: the run's, where a series is sampled)."""
    if not isinstance(value, SeriesSpec):
        if var.type not in ("Real", "Integer", "Boolean", "String"):
            problems.append(f"{key}: a {var.type} input cannot be given a value")
            return None
        trouble = _value_problem(var, value)
        if trouble:
            hint = "" if trouble == _out_of_range(var, value) or var.type == "String" else \
                ", or a series ({file, column})"
            problems.append(f"{key}: {trouble}{hint}")
            return None
        constant = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[var.type](
            value)
        return InputValue(comp, vname, constant, source=shown(constant))
    if var.type == "String":
        problems.append(f"{key}: a String input takes one string, not a series of values")
        return None
    if value.interpolation != "hold" and (var.type != "Real" or var.variability == "discrete"):
        kind = "discrete Real" if var.type == "Real" else var.type
        problems.append(f"{key}.interpolation: {kind} input: expected 'hold' (values "
                        "between samples cannot be interpolated)")
        return None
    if not n_ticks <= MAX_TICKS:
        return None                       # the run's length is refused on its own
    path = file_at(base, value.file)
    where = f"{key}.file: {path}"
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        problems.append(f"{where}: cannot read it ({exc.strerror or exc})")
        return None
    header = [h.strip() for h in rows[0]] if rows else []
    for col, what in ((value.time, "time"), (value.column, "column")):
        if col not in header:
            problems.append(f"{key}.{what}: {path.name} has no column {col!r}"
                            f"{close(col, header)} (its header: {', '.join(header)})")
            return None
    it, iv = header.index(value.time), header.index(value.column)
    try:
        t = np.array([float(r[it]) for r in rows[1:] if r], dtype=float)
        v = np.array([float(r[iv]) for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError):
        problems.append(f"{where}: expected numbers in columns {value.time!r} and "
                        f"{value.column!r} on every row after the header")
        return None
    if len(t) == 0 or not np.all(np.isfinite(t)) or not np.all(np.isfinite(v)):
        problems.append(f"{where}: expected finite numbers, at least one row")
        return None
    if np.any(np.diff(t) < 0):
        k = int(np.flatnonzero(np.diff(t) < 0)[0])
        problems.append(f"{where}: the {value.time!r} column must not decrease ({t[k]:g} then "
                        f"{t[k + 1]:g} s on rows {k + 2} and {k + 3}; a repeated time is a "
                        "step change)")
        return None
    if var.type == "Integer" and not np.all(v == np.round(v)):
        problems.append(f"{where}: Integer input: expected whole numbers in "
                        f"{value.column!r}")
        return None
    if var.type == "Boolean" and not np.all((v == 0) | (v == 1)):
        problems.append(f"{where}: Boolean input: expected 0 or 1 in {value.column!r}")
        return None
    ticks = tick_times(clock_, int(round(n_ticks)))
    first, samples = series_samples(t, v, ticks, value.interpolation == "hold")
    cast = {"Integer": int, "Boolean": bool}.get(var.type, float)
    values = tuple(cast(x) for x in samples)
    initial = None if first == samples[0] else cast(first)
    return InputValue(comp, vname, None, values,
                      source=f"{value.file}:{value.column} ({value.interpolation})",
                      initial=initial)


def series_samples(t, v, ticks, hold: bool):
    """(the value in initialisation mode, the value for the step from each tick) of the
    series ``t``, ``v`` (times not decreasing) at the tick times ``ticks``, as fmpy's
    ``Input`` gives them to an FMI 2.0 co-simulation FMU (``simulate_fmu(input=...)``):
    ``apply(start)`` in initialisation mode, ``apply(t_n, after_event=True)`` before the
    step from t_n. Doing exactly what fmpy does is the point: a user moving a run from
    fmpy to this master gets the same inputs, step changes and ends included.

    That is: a repeated time is a step change; the step from that tick takes the last of
    its rows (initialisation the first). Times are compared as fmpy does, with
    ``math.isclose`` (relative 1e-9), so a tick within that of a row counts as at it.
    Before or at the first row's time the first row holds (so a step change at the very
    first time applies from the next tick on, as in fmpy), and past the last row the last.
    ``hold``: fmpy's discrete inputs (the last row at or before the tick); otherwise its
    continuous ones, linear between rows with fmpy's weights (bit for bit)."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    ticks = np.asarray(ticks, dtype=float)
    return _fmpy_input(t, v, ticks[:1], hold, False)[0], _fmpy_input(t, v, ticks, hold, True)


def _isclose(a, b):
    """``math.isclose(a, b)`` with its defaults (fmpy's comparison of times), elementwise
    on finite arrays."""
    return (a == b) | (np.abs(a - b) <= 1e-9 * np.maximum(np.abs(a), np.abs(b)))


def _fmpy_input(t, v, at, hold: bool, after_event: bool):
    """fmpy 0.3.32's ``Input.interpolate(time, t, table, discrete=hold, after_event)`` at
    each time of ``at``, vectorised (its loops over equal times run once per row of the
    longest run of them)."""
    n = len(t)
    if n < 2:
        return np.full(len(at), v[0])
    i0 = np.searchsorted(t, at)                   # fmpy's left insertion index
    out = np.where(i0 == 0, v[0], v[-1])          # hold the first value, or the last
    inside = (i0 > 0) & (i0 < n)
    if hold:
        i = i0 - 1
        go = inside & after_event
        while go.any():
            j = np.minimum(i + 1, n - 1)
            go &= (i + 1 < n) & ((t[j] < at) | _isclose(at, t[j]))
            i = i + go
        out[inside] = v[i[inside]]
        return out
    k = np.minimum(i0, n - 1)

    def repeated(k):                              # the next row has the same time
        return (k < n - 1) & _isclose(t[k], t[np.minimum(k + 1, n - 1)])

    event = inside & _isclose(at, t[k]) & repeated(k)
    go = event & after_event
    while go.any():                               # after the event: the group's last row
        go &= repeated(k)
        k = k + go
    out[event] = v[k[event]]
    mid = inside & ~event
    a = i0[mid] - 1
    t0, t1 = t[a], t[a + 1]
    w0 = (t1 - at[mid]) / (t1 - t0)
    w1 = 1 - w0
    out[mid] = w0 * v[a] + w1 * v[a + 1]
    return out


def label(kind: str | None, fmu_path: Path | None) -> str:
    return f"component kind {kind!r}" if kind else f"FMU {fmu_path.name if fmu_path else '?'}"


__all__ = ["load", "from_dict", "Scenario", "Component", "Connection", "InputValue",
           "Variable", "expand",
           "ALGORITHMS"]
