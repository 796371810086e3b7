"""Sweeps: a grid of scenario variations, several seeds per cell, run on Dask.

A sweep file names a base scenario per cell (a template filled with the grid's values),
the grid's axes, and for each axis value the scenario keys it sets (dotted paths such as
``components.camera.parameters.sigma``). Every cell and seed is built and checked before
anything runs; a key whose component is absent from a cell's scenario is skipped for that
cell (the vision scenarios have no encoders), but a key that matches no component of any
cell, or no scenario key at all, is an error.

Each run is seeded by its seed number (the scenario's ``seed``), so a rerun gives the same
numbers, and every cell sees the same identification draws and noise streams for a given
seed (common random numbers across controllers).
"""
from __future__ import annotations

import copy
import csv
import itertools
import math
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from master.cosim import kinds, scenario
from master.cosim.errors import ScenarioError
from master.study.metrics import METRICS


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FigureSpec(_Strict):
    name: str
    kind: str = Field(pattern="^(paths|z_error)$")
    title: str | None = None
    cells: dict[str, str | list[str]] | None = None     # pick runs from the grid (seed 0)
    scenarios: list[str] | None = None                   # or run these files (seed 0)


class SweepSpec(_Strict):
    name: str | None = None
    description: str | None = None
    seeds: int = Field(default=3, ge=1)
    scenario: str
    grid: dict[str, list[str] | dict[str, dict[str, Any]]]
    set: dict[str, Any] = Field(default_factory=dict)
    mode: str = Field(default="fmu", pattern="^(fmu|in-process)$")
    figures: list[FigureSpec] = Field(default_factory=list)


@dataclass(frozen=True)
class Run:
    cell: tuple[tuple[str, str], ...]       # (axis, value) pairs
    seed: int
    raw: dict = field(compare=False)
    path: str = ""                          # the cell's base scenario file


@dataclass
class Sweep:
    path: Path
    name: str
    axes: dict[str, list[str]]
    runs: list[Run]
    cells: list[tuple[tuple[str, str], ...]]
    sensor_um: dict[tuple, float | None]
    mode: str
    figures: list[FigureSpec]
    seeds: int
    #: each base scenario file's first cell, resolved (what its runs assume)
    scenarios: dict[str, scenario.Scenario] = field(default_factory=dict)
    #: the (component kind, flavour) pairs any cell uses (the FMUs to build before the runs)
    kinds: frozenset = frozenset()


def _set_path(raw: dict, dotted: str, value) -> None:
    keys = dotted.split(".")
    node = raw
    for k in keys[:-1]:
        nxt = node.get(k)
        if not isinstance(nxt, dict):
            nxt = {}
            node[k] = nxt
        node = nxt
    node[keys[-1]] = value


