"""Global sensitivity of a study's figures and findings to its assumptions, with SALib, on
Dask.

A sensitivity file names what is run, the factors, the outputs and the method:

- what is run: one ``scenario``, or the cells of a ``sweep`` file's grid (``cells``
  keeps those whose axes take the values given, e.g. ``{law: paper}``);
- ``factors``: any scenario key, with a uniform ``range`` (an Integer variable takes the
  nearest integer) or a list of ``values`` (a categorical factor: each equally likely). A
  key under ``components.C`` applies to the cells that have a component C (the camera's
  latency to the vision scheme's cells only); a key no cell has is an error;
- ``outputs``: figures of a run's summary (``static_error_um``, ...) or ``final.C.V``, the
  last recorded value of component C's variable V; with a sweep, each is an output per
  cell; ``findings: true`` adds the paper's findings (:mod:`master.study.findings`),
  evaluated on the cells' table at each sample point, as 0/1 outputs;
- ``method``: ``morris`` (Morris's elementary effects, ``samples`` trajectories of D + 1
  points: mu*, the mean absolute effect, sigma, its spread from non-linearity or
  interactions, and mu*'s bootstrap confidence interval) or ``sobol`` (Saltelli's
  sampling, ``samples`` x (D + 2) points: first-order S1 and total ST indices with their
  bootstrap confidence intervals). ``sobol: {factors: K, samples: N}`` after a Morris
  screening runs Sobol' over the K factors of largest mu* (the others held at the
  scenarios' values), or over the factors it lists.

Each sample point is run in every cell ``seeds`` times (scenario seeds 0, 1, ...: the
same seeds at every point, so that an effect is not a different noise draw) and its
outputs are averaged over them. The runs go to Dask (:func:`master.study.sweep.run_on_dask`:
a local cluster, or an existing scheduler); the output folder is held for the whole study
(:func:`master.cosim.outlock.hold`). Each run's result is appended to ``runs.jsonl`` as
it ends, with what made it: its cell, point and seed, the scenario they are set in (a
hash of its dict, as canonical JSON), the mode and the sha256 of every FMU file it ran
(in-process, of the code of a library kind's model), each file hashed once per study.
A repeated command after an interruption runs only what is missing; a stored run made by
another model or scenario is not reused: it is redone, and one line says how many and
why. A malformed line (or a last line cut by a kill) is reported and dropped, and its
run redone. A run that fails is recorded with its reason; an output of a point with a
failed run is missing (SALib needs every point), so :func:`run` writes the results
without its indices and raises :class:`StudyFailed`.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from master.cosim import kinds, outlock, scenario
from master.cosim.errors import InputError, MasterError, ScenarioError
from master.cosim.messages import close, shown
from master.cosim.overrides import set_path
from master.cosim.results import strict_json
from master.library.shipped import beside

from . import findings as paper_findings
from . import sweep
from .metrics import METRICS


class FactorSpec(scenario.Strict):
    range: tuple[float, float] | None = None
    values: list[float | str] | None = Field(default=None, min_length=2)
    label: str | None = None          # a short name for tables and figures
    why: str | None = None            # the range's justification (printed in the report)

    @model_validator(mode="after")
    def _one_of(self):
        if (self.range is None) == (self.values is None):
            raise ValueError("give either range: [low, high] or values: [a, b, ...]")
        return self


class SobolStage(scenario.Strict):
    factors: int | list[str]
    samples: int = Field(ge=2, le=100_000)
    seeds: int | None = Field(default=None, ge=1, le=100)    # default: the study's


class SensitivitySpec(scenario.Strict):
    name: str | None = None
    description: str | None = None
    scenario: str | None = None
    sweep: str | None = None
    cells: dict[str, str | list[str]] = Field(default_factory=dict)
    method: Literal["morris", "sobol"] = "morris"
    samples: int = Field(default=10, ge=2, le=100_000)
    seeds: int = Field(default=1, ge=1, le=100)
    seed: int = Field(default=0, ge=0, le=2 ** 31 - 1)     # the sampling's
    levels: int = Field(default=4, ge=2, le=20)             # Morris's grid
    mode: Literal["fmu", "in-process"] = "in-process"
    factors: dict[str, FactorSpec] = Field(min_length=1)
    outputs: list[str] = Field(min_length=1)
    findings: bool = False
    sobol: SobolStage | None = None

    @model_validator(mode="after")
    def _what_runs(self):
        if (self.scenario is None) == (self.sweep is None):
            raise ValueError("give either scenario: FILE or sweep: FILE")
        if self.sweep is None and (self.cells or self.findings):
            raise ValueError("cells and findings need a sweep: FILE")
        if self.sobol is not None and self.method != "morris":
            raise ValueError("sobol: a second stage follows a Morris screening "
                             "(method: morris)")
        return self


@dataclass(frozen=True)
class Cell:
    """One scenario the factors are applied to: a sweep cell (label ``a/b/c``: the values
    of the axes that vary among the kept cells) or the one scenario (label '')."""

    label: str
    axes: tuple[tuple[str, str], ...]
    raw: dict = field(compare=False)
    path: Path = field(compare=False)
    scenario: scenario.Scenario = field(compare=False)


@dataclass(frozen=True)
class Study:
    spec: SensitivitySpec
    path: Path
    cells: tuple[Cell, ...]
    integers: frozenset                   # the factors whose key takes an integer
    applies: dict                         # factor -> labels of the cells it applies to
    sweep: sweep.Sweep | None = None      # the sweep the cells come from

    @property
    def scenarios(self) -> list[scenario.Scenario]:
        return [c.scenario for c in self.cells]

    def value(self, key: str, x: float):
        """The value factor ``key`` takes at sample coordinate ``x``."""
        f = self.spec.factors[key]
        if f.values is not None:
            return f.values[min(max(int(math.floor(x)), 0), len(f.values) - 1)]
        return int(round(x)) if key in self.integers else float(x)

    def point_raw(self, cell: Cell, point: dict, seed: int = 0) -> dict:
        """The cell's scenario with the factors (those that apply to it) set to ``point``
        (sample coordinates) and the scenario seed."""
        raw = copy.deepcopy(cell.raw)
        for key, x in point.items():
            if cell.label in self.applies[key]:
                set_path(raw, key, self.value(key, x))
        raw["seed"] = seed
        return raw

    def label(self, key: str) -> str:
        return self.spec.factors[key].label or key.rsplit(".", 1)[-1]


def _parameter(cell: Cell, key: str):
    """(component, its declared variable) that a key ``components.C.parameters.V`` sets in
    a cell; None for another key, or where the cell has no such component or variable."""
    parts = key.split(".")
    if len(parts) != 4 or parts[0] != "components" or parts[2] != "parameters":
        return None
    comp = next((c for c in cell.scenario.components if c.name == parts[1]), None)
    var = comp.variables.get(parts[3]) if comp else None
    return None if var is None else (comp, var)


def _integer_keys(cells, keys) -> frozenset:
    """The keys that take an integer: a component's Integer variable, or a top-level
    integer field of the scenario (its seed), read from the declarations, not guessed."""
    out = set()
    for key in keys:
        parts = key.split(".")
        if len(parts) == 4:
            for cell in cells:
                found = _parameter(cell, key)
                if found is not None and found[1].type == "Integer":
                    out.add(key)
        elif len(parts) == 1:
            fld = scenario.ScenarioSpec.model_fields.get(key)
            if fld is not None and fld.annotation is int:
                out.add(key)
    return frozenset(out)


def _sweep_cells(spec: SensitivitySpec, path: Path) -> tuple[list[Cell], sweep.Sweep]:
    where = str(path)
    sw = sweep.load(beside(path.parent, spec.sweep), seeds=1)
    problems = []
    for axis, want in spec.cells.items():
        values = [want] if isinstance(want, str) else list(want)
        if axis not in sw.axes:
            problems.append(f"{where}: cells.{axis}: not an axis of {spec.sweep}"
                            f"{close(axis, sw.axes)}; its axes: "
                            f"{', '.join(sw.axes)}")
            continue
        for v in values:
            if v not in sw.axes[axis]:
                problems.append(f"{where}: cells.{axis}: {v!r} is not one of "
                                f"{', '.join(sw.axes[axis])}")
    if problems:
        raise ScenarioError(problems)

    def kept(cell):
        d = dict(cell)
        return all(d[a] in ([w] if isinstance(w, str) else w) for a, w in spec.cells.items())

    runs = [r for r in sw.runs if kept(r.cell)]
    varying = [a for a in sw.axes if len({dict(r.cell)[a] for r in runs}) > 1]
    cells = []
    for r in runs:
        d = dict(r.cell)
        label = "/".join(d[a] for a in varying)
        sc = scenario.from_dict(r.raw, Path(r.path))
        cells.append(Cell(label, r.cell, r.raw, Path(r.path), sc))
    sub = sweep.Sweep(sw.path, sw.name, {a: [v for v in vs if any(
        dict(c.axes)[a] == v for c in cells)] for a, vs in sw.axes.items()}, [],
        [c.axes for c in cells], {c.axes: sw.sensor_um.get(c.axes) for c in cells}, spec.mode,
        [], spec.seeds)
    return cells, sub


def load(path: Path) -> Study:
    """The checked study: its spec, its cells (as dicts and resolved), which cells each
    factor applies to and which factors take integers; every cell is resolved with the
    factors at their low and high ends (and at each of a categorical factor's values)."""
    path = Path(path)
    where = str(path)
    raw = scenario.read_yaml(path, "sensitivity")
    try:
        spec = SensitivitySpec.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(scenario.validation_problems(exc, where, (),
                                                         SensitivitySpec)) from None
    problems = []
    for key, f in spec.factors.items():
        text = "" if f.range is None else _range_problem(raw["factors"][key]["range"],
                                                         f.range)
        if text:
            problems.append(f"{where}: factors.{key}.range: {text}")
    fields = scenario.ScenarioSpec.model_fields
    for key in spec.factors:
        head = key.split(".", 1)[0]
        if head not in fields:
            problems.append(f"{where}: factors.{key}: {head!r} is not a scenario key"
                            f"{close(head, fields)}")
    if problems:
        raise ScenarioError(problems)
    sub = None
    if spec.sweep is not None:
        try:
            cells, sub = _sweep_cells(spec, path)
        except ScenarioError as exc:
            raise ScenarioError([p if p.startswith(where) else f"{where}: sweep: {p}"
                                 for p in exc.problems]) from None
    else:
        base_path = beside(path.parent, spec.scenario)
        try:
            base = scenario.read_raw(base_path)
            resolved = scenario.from_dict(base, base_path)
        except ScenarioError as exc:
            raise ScenarioError([f"{where}: scenario: {p}" for p in exc.problems]) from None
        cells = [Cell("", (), base, base_path, resolved)]
    applies = {}
    for key in spec.factors:
        parts = key.split(".")
        if parts[0] == "components" and len(parts) > 1:
            applies[key] = tuple(c.label for c in cells
                                 if parts[1] in (c.raw.get("components") or {}))
            if not applies[key]:
                problems.append(f"{where}: factors.{key}: no cell's scenario has a "
                                f"component {parts[1]!r}")
        else:
            applies[key] = tuple(c.label for c in cells)
        text = _bounds_problem(cells, key, spec.factors[key].range)
        if text:
            problems.append(f"{where}: factors.{key}.range: {text}")
    labels = {}
    for key in spec.factors:
        lab = spec.factors[key].label or key.rsplit(".", 1)[-1]
        if lab in labels:
            problems.append(f"{where}: factors.{key}: its label {lab!r} is also "
                            f"{labels[lab]}'s; give one of them a label")
        labels[lab] = key
    if spec.sobol is not None and isinstance(spec.sobol.factors, list):
        for key in spec.sobol.factors:
            if key not in spec.factors:
                problems.append(f"{where}: sobol.factors: {key!r} is not a factor"
                                f"{close(key, spec.factors)}")
    elif spec.sobol is not None and not 1 <= spec.sobol.factors <= len(spec.factors):
        problems.append(f"{where}: sobol.factors: expected 1 to {len(spec.factors)} "
                        f"(the number of factors) instead of {spec.sobol.factors}")
    if problems:
        raise ScenarioError(problems)
    study = Study(spec, path, tuple(cells), _integer_keys(cells, spec.factors), applies, sub)
    for which, point in _corners(spec):
        for cell in cells:
            try:
                scenario.from_dict(study.point_raw(cell, point), cell.path)
            except ScenarioError as exc:
                at = f" (cell {cell.label})" if cell.label else ""
                raise ScenarioError([f"{where}: factors at {which}{at}: {p}"
                                     for p in exc.problems]) from None
    return study


def _range_problem(given, rng: tuple[float, float]) -> str:
    """'' if a factor's range (``given``: as the file gives it; ``rng``: as numbers) is
    [low, high]: two finite numbers (not booleans), low < high, and high - low finite
    (SALib scales by it); else what was expected."""
    if any(isinstance(v, bool) for v in given):
        return (f"expected [low, high], two numbers, instead of "
                f"[{', '.join(shown(v) for v in given)}]")
    lo, hi = rng
    text = f"[{lo!r}, {hi!r}]"
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return f"expected finite numbers instead of {text}"
    if not lo < hi:
        return f"expected low < high instead of {text}"
    if not math.isfinite(hi - lo):
        return f"high - low overflows for {text}: expected a narrower range"
    return ""


def _bounds_problem(cells, key: str, rng) -> str:
    """'' if a factor's range lies within the range its variable declares (min, max) in
    every cell that has it, else a sentence naming the bound and who declares it."""
    if rng is None:
        return ""
    lo, hi = rng
    for cell in cells:
        found = _parameter(cell, key)
        if found is None:
            continue
        comp, var = found
        past = ([f"below its minimum {var.min:g}"] if var.min is not None and lo < var.min
                else []) + ([f"above its maximum {var.max:g}"]
                            if var.max is not None and hi > var.max else [])
        if past:
            return (f"[{lo:g}, {hi:g}] goes {' and '.join(past)} (declared by "
                    f"{scenario.label(comp.kind, comp.fmu_path)})")
    return ""


def _corners(spec: SensitivitySpec):
    """The points every cell is checked at: all factors low, all high, and each value of
    each categorical factor (the others low)."""
    low = {k: (f.range[0] if f.range else 0.0) for k, f in spec.factors.items()}
    high = {k: (f.range[1] if f.range else len(f.values) - 1.0)
            for k, f in spec.factors.items()}
    yield "their low ends", low
    yield "their high ends", high
    for k, f in spec.factors.items():
        for i, v in list(enumerate(f.values or []))[1:-1]:
            yield f"{k} = {v!r}", {**low, k: float(i)}


def problem(spec: SensitivitySpec, names=None) -> dict:
    names = list(names or spec.factors)
    bounds = []
    for n in names:
        f = spec.factors[n]
        bounds.append(list(f.range) if f.range else [0.0, float(len(f.values))])
    return {"num_vars": len(names), "names": names, "bounds": bounds}


def sample(spec: SensitivitySpec, method: str | None = None, names=None,
           samples: int | None = None) -> np.ndarray:
    """The sample points (rows: points, columns: factors)."""
    prob = problem(spec, names)
    method = method or spec.method
    samples = samples or spec.samples
    if method == "morris":
        from SALib.sample import morris

        return morris.sample(prob, samples, num_levels=spec.levels, seed=spec.seed)
    from SALib.sample import sobol

    return sobol.sample(prob, samples, calc_second_order=False, seed=spec.seed)


def run_key(point: dict, seed: int, cell: str = "") -> str:
    """Which run a record of ``runs.jsonl`` is: a hash of its cell and the values it sets."""
    what = {"point": {k: repr(v) for k, v in sorted(point.items())}, "seed": seed}
    if cell:
        what["cell"] = cell
    text = json.dumps(what, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def output(result: dict, name: str):
    """An output of a run: a summary figure (``static_error_um``), or ``final.C.V``, the
    last recorded value of component C's variable V."""
    if name.startswith("final."):
        return (result.get("final_values") or {}).get(name[len("final."):])
    return result.get(name)


def output_name(cell: str, name: str) -> str:
    """An output of one cell (``square/vision_ctc/fine/accurate: static_error_um``)."""
    return f"{cell}: {name}" if cell else name


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      default=str)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _code(kind: str) -> tuple[str, list[Path]]:
    """What runs a library kind in-process: ('<package> code', the Python files of the
    package its model comes from, or the one module where it is not in a package)."""
    model = kinds.get(kind).model
    name = getattr(model, "__module__", None) or type(kinds.library_of(kind)).__module__
    top = sys.modules[name.split(".")[0]]
    if getattr(top, "__file__", None) is None:
        raise MasterError(f"component kind {kind!r}: its model's code ({top.__name__}) is "
                          "not in a file, so its runs cannot be tied to it")
    if hasattr(top, "__path__"):
        folder = Path(top.__file__).parent
        return f"{top.__name__} code", sorted(folder.rglob("*.py"))
    return f"{top.__name__} code", [Path(top.__file__)]


def _made_by(study: Study, fmu_dir: Path) -> dict[str, dict]:
    """What makes each cell's runs, by cell label: the sha256 of its scenario's dict (as
    canonical JSON; a run's is that dict with its point's values and seed set, which its
    run key holds), the mode, and the sha256 of each FMU file by its name (a component's
    ``.fmu`` file; in FMU mode, a library kind's FMU in its flavour, built first where
    missing or stale, as its runs would; in-process, a library kind's model code). Each
    file is hashed once, however many cells run it."""
    digests: dict[tuple, str] = {}

    def digest(files) -> str:
        files = tuple(files)
        if files not in digests:
            if len(files) == 1:
                digests[files] = _sha256(files[0])
            else:
                h = hashlib.sha256()
                for f in files:
                    h.update(f"{f.name}\0{_sha256(f)}\n".encode())
                digests[files] = h.hexdigest()
        return digests[files]

    out = {}
    for cell in study.cells:
        made: dict[str, str] = {}
        for comp in cell.scenario.components:
            if comp.fmu_path is not None:
                name, files = comp.fmu_path.name, [comp.fmu_path]
            elif study.spec.mode == "fmu":
                path = Path(kinds.library_of(comp.kind).fmu(comp.kind, fmu_dir, comp.flavour))
                name, files = path.name, [path]
            else:
                name, files = _code(comp.kind)
            if made.get(name, digest(files)) != digest(files):
                name = str(files[0])            # two files of one name: told apart by path
            made[name] = digest(files)
        scenario_sha = hashlib.sha256(_canonical(cell.raw).encode()).hexdigest()
        out[cell.label] = {"scenario": scenario_sha, "mode": study.spec.mode, "fmus": made}
    return out


def _why(then: dict | None, now: dict) -> list[str]:
    """What differs between what made a stored run (None: a record from before runs were
    tied to what made them) and what would make it now."""
    if then is None:
        return ["stored before runs were tied to their model"]
    old, new = then.get("fmus") or {}, now["fmus"]
    changed = [n for n in sorted(set(old) | set(new)) if old.get(n) != new.get(n)]
    why = [f"{', '.join(changed)} changed"] if changed else []
    if then.get("mode") != now["mode"]:
        why.append(f"the mode changed to {now['mode']}")
    if then.get("scenario") != now["scenario"]:
        why.append("the scenario changed")
    return why or ["what made it changed"]


def _record_problem(item) -> str:
    """'' if a parsed line of ``runs.jsonl`` is a record of ours, else what is wrong."""
    if not isinstance(item, dict):
        return "not a record (a JSON object)"
    if not isinstance(item.get("key"), str):
        return "it has no key"
    result = item.get("result")
    if not isinstance(result, dict):
        return "its result is not an object"
    if not isinstance(result.get("completed"), bool):
        return "its result does not say completed: true or false"
    bad = [k for k, v in result.items() if k not in ("completed", "reason")
           and v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)))]
    if bad:
        return f"its result's {bad[0]} is not a number"
    if ("run" in item or "made_by" in item) and not (
            isinstance(item.get("run"), str) and isinstance(item.get("made_by"), dict)
            and isinstance(item["made_by"].get("fmus"), dict)):
        return "what made it (run, made_by) is malformed"
    return ""


