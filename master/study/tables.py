"""``tables.md``: our sweep laid out as the paper's Tables I and II, the paper's values beside.

With a ``law`` axis each cell shows the paper's value, ours with the paper's law and ours
with the improved one; static and dynamic (the paper's figures), then the bias and the
tracking error (ours only), each as mean ± 95 % confidence half-width over the seeds.
"""
from __future__ import annotations

import math

from orthoglide.params import FIELDS, META

from . import paper
from .findings import Finding

#: (label, table column) of the figures shown per cell
_METRICS = (("static", "static_um"), ("dynamic", "dynamic_um"), ("bias", "bias_um"),
            ("tracking mean", "tracking_mean_um"), ("tracking std", "tracking_std_um"))


def _num(row, col: str) -> str:
    if row is None:
        return "-"
    mean, ci = row.get(col), row.get(f"{col}_ci95")
    if mean is None:
        return "failed" if row.get("n_failed") else "-"
    txt = f"{mean:.0f}" + (f" ± {ci:.0f}" if ci is not None else "")
    if row.get("n_failed"):
        txt += f" ({row['n_failed']} failed)"
    return txt


def _laws(rows) -> list[str | None]:
    laws = [law for law in ("paper", "improved") if any(r.get("law") == law for r in rows)]
    return laws or [None]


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
    laws = _laws(mine)
    head = "| identification | figure | " + " | ".join(
        f"{paper.CONTROLLER_TITLES[c]}, {s:g} um" for c, s in cols) + " |"
    lines = [f"### {title}", "", head, "|" + "---|" * (len(cols) + 2)]
    for ident in idents:
        first = True
        for k, (label, col) in enumerate(_METRICS):
            variants = ([("paper", None)] if k < 2 else []) + [(law, law) for law in laws]
            for name, law in variants:
                cells = []
                for c, s in cols:
                    if name == "paper" and law is None:
                        pv = paper.value(trajectory, c, s, ident)
                        cells.append(str(pv[k]) if pv else "-")
                        continue
                    row = next((r for r in mine if r["controller"] == c
                                and r["identification"] == ident
                                and r["sensor_accuracy_um"] == s
                                and r.get("law") == law), None)
                    cells.append(_num(row, col))
                who = "the paper" if law is None and name == "paper" else \
                    (f"ours, {law} law" if law else "ours")
                lines.append(f"| {ident if first else ''} | {label}: {who} | "
                             + " | ".join(cells) + " |")
                first = False
    return "\n".join(lines) + "\n"


def comparison_md(rows: list[dict]) -> str:
    """How far ours are from the paper's numbers, per law: the geometric mean of the
    ratio ours / paper of the static and the dynamic errors over the cells."""
    out = ["| law | cells | static: ours / paper (geometric mean) | dynamic: ours / paper |",
           "|---|---|---|---|"]
    for law in _laws(rows):
        ratios = {"static": [], "dynamic": []}
        for r in rows:
            if r.get("law") != law:
                continue
            pv = paper.value(r["trajectory"], r["controller"], r["sensor_accuracy_um"],
                             r["identification"])
            if pv is None:
                continue
            for k, name in enumerate(("static", "dynamic")):
                v = r.get(f"{name}_um")
                if v:
                    ratios[name].append(v / pv[k])
        if not ratios["static"]:
            continue
        gm = {n: math.exp(sum(map(math.log, v)) / len(v)) for n, v in ratios.items() if v}
        out.append(f"| {law or '-'} | {len(ratios['static'])} | {gm['static']:.2f} "
                   f"(range {min(ratios['static']):.2f} to {max(ratios['static']):.2f}) | "
                   f"{gm.get('dynamic', float('nan')):.2f} |")
    return "\n".join(out) + "\n"


def assumptions_md(scenarios) -> str:
    """What the cells' scenarios assume where the paper is silent, with the values used
    (one row per value; the first scenario gives the plant's)."""
    lines = ["| assumption | value |", "|---|---|"]
    for row in dict.fromkeys(r for sc in scenarios for r in _assumption_rows(sc)):
        lines.append(row)
    return "\n".join(lines) + "\n"


