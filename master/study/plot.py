"""Figures of a run, from its results folder (results.csv and summary.json)."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from master.cosim.errors import ResultsError
from master.cosim.results import read_csv


def _signal(header, data, name):
    return data[:, 1 + header.index(name)]


def _summary(results_dir: Path) -> dict:
    """A results folder's summary.json, or {} if it has none that can be read (the plot
    takes names, the window and the figures from it where it has them)."""
    try:
        summary = json.loads((results_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    return summary if isinstance(summary, dict) else {}


def _rows(csv: Path) -> tuple[list[str], np.ndarray]:
    """A results file's columns and rows (none: an array of no rows); ResultsError if it
    is not one of ours."""
    try:
        with warnings.catch_warnings():           # a header alone: "Empty input file"
            warnings.simplefilter("ignore", UserWarning)
            header, data = read_csv(csv)
    except (ValueError, StopIteration, OSError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{csv}: not a results file of this tool ({exc})") from None
    if data.size == 0:
        return header, np.empty((0, len(header) + 1))
    if data.ndim != 2 or data.shape[1] != len(header) + 1 or not np.isfinite(data[:, 0]).all():
        raise ResultsError(f"{csv}: not a results file of this tool (expected a time column "
                            f"and {len(header)} numeric columns on every row)")
    return header, data


def path_and_error(results_dir: Path, out: Path | None = None,
                   reference: str = "trajectory", actual: str = "plant") -> Path:
    """XY path against the reference (with a zoom on the first corner) and the error; a
    run with fewer than two rows (one that failed at its initialisation) is a
    ResultsError saying so and why the run failed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results_dir = Path(results_dir)
    csv = results_dir / "results.csv"
    if not csv.is_file():
        raise ResultsError(f"{csv}: no such results file (run the scenario first)")
    header, data = _rows(csv)
    summary = _summary(results_dir)
    if len(data) < 2:
        why = summary.get("reason") if summary.get("status") in ("failed", "interrupted") \
            else None
        raise ResultsError(f"{csv}: {len(data)} row(s), nothing to plot (a path needs at "
                           "least two)" + (f"; the run {summary['status']}: {why}" if why
                                           else ""))
    try:
        ref = np.column_stack([_signal(header, data, f"{reference}.{a}") for a in "xyz"])
        act = np.column_stack([_signal(header, data, f"{actual}.{a}") for a in "xyz"])
    except ValueError as exc:
        raise ResultsError(f"{csv}: {exc}") from None
    t = data[:, 0]
    origin = ref[0].copy()
    r, a = (ref - origin) * 1e3, (act - origin) * 1e3
    err = np.linalg.norm(act - ref, axis=1) * 1e6

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1, 1.3]})
    ax1.plot(r[:, 0], r[:, 1], "k--", lw=1, label="reference")
    ax1.plot(a[:, 0], a[:, 1], "C0", lw=1.2, label=f"{summary.get('controller') or actual}")
    ax1.set_xlabel("X - X(0) [mm]")
    ax1.set_ylabel("Y - Y(0) [mm]")
    ax1.set_aspect("equal", "datalim")
    ax1.legend(loc="lower center", bbox_to_anchor=(0.5, 0.08), fontsize=9)
    stopped = "" if summary.get("completed", True) else " (the run stopped early)"
    ax1.set_title(f"{summary.get('scenario') or results_dir.name}: XY path{stopped}")
    corner = _first_corner(r)
    ins = ax1.inset_axes([0.3, 0.36, 0.4, 0.4])
    ins.plot(r[:, 0], r[:, 1], "k--", lw=1)
    ins.plot(a[:, 0], a[:, 1], "C0", lw=1.2)
    half = 0.4
    ins.set_xlim(corner[0] - half, corner[0] + half)
    ins.set_ylim(corner[1] - half, corner[1] + half)
    ins.set_title(f"corner ({corner[0]:.0f}, {corner[1]:.0f}) mm, zoomed", fontsize=8)
    ins.tick_params(labelsize=7)
    ax2.plot(t, err, "C0", lw=1)
    lo, hi = summary.get("metrics_window_s") or (t[0], t[-1])
    if lo > t[0]:                       # the settle time, before the accuracy is measured
        ax2.axvspan(t[0], lo, color="0.9", lw=0, label="before the metrics window")
    mean, std = summary.get("static_error_um"), summary.get("dynamic_error_um")
    if mean is not None and std is not None:      # a run that failed has no figures
        ax2.hlines(mean, lo, hi, color="C1", lw=1,
                   label=f"mean {mean:.1f} um, std {std:.1f} um")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("|X - X_ref| [um]")
    ax2.set_title("position error")
    if ax2.get_legend_handles_labels()[0]:
        ax2.legend(loc="upper right")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out) if out else results_dir / "path_error.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _poses(header, data, comp):
    return np.column_stack([_signal(header, data, f"{comp}.{a}") for a in "xyz"])


def _first_corner(r: np.ndarray) -> np.ndarray:
    """Where the reference path (mm, rows) first slows to a stop after moving."""
    speed = np.linalg.norm(np.diff(r[:, :2], axis=0), axis=1)
    fast = np.flatnonzero(speed > 0.5 * speed.max())
    slow = np.flatnonzero(speed[fast[0]:] < 0.01 * speed.max()) if len(fast) else []
    return r[fast[0] + slow[0]] if len(slow) else r[-1]


def compare_paths(runs, out: Path, title: str, zoom_mm: float = 0.6) -> Path:
    """XY paths of several runs against their common reference, with a zoom on the first
    corner. ``runs``: (label, column names, data) with the trajectory and plant recorded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label0, header0, data0 = runs[0]
    ref = _poses(header0, data0, "trajectory")
    origin = ref[0].copy()
    r = (ref - origin) * 1e3
    fig, ax = plt.subplots(figsize=(7.2, 6.4))
    ax.plot(r[:, 0], r[:, 1], "k--", lw=1.2, label="reference")
    corner = _first_corner(r)
    ins = ax.inset_axes([0.3, 0.3, 0.42, 0.42])
    ins.plot(r[:, 0], r[:, 1], "k--", lw=1.2)
    for i, (label, header, data) in enumerate(runs):
        a = (_poses(header, data, "plant") - origin) * 1e3
        ax.plot(a[:, 0], a[:, 1], color=f"C{i}", lw=1.1, label=label)
        ins.plot(a[:, 0], a[:, 1], color=f"C{i}", lw=1.3)
    ins.set_xlim(corner[0] - zoom_mm, corner[0] + zoom_mm)
    ins.set_ylim(corner[1] - zoom_mm, corner[1] + zoom_mm)
    ins.set_title(f"zoom on ({corner[0]:.0f}, {corner[1]:.0f}) mm, {2 * zoom_mm:g} mm wide",
                  fontsize=8)
    ins.tick_params(labelsize=7)
    ax.set_xlabel("X - X(0) [mm]")
    ax.set_ylabel("Y - Y(0) [mm]")
    ax.set_aspect("equal", "datalim")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 0.02), fontsize=8, ncol=2)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def compare_z_error(runs, out: Path, title: str) -> Path:
    """Z error (um) over time of several runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for i, (label, header, data) in enumerate(runs):
        t = data[:, 0]
        ez = (_signal(header, data, "plant.z") - _signal(header, data, "trajectory.z")) * 1e6
        ax.plot(t, ez, color=f"C{i}", lw=1, label=f"{label} (rms {np.sqrt(np.mean(ez ** 2)):.0f} um)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("Z - Z_ref [um]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
