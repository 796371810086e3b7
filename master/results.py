"""Accuracy metrics, and the files and table a run leaves behind.

The error is the distance |X_actual - X_ref| between the true and the reference pose at
every recorded instant of the metrics window; as in the paper, its mean is the static
accuracy and its standard deviation the dynamic accuracy (both in um in the outputs).
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from .engine import RunResult


def error_signal(res: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and position errors (m) over the metrics window."""
    sc = res.scenario
    col = {c: i + 1 for i, c in enumerate(res.columns)}
    data = res.data
    ref = np.column_stack([data[:, col[f"{a}.{b}"]] for a, b in sc.reference])
    act = np.column_stack([data[:, col[f"{a}.{b}"]] for a, b in sc.actual])
    t = data[:, 0]
    lo, hi = sc.window
    keep = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    err = np.linalg.norm(act[keep] - ref[keep], axis=1)
    return t[keep], err


def summary(res: RunResult) -> dict:
    sc = res.scenario
    missing = [f"{a}.{b}" for a, b in (*sc.reference, *sc.actual)
               if f"{a}.{b}" not in res.columns]
    stats = {"static_error_um": None, "dynamic_error_um": None, "max_error_um": None}
    if not missing and len(res.data):
        _, err = error_signal(res)
        if len(err):
            stats = {"static_error_um": float(np.mean(err) * 1e6),
                     "dynamic_error_um": float(np.std(err) * 1e6),
                     "max_error_um": float(np.max(err) * 1e6)}
    sim_time = res.steps * sc.step
    ctrl = sc.component(sc.controller).label if sc.controller else None
    out = {
        "scenario": sc.name,
        "controller": ctrl,
        "completed": res.completed,
        **stats,
        "sim_time_s": sim_time,
        "wall_time_s": res.wall_time_s,
        "real_time_factor": sim_time / res.wall_time_s if res.wall_time_s > 0 else None,
        "steps": res.steps,
        "mode": res.mode,
        "algorithm": sc.algorithm,
        "setup_time_s": res.setup_time_s,
        "scenario_file": str(sc.path),
    }
    if not res.completed:
        out["reason"] = res.reason
    return out


def write(res: RunResult, out_dir: Path) -> dict:
    """Write ``results.csv`` and ``summary.json`` into out_dir; returns the summary."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", *res.columns])
        for row in res.data:
            w.writerow([repr(float(v)) if math.isfinite(v) else "" for v in row])
    s = summary(res)
    (out_dir / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    return s


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Read a results.csv back: (column names without 'time', array with time first)."""
    with open(path) as f:
        header = next(csv.reader(f))
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    return header[1:], np.atleast_2d(data)
