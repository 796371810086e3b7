"""Global sensitivity of a scenario's figures to its assumptions, with SALib, on Dask.

A sensitivity file names a base scenario, the factors (any scenario key, with a uniform
range), the outputs (figures of a run's summary) and the method:

- ``morris``: Morris's elementary effects (``samples`` trajectories of D + 1 points), for
  screening many factors: mu* (the mean absolute effect) and sigma (its spread:
  non-linearity or interactions), with mu*'s bootstrap confidence interval;
- ``sobol``: Sobol' indices from Saltelli's sampling (``samples`` x (D + 2) points): the
  first-order S1 and total ST of each factor, with their bootstrap confidence intervals.

Each sample point is run ``seeds`` times (scenario seeds 0, 1, ...) and its outputs are
averaged. The runs go to Dask (:func:`master.study.sweep.execute`: a local cluster, or an
existing scheduler). Each run's result is appended to ``runs.jsonl`` as it ends, keyed by
a hash of what the run sets; a repeated command after an interruption runs only what is
missing. A run that fails is recorded with its reason; its sample point is then left out
of the indices (SALib needs every point), which the results say.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from master.cosim import scenario
from master.cosim.errors import ScenarioError

from . import sweep


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FactorSpec(_Strict):
    range: tuple[float, float]


class SensitivitySpec(_Strict):
    name: str | None = None
    description: str | None = None
    scenario: str
    method: Literal["morris", "sobol"] = "morris"
    samples: int = Field(default=10, ge=2, le=100_000)
    seeds: int = Field(default=1, ge=1, le=100)
    seed: int = Field(default=0, ge=0, le=2 ** 31 - 1)     # the sampling's
    levels: int = Field(default=4, ge=2, le=20)             # Morris's grid
    mode: Literal["fmu", "in-process"] = "in-process"
    factors: dict[str, FactorSpec] = Field(min_length=1)
    outputs: list[str] = Field(min_length=1)


@dataclass(frozen=True)
class Study:
    spec: SensitivitySpec
    base: dict                    # the base scenario as a dict
    base_path: Path
    base_scenario: scenario.Scenario
    integers: frozenset           # the factors whose key takes an integer

    def point_raw(self, point: dict, seed: int = 0) -> dict:
        """The base scenario with the factors set to ``point`` and the scenario seed."""
        import copy

        raw = copy.deepcopy(self.base)
        for key, value in point.items():
            sweep._set_path(raw, key, int(round(value)) if key in self.integers
                            else float(value))
        raw["seed"] = seed
        return raw


def _integer_keys(sc: scenario.Scenario, keys) -> frozenset:
    """The keys that take an integer: a component's Integer variable, or a top-level
    integer field of the scenario (its seed), read from the declarations, not guessed."""
    out = set()
    for key in keys:
        parts = key.split(".")
        if len(parts) == 4 and parts[0] == "components" and parts[2] == "parameters":
            comp = next((c for c in sc.components if c.name == parts[1]), None)
            var = comp.variables.get(parts[3]) if comp else None
            if var is not None and var.type == "Integer":
                out.add(key)
        elif len(parts) == 1:
            field = scenario.ScenarioSpec.model_fields.get(key)
            if field is not None and field.annotation is int:
                out.add(key)
    return frozenset(out)


def load(path: Path) -> Study:
    """The checked study: its spec, its base scenario (as a dict and resolved) and which
    factors take integers; every factor is checked by resolving the base scenario at the
    factors' low and high ends."""
    path = Path(path)
    raw = scenario.read_yaml(path, "sensitivity")
    try:
        spec = SensitivitySpec.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(scenario.validation_problems(exc, str(path), (),
                                                         SensitivitySpec)) from None
    problems = []
    for key, f in spec.factors.items():
        lo, hi = f.range
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            problems.append(f"{path}: factors.{key}.range: expected [low, high] with "
                            f"low < high instead of {list(f.range)}")
    base_path = (path.parent / spec.scenario).resolve()
    try:
        base = scenario.read_raw(base_path)
    except ScenarioError as exc:
        raise ScenarioError([f"{path}: scenario: {p}" for p in exc.problems]) from None
    fields = scenario.ScenarioSpec.model_fields
    for key in spec.factors:
        head = key.split(".", 1)[0]
        if head not in fields:
            problems.append(f"{path}: factors.{key}: {head!r} is not a scenario key"
                            f"{scenario._close(head, fields)}")
    if problems:
        raise ScenarioError(problems)
    try:
        resolved = scenario.from_dict(base, base_path)
    except ScenarioError as exc:
        raise ScenarioError([f"{path}: scenario: {p}" for p in exc.problems]) from None
    study = Study(spec, base, base_path, resolved, _integer_keys(resolved, spec.factors))
    for end in (0, 1):
        point = {k: f.range[end] for k, f in spec.factors.items()}
        try:
            scenario.from_dict(study.point_raw(point), base_path)
        except ScenarioError as exc:
            which = "low" if end == 0 else "high"
            raise ScenarioError([f"{path}: factors at their {which} ends: {p}"
                                 for p in exc.problems]) from None
    return study


