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
outputs are averaged over them. The runs go to Dask (:func:`master.study.sweep.execute`:
a local cluster, or an existing scheduler). Each run's result is appended to
``runs.jsonl`` as it ends, keyed by a hash of its cell and of the values it sets; a
repeated command after an interruption runs only what is missing. A run that fails is
recorded with its reason; an output of a point with a failed run is missing, and SALib
needs every point, so that output has no indices, which the results say.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from master.cosim import scenario
from master.cosim.errors import ScenarioError

from . import findings as paper_findings
from . import sweep
from .metrics import METRICS


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FactorSpec(_Strict):
    range: tuple[float, float] | None = None
    values: list[float | str] | None = Field(default=None, min_length=2)
    label: str | None = None          # a short name for tables and figures
    why: str | None = None            # the range's justification (printed in the report)

    @model_validator(mode="after")
    def _one_of(self):
        if (self.range is None) == (self.values is None):
            raise ValueError("give either range: [low, high] or values: [a, b, ...]")
        return self


class SobolStage(_Strict):
    factors: int | list[str]
    samples: int = Field(ge=2, le=100_000)
    seeds: int | None = Field(default=None, ge=1, le=100)    # default: the study's


class SensitivitySpec(_Strict):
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
    def base_scenario(self) -> scenario.Scenario:
        return self.cells[0].scenario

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
                sweep._set_path(raw, key, self.value(key, x))
        raw["seed"] = seed
        return raw

    def label(self, key: str) -> str:
        return self.spec.factors[key].label or key.rsplit(".", 1)[-1]


def _integer_keys(cells, keys) -> frozenset:
    """The keys that take an integer: a component's Integer variable, or a top-level
    integer field of the scenario (its seed), read from the declarations, not guessed."""
    out = set()
    for key in keys:
        parts = key.split(".")
        if len(parts) == 4 and parts[0] == "components" and parts[2] == "parameters":
            for cell in cells:
                comp = next((c for c in cell.scenario.components if c.name == parts[1]), None)
                var = comp.variables.get(parts[3]) if comp else None
                if var is not None and var.type == "Integer":
                    out.add(key)
        elif len(parts) == 1:
            fld = scenario.ScenarioSpec.model_fields.get(key)
            if fld is not None and fld.annotation is int:
                out.add(key)
    return frozenset(out)


def _sweep_cells(spec: SensitivitySpec, path: Path) -> tuple[list[Cell], sweep.Sweep]:
    where = str(path)
    sw = sweep.load((path.parent / spec.sweep).resolve(), seeds=1)
    problems = []
    for axis, want in spec.cells.items():
        values = [want] if isinstance(want, str) else list(want)
        if axis not in sw.axes:
            problems.append(f"{where}: cells.{axis}: not an axis of {spec.sweep}"
                            f"{scenario._close(axis, sw.axes)}; its axes: "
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
        if f.range is not None:
            lo, hi = f.range
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                problems.append(f"{where}: factors.{key}.range: expected [low, high] with "
                                f"low < high instead of {list(f.range)}")
    fields = scenario.ScenarioSpec.model_fields
    for key in spec.factors:
        head = key.split(".", 1)[0]
        if head not in fields:
            problems.append(f"{where}: factors.{key}: {head!r} is not a scenario key"
                            f"{scenario._close(head, fields)}")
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
        base_path = (path.parent / spec.scenario).resolve()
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
                                f"{scenario._close(key, spec.factors)}")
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
    """What identifies a run in ``runs.jsonl``: a hash of its cell and the values it sets."""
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


def _read_done(store: Path) -> dict:
    done = {}
    if store.is_file():
        for line in store.read_text().splitlines():
            try:
                item = json.loads(line)
                done[item["key"]] = item["result"]
            except (ValueError, KeyError, TypeError):
                continue                  # a line cut by a kill: that run is redone
    return done


def _kept(result: dict, outputs) -> dict:
    """What runs.jsonl keeps of a run: its outcome, the outputs asked for and every
    accuracy figure (the findings read them)."""
    keep = {"completed": result.get("completed"), "reason": result.get("reason"),
            "run_wall_s": result.get("run_wall_s")}
    keep.update({m: result.get(m) for m in METRICS})
    keep.update({o: output(result, o) for o in outputs})
    return keep


