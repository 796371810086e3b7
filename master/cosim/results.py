"""The files a run leaves behind (``results.csv``, ``summary.json``) and its summary."""
from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .engine import RunResult
from .errors import InputError


def summary(res: RunResult, measure=None) -> dict:
    """A run's summary; ``measure(res)`` gives the figures that follow its status (the
    study's accuracy: :func:`master.study.metrics.accuracy`)."""
    sc = res.scenario
    stats = measure(res) if measure else {}
    sim_time = float(sc.time(res.steps))
    ctrl = sc.component(sc.controller).label if sc.controller else None
    out = {
        "scenario": sc.name,
        "controller": ctrl,
        "completed": res.completed,
        "status": ("completed" if res.completed else
                   "interrupted" if res.interrupted else "failed"),
        **stats,
        "metrics_window_s": list(sc.window) if sc.reference else None,
        "sim_time_s": sim_time,
        "wall_time_s": res.wall_time_s,
        "real_time_factor": sim_time / res.wall_time_s if res.wall_time_s > 0 else None,
        "steps": res.steps,
        "mode": res.mode,
        "algorithm": sc.algorithm,
        "setup_time_s": res.setup_time_s,
        "scenario_file": str(sc.path),
        "final_values": ({c: float(v) for c, v in zip(res.columns, res.data[-1, 1:])}
                         if len(res.data) else {}),
    }
    if not res.completed:
        out["reason"] = res.reason
    return out


def _cells(row) -> str:
    return ",".join(repr(float(v)) if math.isfinite(v) else "" for v in row) + "\n"


def _atomic_json(path: Path, obj: dict) -> None:
    """Write JSON so that a reader sees the old file or the new one, never a part."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    os.replace(tmp, path)


class RunFiles:
    """``results.csv`` and ``summary.json`` of one run, consistent on disk whatever ends it.

    Made before anything is loaded: the folder is created and checked for writing, the files
    a previous run left there are removed, and ``summary.json`` says ``"status": "running",
    "completed": false``. Rows are appended to ``results.csv`` as the run goes (``rows``,
    flushed each time); ``finish`` writes the rest and replaces the summary atomically with
    the run's, whose ``status`` is ``completed``, ``failed`` or ``interrupted``. A run killed
    outright leaves the rows written so far and a summary that says it was still running.
    """

    FILES = ("results.csv", "summary.json", "fmu_output.log", "path_error.png")

    def __init__(self, out_dir: Path, sc, where: str = "--out", measure=None):
        self.dir = Path(out_dir)
        self.sc = sc
        self.measure = measure              # see summary()
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=self.dir, prefix=".write-check-"):
                pass
        except OSError as exc:
            raise InputError(f"{where} {self.dir}: cannot write the results there "
                                f"({exc.strerror or exc})") from None
        for name in self.FILES:
            (self.dir / name).unlink(missing_ok=True)
        _atomic_json(self.dir / "summary.json",
                     {"scenario": sc.name, "completed": False, "status": "running",
                      "scenario_file": str(sc.path)})
        # one os.write per batch of whole rows: a killed run never leaves half a row
        self._fd = os.open(self.dir / "results.csv", os.O_WRONLY | os.O_CREAT | os.O_TRUNC,
                           0o644)
        self._write(",".join(["time", *[f"{a}.{b}" for a, b in sc.record]]) + "\n")
        self.written = 0                       # data rows on disk (row k is tick k)

    def _write(self, text: str) -> None:
        data = text.encode()
        while data:
            data = data[os.write(self._fd, data):]

    def rows(self, first: int, values: list) -> None:
        """Append the rows of ticks first, first + 1, ...: each a tuple of recorded values."""
        if first != self.written:
            return                           # out of sequence: finish() writes from data
        time = self.sc.time
        self._write("".join(_cells((time(k), *row)) for k, row in enumerate(values, first)))
        self.written = first + len(values)

    def finish(self, res: RunResult | None, reason: str | None = None) -> dict:
        """Write what is not on disk yet and the final summary; returns the summary.
        ``res`` None: the run never started (it failed to load, with ``reason``)."""
        if res is not None:
            self._write("".join(_cells(row) for row in res.data[self.written:]))
            self.written = len(res.data)
        os.close(self._fd)
        if res is not None and res.fmu_output:
            (self.dir / "fmu_output.log").write_text(res.fmu_output)
        if res is None:
            s = {"scenario": self.sc.name, "completed": False, "status": "failed",
                 "steps": 0, "reason": reason, "scenario_file": str(self.sc.path)}
        else:
            s = summary(res, self.measure)
        _atomic_json(self.dir / "summary.json", s)
        return s


def write(res: RunResult, out_dir: Path, measure=None) -> dict:
    """Write ``results.csv`` and ``summary.json`` of a finished run into out_dir."""
    return RunFiles(out_dir, res.scenario, measure=measure).finish(res)


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Read a results.csv back: (column names without 'time', array with time first)."""
    with open(path) as f:
        header = next(csv.reader(f))
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    return header[1:], np.atleast_2d(data)