def problem(spec: SensitivitySpec) -> dict:
    return {"num_vars": len(spec.factors), "names": list(spec.factors),
            "bounds": [list(f.range) for f in spec.factors.values()]}


def sample(spec: SensitivitySpec) -> np.ndarray:
    """The sample points (rows: points, columns: factors)."""
    prob = problem(spec)
    if spec.method == "morris":
        from SALib.sample import morris

        return morris.sample(prob, spec.samples, num_levels=spec.levels, seed=spec.seed)
    from SALib.sample import sobol

    return sobol.sample(prob, spec.samples, calc_second_order=False, seed=spec.seed)


def run_key(point: dict, seed: int) -> str:
    """What identifies a run in ``runs.jsonl``: a hash of the values it sets."""
    text = json.dumps({"point": {k: repr(v) for k, v in sorted(point.items())}, "seed": seed},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def output(result: dict, name: str):
    """An output of a run: a summary figure (``static_error_um``), or ``final.C.V``, the
    last recorded value of component C's variable V."""
    if name.startswith("final."):
        return (result.get("final_values") or {}).get(name[len("final."):])
    return result.get(name)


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


def run(path: Path, out: Path, fmu_dir: Path, scheduler: str | None = None,
        workers: int | None = None, progress=None) -> dict:
    """Sample, run what ``runs.jsonl`` does not hold yet, and analyse; returns the
    indices by output (and how many runs were done now, reused and failed)."""
    study = load(path)
    spec, base_path = study.spec, study.base_path
    points = sample(spec)
    names = list(spec.factors)
    out.mkdir(parents=True, exist_ok=True)
    store = out / "runs.jsonl"
    done = _read_done(store)
    todo, keys = [], []
    for i, row in enumerate(points):
        point = dict(zip(names, (float(v) for v in row)))
        for seed in range(spec.seeds):
            key = run_key(point, seed)
            keys.append((i, key))
            if key not in done:
                todo.append((key, sweep.Run((("point", str(i)),), seed,
                                            study.point_raw(point, seed),
                                            str(base_path))))
    fresh = 0
    if todo:
        sw = sweep.Sweep(Path(path), spec.name or Path(path).stem, {}, [r for _, r in todo],
                         [], {}, spec.mode, [], spec.seeds)
        with open(store, "a") as f:
            def keep(i, result):
                nonlocal fresh
                item = {"key": todo[i][0],
                        "result": {"completed": result.get("completed"),
                                   "reason": result.get("reason"),
                                   **{o: output(result, o) for o in spec.outputs}}}
                f.write(json.dumps(item) + "\n")
                f.flush()
                done[todo[i][0]] = item["result"]
                fresh += 1
            sweep.execute(sw, fmu_dir, scheduler, workers, progress, spec.mode, done=keep)
    # each point's outputs, averaged over its seeds; a point with a failed run is left out
    Y = {o: np.full(len(points), np.nan) for o in spec.outputs}
    failed = []
    for i in range(len(points)):
        results = [done[k] for j, k in keys if j == i]
        if not all(r.get("completed") for r in results):
            failed.append(i)
            continue
        for o in spec.outputs:
            vals = [r.get(o) for r in results]
            if all(isinstance(v, (int, float)) for v in vals):
                Y[o][i] = float(np.mean(vals))
    indices = {o: analyse(spec, points, Y[o]) for o in spec.outputs}
    summary = {"name": spec.name or Path(path).stem, "method": spec.method,
               "factors": names, "points": len(points), "runs": len(keys),
               "runs_now": fresh, "runs_reused": len(keys) - fresh,
               "failed_points": failed, "indices": indices}
    (out / "sensitivity.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    write_csv(summary, out / "sensitivity.csv")
    return summary


def analyse(spec: SensitivitySpec, X: np.ndarray, y: np.ndarray) -> dict | None:
    """SALib's indices of one output, or None if a point is missing (SALib needs all)."""
    if not np.all(np.isfinite(y)):
        return None
    prob = problem(spec)
    if spec.method == "morris":
        from SALib.analyze import morris

        r = morris.analyze(prob, X, y, num_levels=spec.levels, seed=spec.seed)
        return {n: {"mu_star": float(r["mu_star"][k]), "sigma": float(r["sigma"][k]),
                    "mu_star_conf": float(r["mu_star_conf"][k])}
                for k, n in enumerate(prob["names"])}
    from SALib.analyze import sobol

    r = sobol.analyze(prob, y, calc_second_order=False, seed=spec.seed)
    return {n: {"S1": float(r["S1"][k]), "S1_conf": float(r["S1_conf"][k]),
                "ST": float(r["ST"][k]), "ST_conf": float(r["ST_conf"][k])}
            for k, n in enumerate(prob["names"])}


def write_csv(summary: dict, path: Path) -> None:
    import csv

    rows = []
    for output, idx in summary["indices"].items():
        for factor, vals in (idx or {}).items():
            rows.append({"output": output, "factor": factor, **vals})
    with open(path, "w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


__all__ = ["load", "run", "sample", "analyse", "problem", "SensitivitySpec"]