def _assumption_rows(sc) -> list[str]:
    plant = next((c for c in sc.components if c.kind == "plant"), None)
    lines = []
    if plant is not None:
        for f in FIELDS:
            if "ASSUMPTION" in META[f]["description"]:
                lines.append(f"| plant {f}: {META[f]['description'].replace(', ASSUMPTION', '')}"
                             f" | {plant.value(f):g} {META[f]['unit']} |")
    for c in sc.components:
        if c.kind == "camera":
            lines.append(f"| camera latency | {float(c.value('latency')) * 1e3:g} ms |")
        if c.kind == "trajectory":
            lines.append(f"| settle time (the loop holds the start pose before the trajectory)"
                         f" | {float(c.value('t_start')):g} s |")
    ctrl = sc.spec.get("components", {}).get(sc.controller or "", {})
    if ctrl.get("identification"):
        lines.append(_identification_row(ctrl["identification"]))
    shape = next((str(c.value("shape")) for c in sc.components if c.kind == "trajectory"),
                 sc.name)
    lines.append(f"| metrics window ({shape}) | from {sc.window[0]:g} s to {sc.window[1]:g} s |")
    return lines


#: what an identification error's size is, by its distribution (params.perturbed)
_SIZE_IS = {"normal": "a Gaussian error whose standard deviation is the size",
            "uniform": "an error uniform within plus or minus the size",
            "sign": "an error of the full size with a random sign"}


def _identification_row(given: dict) -> str:
    """The identification errors a controller's model is given, as the scenario resolves
    them (the distribution's default included), with the levels' sizes."""
    from orthoglide.params import IDENTIFICATION_LEVELS

    from .identification import IdentificationSpec

    ident = IdentificationSpec.model_validate(given)
    sizes = ", ".join(f"{IDENTIFICATION_LEVELS[level][0] * 1e6:g} um / "
                      f"{IDENTIFICATION_LEVELS[level][1]:.0%} ({level})"
                      for level in ("classical", "accurate"))
    return (f"| identification errors | {ident.distribution} distribution "
            f"({_SIZE_IS[ident.distribution]}), size {sizes}, on each leg's geometric "
            "parameters and every mass, inertia and friction coefficient of the controller's "
            "model |")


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
    two = "law" in rows[0]
    parts = [
        f"# {meta.get('name', 'sweep')}: the paper's Tables I and II",
        "",
        "Position error in um: ours as mean ± 95 % confidence half-width over "
        f"{meta.get('seeds')} seeds, beside the paper's value. Static = mean of the error "
        "over the trajectory, dynamic = its standard deviation (the paper's two figures); "
        "bias = norm of the mean error vector, tracking = the error with that mean removed "
        "(its mean and standard deviation). Sensor accuracy: encoder resolution for the first "
        "three schemes, camera noise (sigma) for the vision-based one."
        + (" Two variants of every control law: **paper** (the schemes of the paper's "
           "Figs. 2-5: each measurement compared with the reference of the current instant, "
           "the model of eq. (9) with no friction term, velocities by backward differences, "
           "no computation delay) and **improved** (ours: delay compensation, which compares "
           "each measurement and velocity estimate with the reference of its own instant, and "
           "the model's friction fed forward at the reference velocities). The paper's "
           "findings are read on the paper law." if two else ""),
        "",
        table_md(rows, "square", "Table I: 50 mm square at 3 m/s^2"),
        table_md(rows, "circle", "Table II: 50 mm circle at 3 m/s^2 (peak total acceleration)"),
        "### Ours against the paper's numbers",
        "",
        comparison_md(rows),
        "## The paper's findings in our numbers (paper law)",
        "",
        "| finding | scope | holds | numbers |",
        "|---|---|---|---|",
    ]
    for f in findings:
        parts.append(f"| {f.statement} | {f.scope} | {'yes' if f.holds else '**no**'} | "
                     f"{f.detail} |")
    parts += ["", "How each of the paper's words is read: " + meta.get("readings", ""), ""]
    if meta.get("assumptions"):
        parts += ["## Where the paper is silent: what these runs assume", "",
                  meta["assumptions"], ""]
    parts += [meta.get("notes", "").strip(), "",
              f"Runs: {meta.get('runs')} ({meta.get('failed', 0)} failed), wall time "
              f"{meta.get('wall_time_s', 0):.1f} s on {meta.get('workers')} worker(s), "
              f"mode {meta.get('mode')}.", ""]
    with open(path, "w") as fh:
        fh.write("\n".join(parts))


__all__ = ["write", "table_md", "comparison_md", "assumptions_md"]