def load(path: str | Path, seeds: int | None = None) -> Sweep:
    """Read and check a sweep file; every cell's scenario is checked, nothing is run."""
    path = Path(path)
    where = str(path)
    raw = scenario.read_yaml(path, "sweep")
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"])
            if err["type"] == "extra_forbidden":
                key = str(err["loc"][-1])
                problems.append(f"{where}: {loc}: unknown key"
                                f"{scenario._close(key, SweepSpec.model_fields)}")
            elif err["type"] == "missing":
                problems.append(f"{where}: {loc}: required key is missing")
            else:
                problems.append(f"{where}: {loc}: {err['msg']}")
        raise ScenarioError(problems) from None
    problems: list[str] = []
    if not spec.grid or any(len(v) == 0 for v in spec.grid.values()):
        raise ScenarioError(f"{where}: grid: expected at least one axis with at least one value")
    axes: dict[str, list[str]] = {}
    overrides: dict[tuple[str, str], dict] = {}
    for axis, values in spec.grid.items():
        if isinstance(values, list):
            axes[axis] = [str(v) for v in values]
            for v in values:
                overrides[(axis, str(v))] = {}
        else:
            axes[axis] = list(values)
            for v, sets in values.items():
                overrides[(axis, v)] = dict(sets or {})
    if "controller" in axes:
        controllers = kinds.with_role("controller")      # from the kinds' metadata
        for c in axes["controller"]:
            if c not in controllers:
                problems.append(f"{where}: grid.controller: unknown controller {c!r}"
                                f"{scenario._close(c, controllers)}; expected one of "
                                f"{', '.join(controllers)}")
    fields = set(scenario.ScenarioSpec.model_fields)
    every_key = [(f"set.{k}", k) for k in spec.set] + \
        [(f"grid.{a}.{v}.{k}", k) for (a, v), d in overrides.items() for k in d]
    for loc, key in every_key:
        head = key.split(".", 1)[0]
        if head not in fields:
            problems.append(f"{where}: {loc}: {head!r} is not a scenario key"
                            f"{scenario._close(head, fields)}")
    template_names = set(re.findall(r"\{(\w+)\}", spec.scenario))
    for name in template_names - set(axes):
        problems.append(f"{where}: scenario: {{{name}}} is not a grid axis"
                        f"{scenario._close(name, axes)}")
    if problems:
        raise ScenarioError(problems)

    n_seeds = seeds or spec.seeds
    cells = [tuple(zip(axes, combo)) for combo in itertools.product(*axes.values())]
    runs: list[Run] = []
    sensor_um: dict[tuple, float | None] = {}
    matched: set[str] = set()
    bases: dict[Path, dict] = {}
    first_cells: dict[str, scenario.Scenario] = {}
    used: set[str] = set()
    for cell in cells:
        label = ", ".join(f"{a}={v}" for a, v in cell)
        base_path = (path.parent / spec.scenario.format(**dict(cell))).resolve()
        try:
            if base_path not in bases:
                bases[base_path] = scenario.read_raw(base_path)
        except ScenarioError as exc:
            problems.extend(f"{where}: cell {label}: {p}" for p in exc.problems)
            continue
        base = bases[base_path]
        cell_raw = copy.deepcopy(base)
        comps = set(base.get("components", {}))
        sets = [(k, v) for k, v in spec.set.items()] + \
            [(k, v) for a, val in cell for k, v in overrides[(a, val)].items()]
        for key, value in sets:
            parts = key.split(".")
            if parts[0] == "components" and len(parts) > 1:
                if parts[1] not in comps:
                    continue
                matched.add(key)
            _set_path(cell_raw, key, value)
        try:
            sc = scenario.from_dict(cell_raw, base_path)
        except ScenarioError as exc:
            problems.extend(f"{where}: cell {label}: {p}" for p in exc.problems)
            continue
        sensor_um[cell] = sensor_accuracy_um(sc)
        first_cells.setdefault(str(base_path), sc)
        used.update((c.kind, c.flavour) for c in sc.components if c.kind)
        for seed in range(n_seeds):
            r = copy.deepcopy(cell_raw)
            r["seed"] = seed
            runs.append(Run(cell, seed, r, str(base_path)))
    for loc, key in every_key:
        if key.startswith("components.") and key not in matched and not problems:
            comp = key.split(".")[1]
            problems.append(f"{where}: {loc}: no cell's scenario has a component {comp!r}")
    if problems:
        raise ScenarioError(problems)
    return Sweep(path, spec.name or path.stem, axes, runs, cells, sensor_um, spec.mode,
                 list(spec.figures), n_seeds, first_cells, frozenset(used))


def sensor_accuracy_um(sc: scenario.Scenario) -> float | None:
    """Accuracy (um) of the sensor that feeds the controller: the parameter its component
    kind names as its accuracy (:attr:`master.cosim.kinds.Kind.accuracy`: the camera's
    noise sigma, the encoders' resolution)."""
    if sc.controller is None:
        return None
    feeders = {c.src for c in sc.connections if c.dst == sc.controller}
    for comp in sc.components:
        param = kinds.get(comp.kind).accuracy if comp.kind else None
        if comp.name in feeders and param:
            return float(comp.value(param)) * 1e6
    return None


# ------------------------------------------------------------------------------------------
def run_one(raw: dict, path: str, mode: str, fmu_dir: str) -> dict:
    """One run, as a Dask task: the scenario's summary, or the reason it failed."""
    from master.cosim.pipeline import simulate
    from master.study import metrics

    sc = scenario.from_dict(raw, Path(path))
    t0 = time.perf_counter()
    try:
        # a worker runs many: the compiled loop's and numba's loading are paid once
        res = simulate(sc, mode, Path(fmu_dir), many=True)
    except Exception as exc:  # a run that fails is recorded, the sweep goes on
        return {"completed": False, "reason": f"{type(exc).__name__}: {exc}",
                "run_wall_s": time.perf_counter() - t0}
    out = metrics.summary(res)
    out["run_wall_s"] = time.perf_counter() - t0
    return out


#: the most runs a Dask task carries (see :func:`execute`)
BATCH = 16


def run_batch(items, mode: str, fmu_dir: str) -> list[dict]:
    """Several runs as one Dask task: (raw, path) pairs, each as :func:`run_one`."""
    return [run_one(raw, path, mode, fmu_dir) for raw, path in items]


