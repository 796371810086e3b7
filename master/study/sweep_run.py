"""The ``sweep`` command: check, build, run on Dask, tabulate, draw the figures."""
from __future__ import annotations

import contextlib
import json
import os
import time
from pathlib import Path

from rich import box
from rich.table import Table
from rich.text import Text

from . import differences
from . import findings
from . import plot
from . import sweep
from . import tables
from master import console
from master.cosim import outlock, results, scenario
from master.cosim.errors import ScenarioError
from master.cosim.pipeline import prebuild, simulate
from master.library.shipped import beside

def _cells_matching(sw: sweep.Sweep, want: dict) -> list:
    def ok(cell):
        d = dict(cell)
        for k, v in want.items():
            vals = v if isinstance(v, list) else [v]
            if d.get(k) not in vals:
                return False
        return True
    return [c for c in sw.cells if ok(c)]


def _figure_runs(sw: sweep.Sweep, fig, fmu_dir: Path, mode: str):
    """(label, columns, data) of each run a figure needs (seed 0 of its cells, or files)."""
    items = []
    if fig.cells:
        for cell in _cells_matching(sw, fig.cells):
            run = next(r for r in sw.runs if r.cell == cell and r.seed == 0)
            label = dict(cell).get("controller", ", ".join(v for _, v in cell))
            items.append((label, scenario.from_dict(run.raw, Path(run.path))))
    for f in fig.scenarios or []:
        sc = scenario.load(beside(sw.path.parent, f))
        items.append((sc.component(sc.controller).label if sc.controller else sc.name, sc))
    out = []
    for label, sc in items:
        res = simulate(sc, mode, fmu_dir)
        if not res.completed:
            raise ScenarioError(f"{sw.path}: figures.{fig.name}: {sc.name} failed: {res.reason}")
        out.append((label, res.columns, res.data))
    return out


#: what a sweep writes into its folder besides its figures (``<figure name>.png``)
FILES = ("runs.jsonl", "runs.csv", "table.csv", "tables.md", "sweep.json")


def _load(path: Path, seeds) -> sweep.Sweep:
    """The sweep file read and checked, with a progress bar while a large grid's cells
    (:data:`master.study.sweep.LARGE_GRID` or more) are checked."""
    with console.progress() as bar:
        task = None

        def checked(done: int, cells: int) -> None:
            nonlocal task
            if cells < sweep.LARGE_GRID:
                return
            if task is None:
                console.info(f"checking {cells} cells ...")
                task = bar.add_task(f"checking {cells} cells", total=cells)
            bar.update(task, completed=done)

        return sweep.load(path, seeds, checked)


def _figure_file(fig) -> str:
    """A figure's file name: its name made one safe file name, a name never a path."""
    return f"{results.safe_name(fig.name, 'figure')}.png"


def _clear(target: Path, sw: sweep.Sweep) -> None:
    """Remove what a sweep before this one left in ``target`` (:data:`FILES`, the figures
    its ``sweep.json`` lists, files named as this sweep's figures), so that the folder's
    files are always one sweep's."""
    try:
        listed = json.loads((target / "sweep.json").read_text()).get("files", [])
        before = [n for n in listed if isinstance(n, str) and n == Path(n).name
                  and not n.startswith(".")]
    except (OSError, ValueError, AttributeError, TypeError):
        before = []
    for name in (*FILES, *before, *(_figure_file(f) for f in sw.figures)):
        (target / name).unlink(missing_ok=True)


