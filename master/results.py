"""Accuracy metrics, and the files and table a run leaves behind.

The error is the distance |X_actual - X_ref| between the true and the reference pose at
every recorded instant of the metrics window; as in the paper, its mean is the static
accuracy and its standard deviation the dynamic accuracy (both in um in the outputs).

Beside them, the error vector e = X_actual - X_ref is split into a constant part and the
rest: the **bias** is the norm of the mean error vector over the window (what an offset in
the forward kinematics or the camera's calibration leaves), the **tracking error** is
|e - mean(e)|, with its mean and standard deviation.
"""
from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .engine import RunResult
from .errors import ScenarioError


def error_signal(res: RunResult, full: bool = False):
    """Times (s) and position errors (m) over the metrics window (and, with ``full``, the
    reference and actual poses there)."""
    sc = res.scenario
    data = res.data
    ref = np.column_stack([res.column(f"{a}.{b}") for a, b in sc.reference])
    act = np.column_stack([res.column(f"{a}.{b}") for a, b in sc.actual])
    t = data[:, 0]
    lo, hi = sc.window
    keep = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    err = np.linalg.norm(act[keep] - ref[keep], axis=1)
    if full:
        return t[keep], err, ref[keep], act[keep]
    return t[keep], err


def start_overshoot(t: np.ndarray, ref: np.ndarray, act: np.ndarray,
                    settle: float = 0.1) -> float:
    """How far (m) the platform runs past the point where the reference first stops.

    ``act`` is taken relative to the run's bias (pass the actual pose less the mean error
    vector), so that a constant offset is not counted as an overshoot.

    The reference's first stop after it starts moving (the square's first corner; the
    circle's end) defines a point, and the reference's direction of motion over the last
    tenth of the way there a direction; the overshoot is the largest excursion of the
    actual pose beyond that point along that direction, from that last tenth to ``settle``
    seconds after the stop (0 if it never gets past).
    """
    step = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    if len(step) == 0 or step.max() <= 0.0:
        return 0.0
    moving = np.flatnonzero(step > 0.01 * step.max())
    start = moving[0]
    after = np.flatnonzero(step[start:] <= 0.01 * step.max())
    stop = start + (after[0] if len(after) else len(step) - start)
    while stop + 1 < len(step) and step[stop + 1] < step[stop]:
        stop += 1                      # on to where the reference comes to rest
    stop = min(stop, len(ref) - 1)
    last = stop - max(1, (stop - start) // 10)
    direction = ref[stop] - ref[last]
    norm = np.linalg.norm(direction)
    if norm == 0.0:
        return 0.0
    direction /= norm
    window = (t >= t[last]) & (t <= t[stop] + settle)
    beyond = (act[window] - ref[stop]) @ direction
    return float(max(beyond.max(), 0.0))


#: the accuracy figures of a run's summary, um
METRICS = ("static_error_um", "dynamic_error_um", "max_error_um", "bias_um",
           "tracking_mean_um", "tracking_std_um", "start_overshoot_um")


def summary(res: RunResult) -> dict:
    sc = res.scenario
    missing = [f"{a}.{b}" for a, b in (*sc.reference, *sc.actual)
               if f"{a}.{b}" not in res.columns]
    stats = dict.fromkeys(METRICS)
    if sc.reference and not missing and len(res.data):
        t, err, ref, act = error_signal(res, full=True)
        if len(err):
            mean_vec = (act - ref).mean(axis=0)
            track = np.linalg.norm(act - ref - mean_vec, axis=1)
            stats = {"static_error_um": float(np.mean(err) * 1e6),
                     "dynamic_error_um": float(np.std(err) * 1e6),
                     "max_error_um": float(np.max(err) * 1e6),
                     "bias_um": float(np.linalg.norm(mean_vec) * 1e6),
                     "tracking_mean_um": float(np.mean(track) * 1e6),
                     "tracking_std_um": float(np.std(track) * 1e6),
                     "start_overshoot_um": start_overshoot(t, ref, act - mean_vec) * 1e6}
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

    def __init__(self, out_dir: Path, sc, where: str = "--out"):
        self.dir = Path(out_dir)
        self.sc = sc
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=self.dir, prefix=".write-check-"):
                pass
        except OSError as exc:
            raise ScenarioError(f"{where} {self.dir}: cannot write the results there "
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
            s = summary(res)
        _atomic_json(self.dir / "summary.json", s)
        return s


def write(res: RunResult, out_dir: Path) -> dict:
    """Write ``results.csv`` and ``summary.json`` of a finished run into out_dir."""
    return RunFiles(out_dir, res.scenario).finish(res)


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Read a results.csv back: (column names without 'time', array with time first)."""
    with open(path) as f:
        header = next(csv.reader(f))
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    return header[1:], np.atleast_2d(data)