class StudyFailed(MasterError):
    """Runs of a study failed, so the outputs at their points have no indices; the results
    were written without them (``summary``: what :func:`run` would have returned)."""

    def __init__(self, message: str, summary: dict):
        self.summary = summary
        super().__init__(message)


@dataclass
class _Store:
    """``runs.jsonl``, open to append a record per run as it ends: the results it holds by
    record key (a run and what made it), what made each run's last record (by run key),
    and how many of the runs asked for it holds made by something else (and why)."""

    path: Path
    sink: IO
    made_by: dict                    # cell label -> what makes its runs (_made_by)
    results: dict = field(default_factory=dict)
    stored_by: dict = field(default_factory=dict)
    redone: int = 0
    why: set = field(default_factory=set)

    def __post_init__(self) -> None:
        self._digests = {label: hashlib.sha256(_canonical(m).encode()).hexdigest()
                         for label, m in self.made_by.items()}

    @classmethod
    def open(cls, path: Path, made_by: dict, say) -> "_Store":
        """Read ``path`` (if any), drop its malformed lines (``say`` hears which, in one
        line) and open it to append; the file is checked for writing before any run."""
        kept, bad = [], []
        try:
            lines = path.read_bytes().split(b"\n") if path.exists() else [b""]
        except OSError as exc:
            raise InputError(f"{path}: cannot read it ({exc.strerror or exc})") from None
        cut = lines.pop()                     # b"" where the file ends with a newline
        for n, line in enumerate(lines, 1):
            try:
                item = json.loads(line)
            except (ValueError, RecursionError):      # not UTF-8, not JSON, too deep
                bad.append((n, "not JSON"))
                continue
            problem = _record_problem(item)
            if problem:
                bad.append((n, problem))
            else:
                kept.append((line, item))
        if cut:
            bad.append((len(lines) + 1, "cut short (no newline: a run stopped as it was "
                                        "written)"))
        try:
            if bad:                           # the good lines, whole, in place of the file
                tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
                tmp.write_bytes(b"".join(line + b"\n" for line, _ in kept))
                os.replace(tmp, path)
            sink = open(path, "a")
        except OSError as exc:
            raise InputError(f"{path}: cannot write it ({exc.strerror or exc})") from None
        store = cls(path, sink, made_by)
        for _, item in kept:
            if "run" in item:
                store.results[item["key"]] = item["result"]
                store.stored_by[item["run"]] = item["made_by"]
            else:                             # keyed by its run alone: not reused
                store.stored_by[item["key"]] = None
        if bad:
            shown = "; ".join(f"line {n}: {what}" for n, what in bad[:5])
            more = f"; and {len(bad) - 5} more" if len(bad) > 5 else ""
            say(f"{path}: {len(bad)} malformed line(s) dropped (a run they held is redone "
                f"where the study needs it): {shown}{more}")
        return store

    def key(self, cell: Cell, run: str) -> tuple[str, dict]:
        """(record key, what makes it) of a run (its run key) of a cell."""
        key = hashlib.sha256(f"{run} {self._digests[cell.label]}".encode()).hexdigest()[:20]
        return key, self.made_by[cell.label]

    def append(self, key: str, run: str, made_by: dict, result: dict) -> None:
        """Store a run's result as it ends: one line, flushed."""
        try:
            self.sink.write(strict_json({"key": key, "run": run, "made_by": made_by,
                                          "result": result}) + "\n")
            self.sink.flush()
        except OSError as exc:
            raise MasterError(f"{self.path}: cannot write it ({exc.strerror or exc}); "
                              "the runs stored so far are kept: the same command "
                              "resumes") from None
        self.results[key] = result
        self.stored_by[run] = made_by

    def told(self, say) -> None:
        """``say`` in one line how many stored runs asked for since the last call were
        made by something else (redone), and why; then start counting anew."""
        if self.redone:
            were = "run was" if self.redone == 1 else "runs were"
            say(f"{self.path}: {self.redone} stored {were} made by another model "
                f"({'; '.join(sorted(self.why))}): redone")
        self.redone, self.why = 0, set()


