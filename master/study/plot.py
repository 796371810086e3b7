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


#: what a run figure can be written as (matplotlib's savefig infers it from the suffix)
FORMATS = ("png", "pdf", "svg")
#: the resolution of a PNG run figure (and of what a PDF or SVG holds as raster), dots per inch
DEFAULT_DPI = 200
#: micrometres, with the micro sign
UM = "\u00b5m"
#: vector text as text in a PDF (TrueType, not Type 3 fonts: what journals ask for), as
#: paths in an SVG (it looks the same without the fonts)
_VECTOR = {"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "path"}


def figure_file(results_dir: Path, out: Path | None = None, fmt: str | None = None,
                stem: str = "path_error") -> Path:
    """Where a run figure goes and so in what format: ``out`` if given (its suffix, .png,
    .pdf or .svg, is the format, as for matplotlib's savefig), else RESULTS_DIR/stem.FMT
    (``fmt``, default png); an ``out`` and a ``fmt`` that disagree, or an ``out`` with
    another suffix, is a ResultsError that says so."""
    if fmt is not None and fmt not in FORMATS:
        raise ResultsError(f"--format {fmt}: expected one of {', '.join(FORMATS)}")
    if out is None:
        return Path(results_dir) / f"{stem}.{fmt or 'png'}"
    out = Path(out)
    suffix = out.suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ResultsError(f"--out {out}: expected a file name ending in "
                           f"{', '.join('.' + f for f in FORMATS)} (the suffix is the format)")
    if fmt is not None and suffix != fmt:
        raise ResultsError(f"--out {out} and --format {fmt} disagree: give one, or a file "
                           f"name ending in .{fmt}")
    return out


def force_columns(header: list[str]) -> list[str] | None:
    """The actuator forces' columns in a results file: a component's f1, f2, f3 (the
    controller's first, as our scenarios connect them to the plant), or None."""
    comps = [c[:-3] for c in header if c.endswith(".f1")]
    comps = [c for c in comps if f"{c}.f2" in header and f"{c}.f3" in header]
    if not comps:
        return None
    comp = "controller" if "controller" in comps else comps[0]
    return [f"{comp}.f{i}" for i in (1, 2, 3)]


def run_figure(results_dir: Path, reference: str = "trajectory", actual: str = "plant",
               forces: bool = False):
    """The run figure as a matplotlib Figure: the XY path against the reference (with a
    zoom on the first corner) beside the norm of the position error, its X, Y and Z
    components and, if ``forces``, the actuator forces, over time; the settle time
    before the metrics window shaded, every legend above its panel, clear of the data.

    A run with fewer than two rows (one that failed at its initialisation) is a
    ResultsError saying so and why the run failed; so are missing columns (the forces
    asked for and not recorded among them)."""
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
    fcols = force_columns(header) if forces else None
    if forces and fcols is None:
        raise ResultsError(f"{csv}: no actuator forces recorded (expected the columns "
                           "<component>.f1, .f2 and .f3, as controller.f1 to .f3); "
                           "plot it without --forces")
    t = data[:, 0]
    origin = ref[0].copy()
    r, a = (ref - origin) * 1e3, (act - origin) * 1e3
    e = (act - ref) * 1e6                                    # µm, per axis
    err = np.linalg.norm(e, axis=1)
    lo, hi = summary.get("metrics_window_s") or (t[0], t[-1])
    inside = (t >= lo) & (t <= hi)
    if not inside.any():
        inside = np.ones_like(t, dtype=bool)

    rows = 3 if fcols else 2
    fig = plt.figure(figsize=(10.5, 2.6 * rows + 0.9), layout="constrained")
    left, right = fig.add_gridspec(1, 2, width_ratios=[1, 1.5])
    ax1, ax_zoom = (fig.add_subplot(g) for g in left.subgridspec(2, 1, height_ratios=[1.25, 1]))
    cells = right.subgridspec(rows, 1)
    ax_norm = fig.add_subplot(cells[0])
    panels = [ax_norm] + [fig.add_subplot(cells[i], sharex=ax_norm) for i in range(1, rows)]
    ax_axes = panels[1]
    label = summary.get("controller") or actual
    stopped = "" if summary.get("completed", True) else " (the run stopped early)"
    fig.suptitle(f"{summary.get('scenario') or results_dir.name}: {label}, path and "
                 f"position error{stopped}", fontsize=10)

    def above(ax, ncol):                      # a legend in a row above its panel
        ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=ncol, fontsize=8,
                  frameon=False, borderaxespad=0.0, handlelength=1.8, columnspacing=1.2)

    def beside(ax):                           # a legend in a column right of its panel
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
                  borderaxespad=0.0, handlelength=1.8, labelspacing=0.8)

    # XY path, and a zoom on its first corner (marked on the path)
    corner = _first_corner(r)
    half = 0.4
    for ax in (ax1, ax_zoom):
        ax.plot(r[:, 0], r[:, 1], "k--", lw=1, label="reference")
        ax.plot(a[:, 0], a[:, 1], "C0", lw=1.2, label=f"{label}")
        ax.set_xlabel("X - X(0) [mm]")
        ax.set_ylabel("Y - Y(0) [mm]")
        ax.grid(alpha=0.3)
    ax1.set_aspect("equal", "datalim")
    above(ax1, 2)
    ax_zoom.set_xlim(corner[0] - half, corner[0] + half)
    ax_zoom.set_ylim(corner[1] - half, corner[1] + half)
    ax_zoom.set_aspect("equal")
    where = "the end" if np.array_equal(corner, r[-1]) else "the corner"   # no corner
    ax_zoom.set_title(f"zoom on {where} ({corner[0]:.0f}, {corner[1]:.0f}) mm "
                      "(circled above)", fontsize=9)
    ax1.plot(*corner[:2], "o", ms=9, mfc="none", mec="C3", mew=1.0)   # where the zoom is

    # the settle time, before the accuracy is measured (and any time after the window)
    for i, ax in enumerate(panels):
        tag = {"label": "outside the\nmetrics window"} if i == 0 else {}
        if lo > t[0]:
            ax.axvspan(t[0], lo, color="0.9", lw=0, **tag)
            tag = {}
        if hi < t[-1]:
            ax.axvspan(hi, t[-1], color="0.9", lw=0, **tag)
        ax.grid(alpha=0.3)
        ax.set_xlim(t[0], t[-1])

    # the norm of the error, its mean and std over the window
    ax_norm.plot(t, err, "k", lw=1.1, label="|X - X_ref|")
    mean, std = summary.get("static_error_um"), summary.get("dynamic_error_um")
    if mean is not None and std is not None:      # a run that failed has no figures
        ax_norm.hlines(mean, lo, hi, color="C3", lw=1.2, ls="--",
                       label=f"mean {mean:.1f} {UM}\nstd {std:.1f} {UM}")
    ax_norm.set_ylabel(f"|X - X_ref| [{UM}]")
    ax_norm.set_ylim(bottom=0)
    beside(ax_norm)

    # per axis (static: mean |error|, dynamic: its std, over the window, as Table IV's)
    for k, name in enumerate("XYZ"):
        ek = e[inside, k]
        ax_axes.plot(t, e[:, k], color=f"C{k}", lw=1.0,
                     label=f"{name}: mean abs. {np.abs(ek).mean():.1f} {UM}\n"
                           f"std {ek.std():.1f} {UM}")
    ax_axes.axhline(0.0, color="k", lw=0.6)
    ax_axes.set_ylabel(f"X - X_ref per axis [{UM}]")
    beside(ax_axes)

    if fcols:
        ax_f = panels[-1]
        for k, col in enumerate(fcols):
            f = _signal(header, data, col)
            ax_f.plot(t, f, color=f"C{4 + k}", lw=0.8,
                      label=f"{col}\npeak {np.abs(f).max():.0f} N")
        ax_f.axhline(0.0, color="k", lw=0.6)
        ax_f.set_ylabel("actuator force [N]")
        beside(ax_f)
    for ax in panels[:-1]:
        ax.tick_params(labelbottom=False)
    panels[-1].set_xlabel("time [s]")
    return fig