def run_sweep(path: Path, out_dir, seeds, scheduler, workers, mode, fmu_dir: Path,
              out, dashboard: bool = False) -> int:
    """Check the sweep file and its figures, then hold the output folder (its previous
    sweep's files removed) for the sweep: ``sweep.json`` says ``running`` from the start
    and how the sweep ended at the end (``completed``, or ``failed`` / ``interrupted``
    with the reason), ``runs.jsonl`` gets each run's line as it ends. Returns the number
    of runs that failed; an OSError that stops the sweep is raised as
    :class:`master.cosim.results.RunStopped`."""
    sw = _load(path, seeds)
    if scheduler is not None:
        sweep.scheduler_address(scheduler)     # its form checked before anything is written
        sweep.local_only(scheduler, workers, dashboard)
    sweep.in_process_problem(((r.path, r.raw) for r in sw.runs), mode or sw.mode,
                             "--mode in-process" if mode else f"{path}: mode: in-process")
    mode = mode or sw.mode
    target = Path(out_dir) if out_dir else results.default_folder(sw.name)
    n_workers = workers or os.cpu_count() or 1
    # check the figures' scenario files too, before anything runs
    for fig in sw.figures:
        for f in fig.scenarios or []:
            scenario.load(beside(sw.path.parent, f))
        if fig.cells and not _cells_matching(sw, fig.cells):
            raise ScenarioError(f"{path}: figures.{fig.name}.cells: no cell matches "
                                f"{fig.cells}")
    with outlock.hold(target, "sweep"):
        info = {"sweep": sw.name, "file": str(path), "status": "running",
                "runs": len(sw.runs), "seeds": sw.seeds, "mode": mode,
                "workers": n_workers if not scheduler else None, "scheduler": scheduler}
        try:
            _clear(target, sw)
            results.write_json(target / "sweep.json", info)
            return _run_into(target, sw, info, scheduler, mode, fmu_dir, out, dashboard)
        except BaseException as exc:
            reason = (results.os_reason(exc) if isinstance(exc, OSError) else
                      str(exc) or type(exc).__name__)
            info.update(status="interrupted" if isinstance(exc, KeyboardInterrupt)
                        else "failed", reason=reason)
            with contextlib.suppress(OSError):
                results.write_json(target / "sweep.json", info)
            if isinstance(exc, OSError):
                raise results.RunStopped(reason) from None
            raise


def _run_into(target: Path, sw: sweep.Sweep, info: dict, scheduler, mode: str,
              fmu_dir: Path, out, dashboard: bool = False) -> int:
    """The sweep's runs, each written to ``runs.jsonl`` as it ends, then its tables,
    figures and final ``sweep.json`` (``info`` completed); returns the runs that failed."""
    workers = info["workers"]
    out.print(Text.assemble((sw.name, "bold"), f": {len(sw.cells)} cells x {sw.seeds} seeds = "
                            f"{len(sw.runs)} runs, {mode} mode, "
                            + (f"scheduler {scheduler}" if scheduler
                               else f"{workers} local worker(s)")))
    if mode == "fmu":                  # once, before the workers start
        prebuild(sw.kinds, fmu_dir, console.info)
    lines = results.LineFile(target / "runs.jsonl")

    def done(i: int, res: dict) -> None:
        lines.write(results.strict_json(sweep.row(sw, sw.runs[i], res)) + "\n")

    t0 = time.perf_counter()
    tally: dict = {}
    try:
        with console.progress() as bar:
            task = bar.add_task("runs", total=len(sw.runs))
            rows = sweep.run_on_dask(sw, fmu_dir, scheduler, workers, lambda r: bar.advance(task),
                                 mode, done=done, report=console.info, dashboard=dashboard,
                                 tally=tally)
    finally:
        lines.close()
    wall = time.perf_counter() - t0
    redone = tally.get("redone", 0)
    if redone:
        lost = tally.get("lost", [])
        console.info(f"{redone} run(s) redone on another worker: "
                     f"{len(lost)} worker(s) lost while running them or holding their "
                     f"results ({', '.join(lost)}); each run is counted once")
    sweep.write_csv(target / "runs.csv", rows)
    tab = sweep.table(sw, rows)
    sweep.write_csv(target / "table.csv", tab)
    paper_grid = {"trajectory", "controller", "identification"} <= set(sw.axes)
    failed = sum(1 for r in rows if not r.get("completed"))
    meta = {"name": sw.name, "seeds": sw.seeds, "runs": len(rows), "failed": failed,
            "wall_time_s": wall, "workers": "scheduler" if scheduler else workers,
            "mode": mode, "axes": list(sw.axes)}
    found: dict = {}
    dists: dict = {}
    default = identification_default()
    if paper_grid:
        parts = tables.groups(tab, sw.axes)
        by_run = tables.groups(rows, sw.axes)
        found = {g: findings.evaluate(by_run.get(g, [])) for g in parts}
        dists = distributions(sw)
        first = tables.default_first(parts, dists, default)[0]
        meta.update(notes=differences.explain(parts[first], dists.get(first)),
                    readings=" ".join(findings.READINGS), distributions=dists,
                    default=default,
                    assumptions=tables.assumptions_md(sw.scenarios.values())
                    if sw.scenarios else "")
    tables.write(target / "tables.md", tab, found, meta)
    for fig in sw.figures:
        runs = _figure_runs(sw, fig, fmu_dir, mode)
        png = target / _figure_file(fig)
        if fig.kind == "paths":
            plot.compare_paths(runs, png, fig.title or fig.name)
        else:
            plot.compare_z_error(runs, png, fig.title or fig.name)
        out.print(f"figure: {png}")
    info.update(status="completed", failed=failed, redone=redone,
                lost_workers=tally.get("lost", []), wall_time_s=wall,
                files=[*FILES, *(_figure_file(f) for f in sw.figures)])
    results.write_json(target / "sweep.json", info)
    _show(sw, rows, tab, found, dists, default, wall, target, out, redone)
    return failed


