"""The Python API: scenarios and sweeps from a notebook or a script, without the CLI.

    from master import api

    run = api.run("scenarios/square.yaml",
                  {"components.camera.parameters.sigma": 50e-6})
    run.summary["static_error_um"]        # the figures of summary.json
    run["plant.x"]                        # one recorded column, a numpy array
    run.time                              # the time column
    df = run.to_dataframe()               # pandas, if it is installed

    table = api.sweep("scenarios/paper_tables.yaml", seeds=2)   # rows of table.csv

A scenario is a file or a dict (the YAML's content); ``overrides`` lay dotted keys over
it as a sweep's grid does. Every run goes through the same pipeline as the CLI
(:func:`master.cosim.pipeline.run_to_files`), so a run here gives the numbers ``python -m master
run`` gives. A scenario that is wrong (a file, a dict, ``overrides``, ``where``) raises
:class:`master.cosim.errors.ScenarioError` (its ``problems`` name the file and the key, or
the argument); another argument that is wrong (``mode``, ``out``, ``seeds``, ...) raises its
base, :class:`master.cosim.errors.InputError`, naming the argument, before anything runs. A
component that fails does not raise: the run says so (``completed``, ``reason``) and keeps
the rows up to the failure.
"""
from __future__ import annotations

import contextlib
import numbers
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from master.cosim import outlock
from master.cosim import results as _results
from master.cosim import scenario as _scenario
from master.cosim.engine import RunResult
from master.cosim.errors import (InputError, MasterError, ResultsError, RunError,
                                  ScenarioError, quoted)
from master.study import MAX_SEEDS, MAX_WORKERS

__all__ = ["read", "load", "run", "sweep", "Run", "MasterError", "InputError", "ResultsError",
           "RunError", "ScenarioError"]


#: the modes a run takes (master.cosim.pipeline.simulate's); the CLI's --mode
MODES = ("fmu", "in-process")


def _path(value, name: str, what: str = "a path", error=InputError) -> Path:
    """An argument that names a file or a folder, as a Path; ``error`` naming the argument
    if it is not a str or an os.PathLike."""
    if isinstance(value, (str, os.PathLike)):
        return Path(value)
    raise error(f"{name}: expected {what} (a str or a pathlib.Path) instead of "
                f"{quoted(value)}")


def _folder(value, name: str) -> Path:
    """An argument that names a folder (it may not exist yet); InputError naming it if it
    is not a path or names something else."""
    path = _path(value, name)
    if path.exists() and not path.is_dir():
        raise InputError(f"{name}: {path} is not a folder")
    return path


def _choice(value, name: str, choices: tuple[str, ...]) -> str:
    """An argument that takes one of a fixed set of values; InputError naming it if not."""
    if isinstance(value, str) and value in choices:
        return value
    expected = ", ".join(map(repr, choices[:-1])) + f" or {choices[-1]!r}"
    raise InputError(f"{name}: expected {expected} instead of {quoted(value)}")


def _whole(value, name: str, low: int, high: int) -> int:
    """An argument that is a whole number in [low, high] (a Boolean is not one);
    InputError naming it if not."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool) \
            and low <= value <= high:
        return int(value)
    raise InputError(f"{name}: expected a whole number from {low} to {high} instead of "
                     f"{quoted(value)}")


def _overrides(overrides) -> dict:
    """``overrides`` checked: a dict of dotted keys (text) whose values form a tree;
    ScenarioError naming the argument otherwise."""
    if overrides is None:
        return {}
    if not isinstance(overrides, dict):
        raise ScenarioError("overrides: expected a dict of dotted keys and values "
                            f"({{'components.camera.parameters.sigma': 1e-5}}) instead of "
                            f"{quoted(overrides)}")
    for key in overrides:
        if not isinstance(key, str):
            raise ScenarioError(f"overrides: expected dotted keys (text) instead of "
                                f"{quoted(key)}")
    _scenario.check_tree(overrides, "overrides")
    return overrides


def _scenario_file(value, name: str, what: str) -> Path:
    """A scenario (or sweep) file's argument: a path, or the name of a shipped scenario
    (``"square"``) where no such file exists (:func:`master.library.shipped.find_scenario`);
    ScenarioError naming the argument if it is neither a str nor a path."""
    from master.library.shipped import find_scenario

    return find_scenario(_path(value, name, what, ScenarioError))


def read(path: str | Path) -> dict:
    """A scenario file's content as a dict, its ``base`` files merged in (to edit, then
    pass to :func:`load` or :func:`run` with ``where=path``). ``path`` may be a shipped
    scenario's name (``"square"``)."""
    return _scenario.read_raw(_scenario_file(path, "path", "the path of a scenario file"))