def _execute(study: Study, todo, store: Path, done: dict, fmu_dir, scheduler, workers,
             progress) -> int:
    """Run ``todo`` ((key, cell, raw) triples) on Dask, appending each to ``store``."""
    if not todo:
        return 0
    spec = study.spec
    runs = [sweep.Run(cell.axes or (("point", "0"),), 0, raw, str(cell.path))
            for _, cell, raw in todo]
    sw = sweep.Sweep(study.path, spec.name or study.path.stem, {}, runs, [], {}, spec.mode,
                     [], spec.seeds)
    fresh = 0
    with open(store, "a") as f:
        def keep(i, result):
            nonlocal fresh
            item = {"key": todo[i][0], "result": _kept(result, spec.outputs)}
            f.write(json.dumps(item) + "\n")
            f.flush()
            done[todo[i][0]] = item["result"]
            fresh += 1
        sweep.execute(sw, fmu_dir, scheduler, workers, progress, spec.mode, done=keep)
    return fresh


def _run_points(study: Study, points: list[dict], seeds: int, method: str, store: Path,
                done: dict, fmu_dir, scheduler, workers, progress, announce=None):
    """Run every cell at every point (factor -> sample coordinate; {} is the scenarios'
    own values) with seeds 0 .. ``seeds`` - 1, what ``done`` does not hold yet; returns
    the outputs by name (an array over the points, nan where a run failed, the findings
    as 1.0 / 0.0), their statements, the failures ((point, sentence) pairs) and how many
    runs were run now."""
    spec = study.spec
    todo, keys, queued = [], {}, set()
    for i, point in enumerate(points):
        for cell in study.cells:
            for seed in range(seeds):
                key = run_key({k: study.value(k, x) for k, x in point.items()
                               if cell.label in study.applies[k]}, seed, cell.label)
                keys[(i, cell.label, seed)] = key
                # a key repeats where a factor that moved does not apply: run it once
                if key not in done and key not in queued:
                    queued.add(key)
                    todo.append((key, cell, study.point_raw(cell, point, seed)))
    if announce:
        announce(method, len(todo))
    fresh = _execute(study, todo, store, done, fmu_dir, scheduler, workers, progress)

    Y: dict[str, np.ndarray] = {}
    failures: list[tuple[int, str]] = []
    for cell in study.cells:
        for o in spec.outputs:
            Y[output_name(cell.label, o)] = np.full(len(points), np.nan)
    for i in range(len(points)):
        for cell in study.cells:
            results = [done[keys[(i, cell.label, s)]] for s in range(seeds)]
            bad = [r for r in results if not r.get("completed")]
            if bad:
                failures.append((i, f"{cell.label or 'run'} at point {i}: "
                                    f"{bad[0].get('reason')}"))
                continue
            for o in spec.outputs:
                vals = [r.get(o) for r in results]      # as runs.jsonl keeps them
                if all(isinstance(v, (int, float)) for v in vals):
                    Y[output_name(cell.label, o)][i] = float(np.mean(vals))
    verdicts = _findings(study, len(points), keys, done, seeds) if spec.findings else {}
    statements = {}
    for name, (statement, holds) in verdicts.items():
        Y[name] = holds
        statements[name] = statement
    return Y, statements, failures, fresh, len(keys)


def _base(study: Study, seeds: int, *args) -> dict:
    """The cells at the scenarios' own values (no factor set): the study's numbers where
    the assumptions are the scenarios', and whether each finding holds there."""
    Y, statements, failures, fresh, n = _run_points(study, [{}], seeds, "base", *args)
    return {"seeds": seeds, "runs": n, "runs_now": fresh,
            "failures": [text for _, text in failures],
            "values": {o: (None if not np.isfinite(y[0]) else float(y[0]))
                       for o, y in Y.items() if o not in statements},
            "findings": {o: (None if not np.isfinite(Y[o][0]) else bool(Y[o][0]))
                         for o in statements}}