def path_and_error(results_dir: Path, out: Path | None = None,
                   reference: str = "trajectory", actual: str = "plant",
                   forces: bool = False, fmt: str | None = None,
                   dpi: int | None = None) -> Path:
    """Draw the run figure (run_figure) into ``out`` or RESULTS_DIR/path_error.FMT
    (figure_file says which format) at ``dpi`` (default DEFAULT_DPI); returns the file
    written."""
    import matplotlib.pyplot as plt

    target = figure_file(results_dir, out, fmt)
    fig = run_figure(results_dir, reference, actual, forces)
    try:
        with matplotlib_vector():
            fig.savefig(target, dpi=dpi or DEFAULT_DPI)
    except OSError as exc:
        raise ResultsError(f"{target}: cannot write the figure ({exc.strerror or exc})") \
            from None
    finally:
        plt.close(fig)
    return target


def matplotlib_vector():
    """matplotlib's settings for vector output (_VECTOR), for one savefig."""
    import matplotlib

    return matplotlib.rc_context(_VECTOR)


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
    """Z error (µm) over time of several runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for i, (label, header, data) in enumerate(runs):
        t = data[:, 0]
        ez = (_signal(header, data, "plant.z") - _signal(header, data, "trajectory.z")) * 1e6
        ax.plot(t, ez, color=f"C{i}", lw=1,
                label=f"{label} (rms {np.sqrt(np.mean(ez ** 2)):.0f} {UM})")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"Z - Z_ref [{UM}]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