@dataclass
class _Plan:
    """The runs of every cell at a study's points, each seed: which record holds each
    (``keys``: (point index, cell label, seed) -> record key) and those to run (``todo``:
    (record key, run key, what makes it, cell, scenario dict) rows, each run once)."""

    points: list[dict]
    seeds: int
    keys: dict
    todo: list


def _plan(study: Study, points: list[dict], seeds: int, store: _Store,
          queued: set) -> _Plan:
    """Every cell at every point (factor -> sample coordinate; {} is the scenarios' own
    values) with seeds 0 .. ``seeds`` - 1; what neither ``store`` holds nor ``queued``
    (the keys already planned, added to) is to run."""
    keys, todo = {}, []
    for i, point in enumerate(points):
        for cell in study.cells:
            for seed in range(seeds):
                run = run_key({k: study.value(k, x) for k, x in point.items()
                               if cell.label in study.applies[k]}, seed, cell.label)
                key, made_by = store.key(cell, run)
                keys[(i, cell.label, seed)] = key
                # a key repeats where a factor that moved does not apply: run it once
                if key not in store.results and key not in queued:
                    queued.add(key)
                    todo.append((key, run, made_by, cell, study.point_raw(cell, point, seed)))
                    if run in store.stored_by:
                        store.redone += 1
                        store.why.update(_why(store.stored_by[run], made_by))
    return _Plan(points, seeds, keys, todo)


