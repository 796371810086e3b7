"""The ``sweep`` command: check, build, run on Dask, tabulate, draw the figures."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich import box
from rich.table import Table

from . import differences
from . import findings
from . import plot
from . import sweep
from . import tables
from master.cosim import scenario
from master.cosim.errors import ScenarioError
from master.cosim.pipeline import prebuild, simulate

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
        path = (sw.path.parent / f).resolve()
        sc = scenario.load(path)
        items.append((sc.component(sc.controller).label if sc.controller else sc.name, sc))
    out = []
    for label, sc in items:
        res = simulate(sc, mode, fmu_dir)
        if not res.completed:
            raise ScenarioError(f"{sw.path}: figures.{fig.name}: {sc.name} failed: {res.reason}")
        out.append((label, res.columns, res.data))
    return out


def run_sweep(path: Path, out_dir, seeds, scheduler, workers, mode, fmu_dir: Path,
              out, err) -> int:
    sw = sweep.load(path, seeds)
    mode = mode or sw.mode
    target = Path(out_dir) if out_dir else Path("results") / sw.name
    n_workers = workers or os.cpu_count() or 1
    # check the figures' scenario files too, before anything runs
    for fig in sw.figures:
        for f in fig.scenarios or []:
            scenario.load((sw.path.parent / f).resolve())
        if fig.cells and not _cells_matching(sw, fig.cells):
            raise ScenarioError(f"{path}: figures.{fig.name}.cells: no cell matches "
                                f"{fig.cells}")
    out.print(f"[bold]{sw.name}[/]: {len(sw.cells)} cells x {sw.seeds} seeds = {len(sw.runs)} "
              f"runs, {mode} mode, "
              + (f"scheduler {scheduler}" if scheduler else f"{n_workers} local worker(s)"))
    if mode == "fmu":                  # once, before the workers start
        prebuild(sw.kinds, fmu_dir, lambda text: out.print(text, markup=False))
    t0 = time.perf_counter()
    with Progress(TextColumn("runs"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=out, transient=False) as bar:
        task = bar.add_task("runs", total=len(sw.runs))
        rows = sweep.execute(sw, fmu_dir, scheduler, workers, lambda r: bar.advance(task),
                             mode)
    wall = time.perf_counter() - t0
    target.mkdir(parents=True, exist_ok=True)
    sweep.write_csv(target / "runs.csv", rows)
    tab = sweep.table(sw, rows)
    sweep.write_csv(target / "table.csv", tab)
    paper_grid = {"trajectory", "controller", "identification"} <= set(sw.axes)
    found = findings.evaluate(tab) if paper_grid else []
    failed = sum(1 for r in rows if not r.get("completed"))
    tables.write(target / "tables.md", tab, found,
                 {"name": sw.name, "seeds": sw.seeds, "runs": len(rows), "failed": failed,
                  "wall_time_s": wall, "workers": "scheduler" if scheduler else n_workers,
                  "mode": mode, "notes": differences.explain(tab) if paper_grid else "",
                  "readings": " ".join(findings.READINGS) if paper_grid else "",
                  "assumptions": tables.assumptions_md(sw.scenarios.values())
                  if sw.scenarios else ""})
    (target / "sweep.json").write_text(json.dumps(
        {"sweep": sw.name, "file": str(path), "runs": len(rows), "failed": failed,
         "wall_time_s": wall, "workers": n_workers if not scheduler else None,
         "scheduler": scheduler, "mode": mode, "seeds": sw.seeds}, indent=2) + "\n")

    for fig in sw.figures:
        runs = _figure_runs(sw, fig, fmu_dir, mode)
        png = target / f"{fig.name}.png"
        if fig.kind == "paths":
            plot.compare_paths(runs, png, fig.title or fig.name)
        else:
            plot.compare_z_error(runs, png, fig.title or fig.name)
        out.print(f"figure: {png}")

    show = Table(title=f"{sw.name}: position error (um), mean ± 95 % CI over {sw.seeds} seeds",
                 header_style="bold", box=box.SIMPLE_HEAD, pad_edge=False, padding=(0, 1))
    names = [a for a in tab[0] if a in sw.axes]
    for a in names:
        show.add_column(a, no_wrap=True)
    for c in ("sensor", "static", "dynamic"):
        show.add_column(c, justify="right", no_wrap=True)

    def num(v, fmt):
        return "-" if v is None else format(v, fmt)

    for r in tab:
        show.add_row(*[str(r[a]) for a in names], num(r["sensor_accuracy_um"], "g"),
                     num(r["static_um"], ".1f") + (f" ±{r['static_um_ci95']:.0f}"
                                                   if r["static_um_ci95"] else ""),
                     num(r["dynamic_um"], ".1f") + (f" ±{r['dynamic_um_ci95']:.0f}"
                                                    if r["dynamic_um_ci95"] else "")
                     + (f" ({r['n_failed']} failed)" if r["n_failed"] else ""))
    out.print(show)
    for f in found:
        out.print(f"{'holds' if f.holds else 'DOES NOT HOLD'} ({f.scope}): {f.statement}: "
                  f"{f.detail}", markup=False)
    out.print(f"{len(rows)} runs in {wall:.1f} s; {target / 'table.csv'}, "
              f"{target / 'tables.md'}, {target / 'runs.csv'}")
    return failed
