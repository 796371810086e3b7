"""The paper's qualitative findings, evaluated on a sweep's table.

Each finding is a function of the table rows (as written to ``table.csv``) that returns a
:class:`Finding`: whether it holds in our numbers, and the numbers that decide it. The
tests assert them on a small sweep; ``tables.md`` lists them for the full one.

"Depends on A and hardly on B" is read as: the mean absolute change of the static error
when A goes from its coarse to its fine value is at least twice the change when B does.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Finding:
    name: str
    statement: str
    holds: bool
    detail: str
    scope: str = ""


def _rows(table, **match):
    return [r for r in table if all(r.get(k) == v for k, v in match.items())]


def _effect(table, controller, vary, trajectory=None, metric="static_um"):
    """Mean |change| of ``metric`` when axis ``vary`` changes, other axes held."""
    rows = _rows(table, controller=controller, **({"trajectory": trajectory} if trajectory
                                                 else {}))
    other = [k for k in ("trajectory", "sensor_accuracy_um", "identification") if k != vary]
    groups: dict[tuple, list[float]] = {}
    for r in rows:
        if r.get(metric) is None:
            continue
        groups.setdefault(tuple(r[k] for k in other), []).append(r[metric])
    diffs = [abs(max(v) - min(v)) for v in groups.values() if len(v) == 2]
    return float(np.mean(diffs)) if diffs else float("nan")


def depends(table, controller, on, hardly_on, trajectory=None) -> tuple[bool, str]:
    a = _effect(table, controller, on, trajectory)
    b = _effect(table, controller, hardly_on, trajectory)
    ok = bool(np.isfinite(a) and np.isfinite(b) and a >= 2.0 * b)
    return ok, f"change with {on}: {a:.1f} um, with {hardly_on}: {b:.1f} um"


_AXIS = {"sensor": "sensor_accuracy_um", "identification": "identification"}


def vision_depends_on_camera(table, trajectory=None) -> Finding:
    ok, detail = depends(table, "vision_ctc", _AXIS["sensor"], _AXIS["identification"],
                         trajectory)
    return Finding("vision_sensor", "the vision-based scheme's errors depend on camera "
                   "accuracy and hardly on identification", ok, detail, trajectory or "both")


def encoder_schemes_depend_on_identification(table, trajectory=None) -> list[Finding]:
    out = []
    for c in ("single_axis", "joint_ctc", "cartesian_ctc"):
        ok, detail = depends(table, c, _AXIS["identification"], _AXIS["sensor"], trajectory)
        out.append(Finding(f"{c}_identification", f"{c} depends on identification and hardly "
                           "on encoder resolution", ok, detail, trajectory or "both"))
    return out


def vision_most_accurate_on_square(table, identification: str) -> Finding:
    """With the 10 um camera, vision's static error is below every other scheme's (with
    either encoder resolution), at one identification level."""
    vis = _rows(table, trajectory="square", controller="vision_ctc", sensor_accuracy_um=10.0,
                identification=identification)
    others = [r for r in _rows(table, trajectory="square", identification=identification)
              if r["controller"] != "vision_ctc" and r.get("static_um") is not None]
    if not vis or vis[0].get("static_um") is None or not others:
        return Finding("vision_best", "vision most accurate on the square", False,
                       "cells missing", identification)
    v = vis[0]["static_um"]
    best = min(others, key=lambda r: r["static_um"])
    ok = v < best["static_um"]
    return Finding("vision_best", "with the 10 um camera the vision-based scheme is the most "
                   "accurate on the square", ok,
                   f"vision {v:.1f} um; best other: {best['controller']} "
                   f"({best['sensor_accuracy_um']:g} um sensor) {best['static_um']:.1f} um",
                   identification)


def single_axis_overshoots(table, identification: str) -> Finding:
    """At each sensor level (coarse, fine) of one identification level, single-axis runs
    past the square's first corner further than each other scheme at the same level
    (start_overshoot_um, mean over seeds). The paper reads it off its Fig. 6 (classical
    identification)."""
    rows = _rows(table, trajectory="square", identification=identification)
    ok = True
    parts = []
    for level in (0, 1):                    # 0 = coarse, 1 = fine
        def at_level(r):
            accs = sorted({x["sensor_accuracy_um"] for x in rows
                           if x["controller"] == r["controller"]}, reverse=True)
            return len(accs) > level and r["sensor_accuracy_um"] == accs[level]
        here = [r for r in rows if at_level(r) and r.get("start_overshoot_um") is not None]
        sa = [r for r in here if r["controller"] == "single_axis"]
        rest = [r for r in here if r["controller"] != "single_axis"]
        if not sa or not rest:
            ok = False
            continue
        top = max(rest, key=lambda r: r["start_overshoot_um"])
        if sa[0]["start_overshoot_um"] <= top["start_overshoot_um"]:
            ok = False
        parts.append(f"{'coarse' if level == 0 else 'fine'} sensors: single-axis "
                     f"{sa[0]['start_overshoot_um']:.0f} um, next {top['controller']} "
                     f"{top['start_overshoot_um']:.0f} um")
    return Finding("single_axis_overshoot", "the single-axis scheme overshoots at the start "
                   "of the square more than the others", ok and bool(parts), "; ".join(parts),
                   identification)


def evaluate(table) -> list[Finding]:
    """Every finding the paper states, on a full table."""
    out = [vision_depends_on_camera(table)]
    out += encoder_schemes_depend_on_identification(table)
    out += [vision_most_accurate_on_square(table, "classical"),
            vision_most_accurate_on_square(table, "accurate"),
            single_axis_overshoots(table, "classical"),
            single_axis_overshoots(table, "accurate")]
    return out