def _kept(result: dict, outputs) -> dict:
    """What runs.jsonl keeps of a run: its outcome, the outputs asked for and every
    accuracy figure (the findings read them)."""
    keep = {"completed": result.get("completed"), "reason": result.get("reason"),
            "run_wall_s": result.get("run_wall_s")}
    keep.update({m: result.get(m) for m in METRICS})
    keep.update({o: output(result, o) for o in outputs})
    return keep


def _run_points(study: Study, todo, store: _Store, fmu_dir, scheduler, workers,
             progress, lost: dict | None = None, say=None) -> None:
    """Run ``todo`` (:class:`_Plan` rows) on Dask, storing each as it ends; ``lost``
    adds up the runs redone after a lost worker and those workers
    (:func:`master.study.sweep.run_on_dask`'s ``tally``), ``say(text)`` hears its
    warnings."""
    if not todo:
        return
    spec = study.spec
    runs = [sweep.Run(cell.axes or (("point", "0"),), 0, raw, str(cell.path))
            for _, _, _, cell, raw in todo]
    # the FMUs the runs use, which go to the workers with them (master.study.carry)
    from master.cosim.pipeline import flavoured

    used = frozenset(flavoured(study.scenarios))
    sw = sweep.Sweep(study.path, spec.name or study.path.stem, {}, runs, [], {}, spec.mode,
                     [], spec.seeds, kinds=used)

    def keep(i, result):
        key, run, made_by, _, _ = todo[i]
        store.append(key, run, made_by, _kept(result, spec.outputs))

    tally: dict = {}
    sweep.run_on_dask(sw, fmu_dir, scheduler, workers, progress, spec.mode, done=keep,
                      report=say, tally=tally)
    if lost is not None:
        lost["redone"] = lost.get("redone", 0) + tally.get("redone", 0)
        lost["lost"] = sorted({*lost.get("lost", []), *tally.get("lost", [])})


