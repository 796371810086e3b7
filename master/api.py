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
(:func:`master.cosim.pipeline.simulate`), so a run here gives the numbers ``python -m master
run`` gives. A scenario that is wrong raises :class:`master.cosim.errors.ScenarioError` (its
``problems`` name the file and the key); a component that fails does not raise: the run
says so (``completed``, ``reason``) and keeps the rows up to the failure.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from master.cosim import results as _results
from master.cosim import scenario as _scenario
from master.cosim.engine import RunResult
from master.cosim.errors import InputError, MasterError, ResultsError, RunError, ScenarioError

__all__ = ["read", "load", "run", "sweep", "Run", "MasterError", "InputError", "ResultsError",
           "RunError", "ScenarioError"]


def read(path: str | Path) -> dict:
    """A scenario file's content as a dict, its ``base`` files merged in (to edit, then
    pass to :func:`load` or :func:`run` with ``where=path``)."""
    return _scenario.read_raw(Path(path))


def _overlay(raw: dict, overrides: dict | None) -> dict:
    from master.study.sweep import _set_path

    raw = copy.deepcopy(raw)
    for dotted, value in (overrides or {}).items():
        _set_path(raw, dotted, value)
    return raw


def load(source: str | Path | dict, overrides: dict | None = None,
         where: str | Path | None = None) -> _scenario.Scenario:
    """A checked scenario from a YAML file or a dict, with ``overrides`` (dotted keys such
    as ``"components.camera.parameters.sigma"``) laid over it. ``where`` names a dict's
    scenario in messages and locates its relative FMU paths (default: the working folder)."""
    if isinstance(source, dict):
        path = Path(where) if where else Path.cwd() / "scenario.yaml"
        return _scenario.from_dict(_overlay(source, overrides), path)
    path = Path(source)
    return _scenario.from_dict(_overlay(_scenario.read_raw(path), overrides), path)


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
        return self.result.completed

    @property
    def reason(self) -> str | None:
        return self.result.reason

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
        return pd.DataFrame(self.result.data[:, 1:], columns=self.columns,
                            index=pd.Index(self.time, name="time"))


def run(source: str | Path | dict | _scenario.Scenario, overrides: dict | None = None, *,
        mode: str = "fmu", out: str | Path | None = None, fmu_dir: str | Path | None = None,
        where: str | Path | None = None) -> Run:
    """Run a scenario (a file, a dict or a loaded Scenario) and return its :class:`Run`.

    ``mode``: ``fmu`` or ``in-process``; ``out``: also write ``results.csv`` and
    ``summary.json`` there, as ``python -m master run --out`` does."""
    from master.cosim.pipeline import simulate

    if isinstance(source, _scenario.Scenario) and overrides:
        raise ValueError("overrides apply to a file or a dict, not to a loaded Scenario")
    sc = source if isinstance(source, _scenario.Scenario) else load(source, overrides, where)
    from master.study import metrics

    files = (_results.RunFiles(Path(out), sc, measure=metrics.accuracy) if out is not None
             else None)
    try:
        res = simulate(sc, mode, Path(fmu_dir) if fmu_dir else None,
                       sink=files.rows if files else None)
    except MasterError as exc:
        if files:
            files.finish(None, str(exc))
        raise
    summary = files.finish(res) if files else metrics.summary(res)
    return Run(res, summary)


def sweep(path: str | Path, seeds: int | None = None, *, workers: int | None = None,
          mode: str | None = None, fmu_dir: str | Path | None = None,
          dataframe: bool = False):
    """Run a sweep file's cells and return its table (one dict per cell, the rows of
    ``table.csv``), or a pandas DataFrame with ``dataframe=True``."""
    from master.library import build
    from master.study import sweep as _sweep
    from master.cosim.pipeline import prebuild

    sw = _sweep.load(path, seeds)
    fmu = Path(fmu_dir) if fmu_dir else build.DEFAULT_OUT
    if (mode or sw.mode) == "fmu":
        prebuild(sw.kinds, fmu)
    rows = _sweep.execute(sw, fmu, None, workers, None, mode or sw.mode)
    table = _sweep.table(sw, rows)
    if dataframe:
        import pandas as pd

        return pd.DataFrame(table)
    return table