def _stage(study: Study, method: str, names: list[str], samples: int, seeds: int,
           *args) -> dict:
    """One stage (a Morris screening or a Sobol' analysis over ``names``, each point run
    with scenario seeds 0 .. ``seeds`` - 1): sample, run what is not done, and analyse
    every output."""
    spec = study.spec
    X = sample(spec, method, names, samples)
    points = [dict(zip(names, (float(v) for v in row))) for row in X]
    Y, statements, failures, fresh, n = _run_points(study, points, seeds, method, *args)
    verdicts = {name: (statements[name], Y[name]) for name in statements}
    prob = problem(spec, names)
    indices = {o: analyse(method, prob, X, y, spec) for o, y in Y.items()}
    spread = {o: _spread(y) for o, y in Y.items() if not o.startswith("finding ")}
    found = {name: {"statement": statement, "holds_fraction": _fraction(holds),
                    "points": int(np.isfinite(holds).sum())}
             for name, (statement, holds) in verdicts.items()}
    return {"method": method, "factors": names, "samples": samples, "seeds": seeds,
            "points": len(X), "runs": n, "runs_now": fresh, "runs_reused": n - fresh,
            "failed_runs": len(failures), "failures": [text for _, text in failures[:20]],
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
    (seeds averaged as the sweep's table does): name -> (statement, 1.0 / 0.0 / nan)."""
    sw = study.sweep
    out: dict[str, tuple[str, np.ndarray]] = {}
    for i in range(n_points):
        rows = []
        for cell in study.cells:
            for s in range(seeds):
                rows.append({**dict(cell.axes), **done[keys[(i, cell.label, s)]]})
        for f in paper_findings.evaluate(sweep.table(sw, rows)):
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


def run(path: Path, out: Path, fmu_dir: Path, scheduler: str | None = None,
        workers: int | None = None, progress=None, stage=None, report: bool = True) -> dict:
    """Sample, run what ``runs.jsonl`` does not hold yet, and analyse: the screening (or
    the one Sobol' stage), then the Sobol' stage the spec asks for; write
    ``sensitivity.json``, ``sensitivity.csv`` and (``report``) ``sensitivity.md`` with its
    figures. Returns the stages, with the first stage's figures also at the top level.
    ``stage(method, runs_to_do)`` hears of each stage as it starts, ``progress(result)`` of
    each run as it ends."""
    import time

    t0 = time.perf_counter()
    study = load(path)
    spec = study.spec
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / "runs.jsonl"
    done = _read_done(store)
    names = list(spec.factors)
    args = (store, done, fmu_dir, scheduler, workers, progress, stage)
    base = _base(study, spec.seeds, *args)
    stages = [_stage(study, spec.method, names, spec.samples, spec.seeds, *args)]
    if spec.sobol is not None:
        chosen = spec.sobol.factors if isinstance(spec.sobol.factors, list) \
            else top_factors(stages[0], spec.sobol.factors)
        stages.append(_stage(study, "sobol", list(chosen), spec.sobol.samples,
                             spec.sobol.seeds or spec.seeds, *args))
    first = stages[0]
    summary = {"name": spec.name or Path(path).stem, "description": spec.description,
               "method": spec.method, "seeds": spec.seeds, "mode": spec.mode,
               "levels": spec.levels,
               "cells": [c.label for c in study.cells],
               "cell_axes": {c.label: {**dict(c.axes), "sensor_accuracy_um":
                                       study.sweep.sensor_um.get(c.axes)}
                             for c in study.cells} if study.sweep else {},
               "factors": {k: {"label": study.label(k), "range": f.range, "values": f.values,
                               "why": f.why, "applies": list(study.applies[k])
                               if len(study.applies[k]) < len(study.cells) else "all"}
                           for k, f in spec.factors.items()},
               "outputs": spec.outputs,
               "base": base,
               "runs_total": base["runs"] + sum(s["runs"] for s in stages),
               "runs_now_total": base["runs_now"] + sum(s["runs_now"] for s in stages),
               **{k: first[k] for k in ("points", "runs", "runs_now", "runs_reused",
                                        "failed_points", "indices")},
               "stages": stages, "wall_time_s": time.perf_counter() - t0}
    (out / "sensitivity.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    write_csv(summary, out / "sensitivity.csv")
    if report:
        from . import sensitivity_report

        summary["written"] = [str(p) for p in sensitivity_report.write(summary, out)]
    return summary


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


__all__ = ["load", "run", "sample", "analyse", "problem", "top_factors", "SensitivitySpec"]