def identification_default() -> str:
    """The distribution a controller's ``identification`` takes where it names none."""
    from .identification import IdentificationSpec

    return IdentificationSpec.model_fields["distribution"].default


def distributions(sw: sweep.Sweep) -> dict[tuple, str | None]:
    """Per group of the sweep's non-paper axes (:func:`tables.groups`), the identification
    distribution its cells' controllers are given (None if they have none)."""
    extra = [a for a in sw.axes if a not in tables.PAPER_AXES]
    out: dict[tuple, str | None] = {}
    for run in sw.runs:
        g = tuple((a, dict(run.cell)[a]) for a in extra)
        if g in out:
            continue
        comps = run.raw.get("components") or {}
        ident = next((cs.get("identification") for cs in comps.values()
                      if isinstance(cs, dict) and isinstance(cs.get("identification"), dict)),
                     None)
        out[g] = None if ident is None else ident.get("distribution", identification_default())
    return out


def _show(sw: sweep.Sweep, rows: list, tab: list, found: dict, dists: dict, default: str,
          wall: float, target: Path, out, redone: int = 0) -> None:
    """The sweep's table on the console (a paper grid with readings: the default reading's,
    and a line per reading), its findings and where its files are; ``dists``: each
    group's identification distribution (:func:`distributions`)."""
    parts = tables.groups(tab, sw.axes) if found else {(): tab}
    shown = tables.default_first(parts, dists, default)[0]
    title = f"{sw.name}: position error (um), mean ± 95 % CI over {sw.seeds} seeds"
    if len(parts) > 1:
        title += f" ({', '.join(f'{a} {v}' for a, v in shown)}; every reading: tables.md)"
    show = Table(title=title, header_style="bold", box=box.SIMPLE_HEAD, pad_edge=False,
                 padding=(0, 1))
    names = [a for a in tab[0] if a in sw.axes and a not in dict(shown)]
    for a in names:
        show.add_column(a, no_wrap=True)
    for c in ("sensor", "static", "dynamic"):
        show.add_column(c, justify="right", no_wrap=True)

    def num(v, fmt):
        return "-" if v is None else format(v, fmt)

    for r in parts[shown]:
        show.add_row(*[str(r[a]) for a in names], num(r["sensor_accuracy_um"], "g"),
                     num(r["static_um"], ".1f") + (f" ±{r['static_um_ci95']:.0f}"
                                                   if r["static_um_ci95"] else ""),
                     num(r["dynamic_um"], ".1f") + (f" ±{r['dynamic_um_ci95']:.0f}"
                                                    if r["dynamic_um_ci95"] else "")
                     + (f" ({r['n_failed']} failed)" if r["n_failed"] else ""))
    out.print(show)
    if len(parts) > 1:
        scores = {g: tables.closeness(r) for g, r in parts.items()}
        best = min(scores, key=lambda g: scores[g]["score"])
        for g, c in scores.items():
            gm = "; ".join(f"{t} {c[t]['static_gm']:.2f} static, {c[t]['dynamic_gm']:.2f} "
                           f"dynamic, {len(c[t]['off'])} of {2 * c[t]['cells']} figures off by "
                           f"more than {tables.OFF:g}x" for t in ("square", "circle") if t in c)
            out.print(f"reading {', '.join(v for _, v in g)} ({dists.get(g)}): ours / paper "
                      f"{gm}; score {c['score']:.3f}"
                      + (" (criterion's choice)" if g == best else "")
                      + (" (default)" if dists.get(g) == default else ""), markup=False)
    for f in found.get(shown, []):
        out.print(f"{f.verdict} ({f.scope}): {f.statement}: {f.detail}", markup=False)
    out.print(f"{len(rows)} runs in {wall:.1f} s"
              + (f" ({redone} redone after a lost worker)" if redone else "")
              + f"; {target / 'table.csv'}, "
              f"{target / 'tables.md'}, {target / 'runs.csv'}")