def _outputs(study: Study, plan: _Plan, results: dict):
    """The outputs of a plan's runs by name (an array over the points, nan where a run
    failed, the findings as 1.0 / 0.0), their statements, the failures ((point,
    sentence) pairs) and how many of its runs failed."""
    spec = study.spec
    points, seeds, keys = plan.points, plan.seeds, plan.keys
    Y: dict[str, np.ndarray] = {}
    failures: list[tuple[int, str]] = []
    for cell in study.cells:
        for o in spec.outputs:
            Y[output_name(cell.label, o)] = np.full(len(points), np.nan)
    for i in range(len(points)):
        for cell in study.cells:
            runs = [results[keys[(i, cell.label, s)]] for s in range(seeds)]
            bad = [r for r in runs if not r.get("completed")]
            if bad:
                failures.append((i, f"{cell.label or 'run'} at point {i}: "
                                    f"{bad[0].get('reason')}"))
                continue
            for o in spec.outputs:
                vals = [r.get(o) for r in runs]      # as runs.jsonl keeps them
                if all(isinstance(v, (int, float)) for v in vals):
                    Y[output_name(cell.label, o)][i] = float(np.mean(vals))
    verdicts = _findings(study, len(points), keys, results, seeds) if spec.findings else {}
    statements = {}
    for name, (statement, holds) in verdicts.items():
        Y[name] = holds
        statements[name] = statement
    failed = sum(not results[k].get("completed") for k in keys.values())
    return Y, statements, failures, failed


