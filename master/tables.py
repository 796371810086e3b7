"""``tables.md``: our sweep laid out as the paper's Tables I and II, the paper's values beside."""
from __future__ import annotations

from . import paper
from .findings import Finding


def _cell(row, metric: str, paper_value) -> str:
    if row is None:
        return "-"
    mean, ci = row.get(f"{metric}_um"), row.get(f"{metric}_um_ci95")
    if mean is None:
        return f"failed ({paper_value})" if paper_value is not None else "failed"
    txt = f"{mean:.0f}" + (f" ± {ci:.0f}" if ci is not None else "")
    if row.get("n_failed"):
        txt += f" ({row['n_failed']} failed)"
    return txt + (f" ({paper_value})" if paper_value is not None else "")


def table_md(rows: list[dict], trajectory: str, title: str) -> str:
    mine = [r for r in rows if r.get("trajectory") == trajectory]
    if not mine:
        return ""
    controllers = [c for c in paper.CONTROLLER_TITLES if any(r["controller"] == c for r in mine)]
    cols = []
    for c in controllers:
        sens = sorted({r["sensor_accuracy_um"] for r in mine if r["controller"] == c},
                      reverse=True)
        cols += [(c, s) for s in sens]
    idents = [i for i in ("classical", "accurate") if any(r["identification"] == i for r in mine)]
    head = "| identification | metric | " + " | ".join(
        f"{paper.CONTROLLER_TITLES[c]}, {s:g} um" for c, s in cols) + " |"
    lines = [f"### {title}", "", head, "|" + "---|" * (len(cols) + 2)]
    for ident in idents:
        for k, metric in enumerate(("static", "dynamic")):
            cells = []
            for c, s in cols:
                row = next((r for r in mine if r["controller"] == c and r["identification"] ==
                            ident and r["sensor_accuracy_um"] == s), None)
                pv = paper.value(trajectory, c, s, ident)
                cells.append(_cell(row, metric, pv[k] if pv else None))
            label = ident if k == 0 else ""
            lines.append(f"| {label} | {metric} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def generic_md(rows: list[dict]) -> str:
    """Every column of the table, for a grid that is not the paper's."""
    cols = [c for c in rows[0] if c not in ("failure",)]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join("-" if r[c] is None else
                                       (f"{r[c]:.1f}" if isinstance(r[c], float) else str(r[c]))
                                       for c in cols) + " |")
    return "\n".join(lines) + "\n"


def write(path, rows: list[dict], findings: list[Finding], meta: dict) -> None:
    if not rows or not {"trajectory", "controller", "identification"} <= set(rows[0]):
        with open(path, "w") as fh:
            fh.write(f"# {meta.get('name', 'sweep')}\n\nPosition error in um, mean over "
                     f"{meta.get('seeds')} seeds (ci95: 95 % confidence half-width).\n\n"
                     + (generic_md(rows) if rows else "") +
                     f"\nRuns: {meta.get('runs')} ({meta.get('failed', 0)} failed), wall time "
                     f"{meta.get('wall_time_s', 0):.1f} s, mode {meta.get('mode')}.\n")
        return
    parts = [
        f"# {meta.get('name', 'sweep')}: the paper's Tables I and II",
        "",
        "Position error in um: ours as mean ± 95 % confidence half-width over "
        f"{meta.get('seeds')} seeds, the paper's value in brackets. Static = mean of the "
        "error over the trajectory, dynamic = its standard deviation. Sensor accuracy: "
        "encoder resolution for the first three schemes, camera noise (sigma) for the "
        "vision-based one.",
        "",
        table_md(rows, "square", "Table I: 50 mm square at 3 m/s^2"),
        table_md(rows, "circle", "Table II: 50 mm circle at 3 m/s^2 (peak total acceleration)"),
        "## The paper's findings in our numbers",
        "",
        "| finding | scope | holds | numbers |",
        "|---|---|---|---|",
    ]
    for f in findings:
        parts.append(f"| {f.statement} | {f.scope} | {'yes' if f.holds else '**no**'} | "
                     f"{f.detail} |")
    parts += ["", meta.get("notes", "").strip(), "",
              f"Runs: {meta.get('runs')} ({meta.get('failed', 0)} failed), wall time "
              f"{meta.get('wall_time_s', 0):.1f} s on {meta.get('workers')} worker(s), "
              f"mode {meta.get('mode')}.", ""]
    with open(path, "w") as fh:
        fh.write("\n".join(parts))