def _overlay(raw: dict, overrides: dict, where) -> dict:
    from master.cosim.overrides import overlay

    return overlay(raw, overrides, str(where), _scenario.ScenarioSpec.model_fields)


def load(source: str | Path | dict, overrides: dict | None = None,
         where: str | Path | None = None) -> _scenario.Scenario:
    """A checked scenario from a YAML file or a dict, with ``overrides`` (dotted keys such
    as ``"components.camera.parameters.sigma"``) laid over it. ``where`` names a dict's
    scenario in messages and locates its relative FMU paths (default: the working folder).
    A file may be given by a shipped scenario's name (``"square"``)."""
    overrides = _overrides(overrides)
    if isinstance(source, dict):
        path = (_path(where, "where", error=ScenarioError) if where is not None
                else Path.cwd() / "scenario.yaml")
        _scenario.check_tree(source, str(path))
        return _scenario.from_dict(_overlay(source, overrides, path), path)
    path = _scenario_file(source, "source", "the path of a scenario file or a dict")
    return _scenario.from_dict(_overlay(_scenario.read_raw(path), overrides, path), path)


@dataclass(frozen=True)
class Run:
    """A finished (or stopped) run: its recorded columns by name, and its summary."""

    result: RunResult
    summary: dict

    @property
    def scenario(self) -> _scenario.Scenario:
        return self.result.scenario

    @property
    def completed(self) -> bool:
        """The run reached its stop time, or an FMU ended it by asking to (the summary's
        ``status`` is then ``terminated``, ``ended_by`` names it), and, with ``out=``, its
        files hold it whole (a write that failed makes it false, as its summary says)."""
        return self.summary["completed"]

    @property
    def reason(self) -> str | None:
        return self.summary.get("reason")

    @property
    def columns(self) -> list[str]:
        """The recorded columns, ``component.variable``, in order (time not included)."""
        return list(self.result.columns)

    @property
    def time(self) -> np.ndarray:
        return self.result.time

    def __getitem__(self, name: str) -> np.ndarray:
        """One recorded column by its name (``run["plant.x"]``)."""
        return self.result.column(name)

    def __contains__(self, name: str) -> bool:
        return name in self.result.columns

    def to_dataframe(self):
        """The results as a pandas DataFrame indexed by time (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_dataframe needs pandas: pip install pandas") from None
        res = self.result      # with a String column, each column keeps its own type
        data = {c: res.column(c) for c in self.columns} if res.strings else res.data[:, 1:]
        return pd.DataFrame(data, columns=self.columns, index=pd.Index(self.time, name="time"))


def _time(value, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not np.isfinite(value):
        raise InputError(f"{name}: expected a finite number of seconds instead of "
                         f"{quoted(value)}")
    return float(value)


def run(source: str | Path | dict | _scenario.Scenario, overrides: dict | None = None, *,
        mode: str = "fmu", out: str | Path | None = None, fmu_dir: str | Path | None = None,
        where: str | Path | None = None, start_time: float | None = None,
        stop_time: float | None = None, step: float | None = None,
        values: dict | None = None, input: str | Path | None = None,
        output: list[str] | None = None) -> Run:
    """Run a scenario (a file, a dict or a loaded Scenario), or an FMU on its own (a path
    ending in ``.fmu``, as ``python -m master run MODEL.fmu`` does), and return its
    :class:`Run`.

    ``mode``: ``fmu`` or ``in-process``; ``out``: also write ``results.csv`` and
    ``summary.json`` there, as ``python -m master run --out`` does (the folder held for the
    run, :func:`master.cosim.outlock.hold`). ``start_time``, ``stop_time``, ``step`` (s):
    the run's, in place of the scenario's (an FMU's default: its default experiment).
    An FMU only: ``values`` (name -> value of a parameter or an input), ``input`` (a CSV
    file in FMPy's convention) and ``output`` (the outputs to record): see
    :mod:`master.cosim.bare`."""
    from master.cosim import bare
    from master.cosim.pipeline import check_environment, run_to_files

    mode = _choice(mode, "mode", MODES)
    out = _path(out, "out") if out is not None else None
    fmu_dir = _folder(fmu_dir, "fmu_dir") if fmu_dir is not None else None
    times = {k: _time(v, k) for k, v in (("start_time", start_time), ("stop_time", stop_time),
                                         ("step", step))}
    if isinstance(source, _scenario.Scenario):
        given = (["overrides"] if overrides else []) + [k for k, v in times.items()
                                                        if v is not None]
        if given:
            raise InputError(f"{', '.join(given)}: they apply to a file or a dict, not to a "
                             "loaded Scenario")
    is_fmu = isinstance(source, (str, Path)) and str(source).lower().endswith(".fmu")
    if not is_fmu:
        given = [k for k, v in (("values", values), ("input", input), ("output", output))
                 if v is not None]
        if given:
            raise InputError(f"{', '.join(given)}: for a run of an FMU on its own (a path "
                             "ending in .fmu); a scenario gives values under its components' "
                             "parameters and inputs, and lists its record")
    if is_fmu:
        if overrides:
            raise InputError("overrides: they apply to a scenario; an FMU's values are "
                             "given with values={name: value}")
        if values is not None and not isinstance(values, dict):
            raise InputError(f"values: expected a dict of variable names and values instead "
                             f"of {quoted(values)}")
        if output is not None and (isinstance(output, str) or not all(
                isinstance(o, str) for o in output)):
            raise InputError(f"output: expected a list of output names instead of "
                             f"{quoted(output)}")
        sc = bare.load(source, **times, values=values, input=input,
                       output=list(output) if output is not None else None)
    elif isinstance(source, _scenario.Scenario):
        sc = source
    elif any(v is not None for v in times.values()):
        raw = source if isinstance(source, dict) else read(source)
        sc = load(bare.with_times(raw, **times), overrides,
                  where if isinstance(source, dict) else
                  _scenario_file(source, "source", "the path of a scenario file"))
    else:
        sc = load(source, overrides, where)
    check_environment()
    res, summary = run_to_files(sc, out, mode, fmu_dir, hold="api.run", where="out")
    return Run(res, summary)


def sweep(path: str | Path, seeds: int | None = None, *, workers: int | None = None,
          mode: str | None = None, fmu_dir: str | Path | None = None,
          scheduler: str | None = None, dataframe: bool = False):
    """Run a sweep file's cells and return its table (one dict per cell, the rows of
    ``table.csv``), or a pandas DataFrame with ``dataframe=True``. ``scheduler``: the
    address of a running Dask scheduler (``tcp://HOST:PORT``) whose workers run the runs,
    as the CLI's ``--scheduler`` (docs/cluster.md); else a local cluster of ``workers``."""
    from master.study import sweep as _sweep

    path = _scenario_file(path, "path", "the path of a sweep file")
    seeds = _whole(seeds, "seeds", 1, MAX_SEEDS) if seeds is not None else None
    workers = _whole(workers, "workers", 1, MAX_WORKERS) if workers is not None else None
    mode = _choice(mode, "mode", MODES) if mode is not None else None
    fmu = _folder(fmu_dir, "fmu_dir") if fmu_dir is not None else None
    if scheduler is not None:
        if not isinstance(scheduler, str):
            raise InputError(f"scheduler: expected the address of a Dask scheduler, "
                             f"tcp://HOST:PORT, not {type(scheduler).__name__}")
        _sweep.scheduler_address(scheduler, "scheduler")
        _sweep.local_only(scheduler, workers, prefix="")
    table = _sweep.run_table(path, seeds, workers, mode, fmu, scheduler)
    if dataframe:
        import pandas as pd

        return pd.DataFrame(table)
    return table