def _base(study: Study, plan: _Plan, results: dict) -> dict:
    """The cells at the scenarios' own values (no factor set): the study's numbers where
    the assumptions are the scenarios', and whether each finding holds there."""
    Y, statements, failures, failed = _outputs(study, plan, results)
    return {"seeds": plan.seeds, "runs": len(plan.keys), "runs_now": len(plan.todo),
            "failed_runs": failed, "failures": [text for _, text in failures],
            "values": {o: (None if not np.isfinite(y[0]) else float(y[0]))
                       for o, y in Y.items() if o not in statements},
            "findings": {o: (None if not np.isfinite(Y[o][0]) else bool(Y[o][0]))
                         for o in statements}}


def _points(study: Study, method: str, names: list[str], samples: int):
    """A stage's sample (rows: points) and its points (factor -> coordinate)."""
    X = sample(study.spec, method, names, samples)
    return X, [dict(zip(names, (float(v) for v in row))) for row in X]


def _stage(study: Study, method: str, names: list[str], samples: int, X: np.ndarray,
           plan: _Plan, results: dict) -> dict:
    """One stage's analysis (a Morris screening or a Sobol' analysis over ``names``, each
    point run with scenario seeds 0 .. ``plan.seeds`` - 1): every output's indices."""
    spec = study.spec
    Y, statements, failures, failed = _outputs(study, plan, results)
    verdicts = {name: (statements[name], Y[name]) for name in statements}
    prob = problem(spec, names)
    indices = {o: analyse(method, prob, X, y, spec) for o, y in Y.items()}
    spread = {o: _spread(y) for o, y in Y.items() if not o.startswith("finding ")}
    found = {name: {"statement": statement, "holds_fraction": _fraction(holds),
                    "points": int(np.isfinite(holds).sum())}
             for name, (statement, holds) in verdicts.items()}
    n, fresh = len(plan.keys), len(plan.todo)
    return {"method": method, "factors": names, "samples": samples, "seeds": plan.seeds,
            "points": len(X), "runs": n, "runs_now": fresh, "runs_reused": n - fresh,
            "failed_runs": failed, "failures": [text for _, text in failures[:20]],
            "failed_points": sorted({i for i, _ in failures}),
            "indices": indices, "spread": spread, "findings": found}