def execute(sw: Sweep, fmu_dir: Path, scheduler: str | None = None,
            workers: int | None = None, progress=None, mode: str | None = None,
            done=None, clock: dict | None = None) -> list[dict]:
    """Run every run of the sweep on Dask; returns one row per run, in the sweep's order.
    ``progress(result)`` and ``done(index, result)`` hear of each run as it ends;
    ``clock`` gets ``cluster_s`` (starting or reaching the cluster), ``runs_s`` (from
    the first submission to the last result) and ``ends`` (when each result came)."""
    import dask
    from dask.distributed import Client, LocalCluster, as_completed

    mode = mode or sw.mode
    # the workers' sampling profiler, event-loop tick and system monitor interrupt our
    # pure-Python stepping loops (a run took 97 ms with them, 76 ms without, against 63 ms
    # outside Dask, measured here); we use none of their output
    dask.config.set({"distributed.worker.profile.enabled": False,
                     "distributed.admin.tick.interval": "1s",
                     "distributed.admin.system-monitor.interval": "5s"})
    import tempfile

    t_start = time.perf_counter()
    cluster = None
    scratch = tempfile.TemporaryDirectory(prefix="dask-")   # Dask's scratch space, removed
    dask.config.set({"temporary-directory": scratch.name})
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            scratch.cleanup()
            raise ScenarioError(f"--scheduler {scheduler}: cannot reach it "
                                f"({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=50,
                               local_directory=scratch.name)
        client = Client(cluster)
    t_ready = time.perf_counter()
    try:
        # runs go in batches, so that the scheduler's cost per task (about a millisecond,
        # on the same two cores) is paid per batch: several batches per worker keep the
        # load balanced, and a batch is at most BATCH runs so that results come often
        n_workers = len(client.scheduler_info().get("workers", {})) or 1
        size = max(1, min(BATCH, len(sw.runs) // (8 * n_workers)))
        batches = [list(range(i, min(i + size, len(sw.runs))))
                   for i in range(0, len(sw.runs), size)]
        futures = [client.submit(run_batch, [(sw.runs[i].raw, sw.runs[i].path) for i in b],
                                 mode, str(fmu_dir), pure=False) for b in batches]
        index = {f.key: b for f, b in zip(futures, batches)}
        out: list[dict | None] = [None] * len(sw.runs)
        for fut in as_completed(futures):
            mine = index[fut.key]
            try:
                results = fut.result()
            except Exception as exc:
                results = [{"completed": False, "reason": f"{type(exc).__name__}: {exc}"}] \
                    * len(mine)
            if clock is not None:
                clock.setdefault("ends", []).extend([time.perf_counter()] * len(mine))
            for i, res in zip(mine, results):
                out[i] = res
                if progress:
                    progress(res)
                if done:
                    done(i, res)
        if clock is not None:
            clock["cluster_s"] = t_ready - t_start
            clock["runs_s"] = time.perf_counter() - t_ready
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        scratch.cleanup()
    rows = []
    for run, res in zip(sw.runs, out):
        rows.append({**dict(run.cell), "seed": run.seed,
                     "sensor_accuracy_um": sw.sensor_um.get(run.cell), **res})
    return rows


def _ci95(values: np.ndarray) -> float | None:
    n = len(values)
    if n < 2:
        return None
    from scipy.special import stdtrit    # Student's t quantile (scipy.stats: 1.8 s to import)

    return float(stdtrit(n - 1, 0.975) * np.std(values, ddof=1) / math.sqrt(n))


#: (summary key, table column) of the figures a sweep's table averages over the seeds:
#: every accuracy figure of a run but its maximum, ``static_error_um`` as ``static_um``
TABLE_METRICS = tuple((m, m.replace("_error_um", "_um")) for m in METRICS
                      if m != "max_error_um")


def table(sw: Sweep, rows: list[dict]) -> list[dict]:
    """One row per cell: mean and 95 % confidence half-width (``*_ci95``, Student t) over
    its completed seeds of each of :data:`TABLE_METRICS`.

    Columns: trajectory, controller, sensor_accuracy_um (the ``sensor`` axis becomes the
    accuracy of the sensor feeding the controller), the other axes, then the statistics.
    """
    first = [a for a in ("trajectory", "controller") if a in sw.axes]
    rest = [a for a in sw.axes if a not in first and a != "sensor"]
    axes = list(sw.axes)
    out = []
    for cell in sw.cells:
        mine = [r for r in rows if tuple((a, r[a]) for a in axes) == cell]
        done = [r for r in mine if r.get("completed")]
        failed = [r for r in mine if not r.get("completed")]
        values = dict(cell)

        stats = {}
        for metric, col in TABLE_METRICS:
            vals = np.array([r[metric] for r in done if r.get(metric) is not None], float)
            stats[col] = float(vals.mean()) if len(vals) else None
            stats[f"{col}_ci95"] = _ci95(vals) if len(vals) else None
        out.append({**{a: values[a] for a in first},
                    "sensor_accuracy_um": sw.sensor_um.get(cell),
                    **{a: values[a] for a in rest},
                    **stats, "n_seeds": len(done), "n_failed": len(failed),
                    "failure": failed[0].get("reason", "") if failed else ""})
    return out


def write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def read_csv(path: Path) -> list[dict]:
    """table.csv back as dicts with numbers where numbers were written."""
    def conv(v: str):
        if v == "":
            return None
        try:
            f = float(v)
            return int(f) if f.is_integer() and "." not in v and "e" not in v else f
        except ValueError:
            return v

    with open(path) as f:
        return [{k: conv(v) for k, v in row.items()} for row in csv.DictReader(f)]


__all__ = ["load", "execute", "table", "write_csv", "read_csv", "Sweep", "Run"]