def _spread(y: np.ndarray) -> dict | None:
    ok = y[np.isfinite(y)]
    if not len(ok):
        return None
    return {"mean": float(ok.mean()), "min": float(ok.min()), "max": float(ok.max()),
            "points": int(len(ok))}


def _fraction(holds: np.ndarray) -> float | None:
    ok = holds[np.isfinite(holds)]
    return float(ok.mean()) if len(ok) else None


def _findings(study: Study, n_points: int, keys, done,
              seeds) -> dict[str, tuple[str, np.ndarray]]:
    """Each of the paper's findings at each point, on the table of the cells' runs there
    (each paired difference judged by its mean over the point's seeds, with no interval:
    a study's few seeds cannot give one): name -> (statement, 1.0 / 0.0 / nan)."""
    sw = study.sweep
    out: dict[str, tuple[str, np.ndarray]] = {}
    for i in range(n_points):
        rows = []
        for cell in study.cells:
            for s in range(seeds):
                rows.append({**dict(cell.axes), "seed": s,
                             "sensor_accuracy_um": sw.sensor_um.get(cell.axes),
                             **done[keys[(i, cell.label, s)]]})
        for f in paper_findings.evaluate(rows, interval=False):
            name = f"finding {f.name} [{f.scope}]"
            if name not in out:
                out[name] = (f.statement, np.full(n_points, np.nan))
            out[name][1][i] = 1.0 if f.holds else 0.0
    return out


def analyse(method: str, prob: dict, X: np.ndarray, y: np.ndarray,
            spec: SensitivitySpec) -> dict | None:
    """SALib's indices of one output, or None if a point is missing (SALib needs all)."""
    if not np.all(np.isfinite(y)):
        return None
    if method == "morris":
        from SALib.analyze import morris

        r = morris.analyze(prob, X, y, num_levels=spec.levels, seed=spec.seed)
        return {n: {"mu_star": float(r["mu_star"][k]), "sigma": float(r["sigma"][k]),
                    "mu_star_conf": float(r["mu_star_conf"][k])}
                for k, n in enumerate(prob["names"])}
    from SALib.analyze import sobol

    if np.ptp(y) == 0.0:          # a constant output: no variance to share out
        return {n: {"S1": 0.0, "S1_conf": 0.0, "ST": 0.0, "ST_conf": 0.0}
                for n in prob["names"]}
    r = sobol.analyze(prob, y, calc_second_order=False, seed=spec.seed)
    return {n: {"S1": float(r["S1"][k]), "S1_conf": float(r["S1_conf"][k]),
                "ST": float(r["ST"][k]), "ST_conf": float(r["ST_conf"][k])}
            for k, n in enumerate(prob["names"])}


def top_factors(stage: dict, k: int) -> list[str]:
    """The ``k`` factors of largest screening effect: each factor's mu*, as a fraction of
    the largest mu* of the same output, at its largest over the outputs that are
    figures (not findings)."""
    score: dict[str, float] = dict.fromkeys(stage["factors"], 0.0)
    for o, idx in stage["indices"].items():
        if idx is None or o.startswith("finding "):
            continue
        top = max(v["mu_star"] for v in idx.values())
        if top > 0.0:
            for f, v in idx.items():
                score[f] = max(score[f], v["mu_star"] / top)
    return sorted(score, key=lambda f: -score[f])[:k]


def _run_stages(study: Study, store: _Store, runs: tuple, stage, note):
    """The scenarios' own point and the screening (or the one Sobol' stage), run together,
    then the Sobol' stage the spec asks for: what ``store`` does not hold is run (``runs``:
    fmu_dir, scheduler, workers, progress) and each stage analysed. ``note`` hears, once
    per batch of runs, of stored runs that were made by something else."""
    spec = study.spec
    queued: set = set()

    def run_stage(method, todo):
        store.told(note)
        if stage:
            stage(method, len(todo))
        _run_points(study, todo, store, *runs)

    names = list(spec.factors)
    base_plan = _plan(study, [{}], spec.seeds, store, queued)
    X, points = _points(study, spec.method, names, spec.samples)
    plan = _plan(study, points, spec.seeds, store, queued)
    run_stage(spec.method, base_plan.todo + plan.todo)
    base = _base(study, base_plan, store.results)
    stages = [_stage(study, spec.method, names, spec.samples, X, plan, store.results)]
    if spec.sobol is not None:
        chosen = list(spec.sobol.factors) if isinstance(spec.sobol.factors, list) \
            else top_factors(stages[0], spec.sobol.factors)
        X, points = _points(study, "sobol", chosen, spec.sobol.samples)
        plan = _plan(study, points, spec.sobol.seeds or spec.seeds, store, queued)
        run_stage("sobol", plan.todo)
        stages.append(_stage(study, "sobol", chosen, spec.sobol.samples, X, plan,
                             store.results))
    return base, stages


def run(path: Path, out: Path, fmu_dir: Path, scheduler: str | None = None,
        workers: int | None = None, progress=None, stage=None, report: bool = True,
        say=None) -> dict:
    """Sample, run what ``runs.jsonl`` does not hold yet, and analyse: the screening (or
    the one Sobol' stage), then the Sobol' stage the spec asks for; write
    ``sensitivity.json``, ``sensitivity.csv`` and (``report``) ``sensitivity.md`` with its
    figures. Returns the stages, with the first stage's figures also at the top level.
    ``stage(method, runs_to_do)`` hears of each stage as it starts, ``progress(result)`` of
    each run as it ends, ``say(text)`` of what was stored but is not reused (malformed
    lines, runs made by another model or scenario), one line each (kept as ``notes``).

    ``out`` is held for the whole study (:func:`master.cosim.outlock.hold`: InputError if
    another command holds it or it cannot be written, before any run). If runs failed, the
    results are written without the indices they leave missing and :class:`StudyFailed`
    says how many and the first reason."""
    import time

    t0 = time.perf_counter()
    study = load(path)
    sweep.in_process_problem(((c.path, c.raw) for c in study.cells), study.spec.mode,
                             f"{path}: mode: in-process", "study")
    if scheduler is not None:
        sweep.scheduler_address(scheduler)    # its form checked before anything is written
        sweep.local_only(scheduler, workers)
    spec = study.spec
    out = Path(out)
    notes: list[str] = []

    def note(text: str) -> None:
        notes.append(text)
        if say:
            say(text)

    lost: dict = {}
    with outlock.hold(out, f"sensitivity {path}"):
        store = _Store.open(out / "runs.jsonl", _made_by(study, Path(fmu_dir)), note)
        with store.sink:
            base, stages = _run_stages(study, store, (fmu_dir, scheduler, workers, progress,
                                                      lost, say), stage, note)
        first = stages[0]
        summary = {"name": spec.name or Path(path).stem, "description": spec.description,
                   "method": spec.method, "seeds": spec.seeds, "mode": spec.mode,
                   "levels": spec.levels,
                   "cells": [c.label for c in study.cells],
                   "cell_axes": {c.label: {**dict(c.axes), "sensor_accuracy_um":
                                           study.sweep.sensor_um.get(c.axes)}
                                 for c in study.cells} if study.sweep else {},
                   "factors": {k: {"label": study.label(k), "range": f.range,
                                   "values": f.values, "why": f.why,
                                   "applies": list(study.applies[k])
                                   if len(study.applies[k]) < len(study.cells) else "all"}
                               for k, f in spec.factors.items()},
                   "outputs": spec.outputs,
                   "notes": notes,
                   "base": base,
                   "runs_total": base["runs"] + sum(s["runs"] for s in stages),
                   "runs_now_total": base["runs_now"] + sum(s["runs_now"] for s in stages),
                   **{k: first[k] for k in ("points", "runs", "runs_now", "runs_reused",
                                            "failed_points", "indices")},
                   "stages": stages, "redone": lost.get("redone", 0),
                   "lost_workers": lost.get("lost", []),
                   "wall_time_s": time.perf_counter() - t0}
        try:
            (out / "sensitivity.json").write_text(strict_json(summary, indent=2,
                                                               default=float) + "\n")
            write_csv(summary, out / "sensitivity.csv")
            if report:
                from . import sensitivity_report

                summary["written"] = [str(p) for p in sensitivity_report.write(summary, out)]
        except OSError as exc:
            raise MasterError(f"{out}: cannot write the results ({exc.strerror or exc}); "
                              "the runs are stored in runs.jsonl: the same command writes "
                              "them without running them again") from None
    _check_failures(path, out, summary)
    return summary


def _check_failures(path: Path, out: Path, summary: dict) -> None:
    """Raise :class:`StudyFailed` if any run of the study failed: indices over the rest
    would be taken for the study's."""
    parts = [summary["base"], *summary["stages"]]
    failed = sum(p["failed_runs"] for p in parts)
    if failed:
        reason = next(text for p in parts for text in p["failures"])
        raise StudyFailed(f"{path}: {failed} of {summary['runs_total']} runs failed, so the "
                          f"outputs at their points have no indices (first: {reason}); "
                          f"{out} holds the results without them", summary)


def write_csv(summary: dict, path: Path) -> None:
    """One row per stage, output and factor: the indices."""
    import csv

    rows = []
    for stage in summary["stages"]:
        for name, idx in stage["indices"].items():
            for factor, vals in (idx or {}).items():
                rows.append({"stage": stage["method"], "output": name, "factor": factor,
                             **vals})
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    with open(path, "w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)


__all__ = ["load", "run", "sample", "analyse", "problem", "top_factors", "SensitivitySpec",
           "StudyFailed"]
