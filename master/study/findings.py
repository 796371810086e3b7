"""The paper's qualitative findings, evaluated on a sweep's table.

Each finding is a function of the table rows (as written to ``table.csv``) that returns a
:class:`Finding`: whether it holds in our numbers, and the numbers that decide it. They are
read on the ``paper`` variant of the control laws (rows whose ``law`` is ``paper``, or every
row of a table without a ``law`` axis). The tests assert them on a small sweep;
``tables.md`` lists them for the full one.

Each of the paper's words is given one numeric reading (:data:`READINGS`, printed in
``tables.md``), taken from the paper's own tables.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CLOSE = 0.25
RATIO = 2.0
NOT_SENSOR = 0.10
INSENSITIVE = 0.20
SMALL = 0.60
NOISE = 0.02

ENCODER_SCHEMES = ("single_axis", "joint_ctc", "cartesian_ctc")

#: the reading of each of the paper's words, in the order of the findings
READINGS = (
    f"(a) \"very close\" (single-axis and joint CTC): their static errors differ by at most "
    f"{100 * CLOSE:.0f} % of the larger in every cell (the paper's own gaps: 4 to 16 %).",
    f"(b) \"small improvement\" (Cartesian over joint CTC): a static error lower by more than "
    f"{100 * NOISE:.0f} % (less is what the seeds move) and at most {100 * SMALL:.0f} % in "
    "every cell (the paper: 4 to 38 %); \"vision best on "
    "the square\": with the 10 um camera, a static error below every other scheme's with "
    "either encoder.",
    f"(c) \"depends only on the identification and not the sensors accuracy\": the mean "
    f"change of the static error with identification is at least {RATIO:g} times the "
    f"change with encoder resolution, and the resolution changes it by at most "
    f"{100 * NOT_SENSOR:.0f} % (the paper: 0 %).",
    f"(d) \"depends on the sensor accuracy and seems insensitive to the identification\": "
    f"the change with the camera is at least {RATIO:g} times the change with "
    f"identification, and identification changes the static error by at most "
    f"{100 * INSENSITIVE:.0f} % (the paper: 3 to 4 %).",
    "(e) \"the single-axis presents an overshoot at the beginning\" (Fig. 6, classical "
    "identification): its run past the square's first corner, relative to the run's bias, "
    "is larger than every other scheme's at both sensor levels.",
)


@dataclass(frozen=True)
class Finding:
    name: str
    statement: str
    holds: bool
    detail: str
    scope: str = ""


def paper_rows(table) -> list[dict]:
    """The rows of the paper's law (all rows if the table has no ``law`` column)."""
    return [r for r in table if r.get("law", "paper") == "paper"]


def _rows(table, **match):
    return [r for r in paper_rows(table) if all(r.get(k) == v for k, v in match.items())]


def sensor_levels(table, controller) -> list[float]:
    """The sensor accuracies of a controller's cells, coarse first."""
    return sorted({r["sensor_accuracy_um"] for r in table if r["controller"] == controller},
                  reverse=True)


def cell_value(table, col, trajectory, controller, identification, level, law="paper"):
    """Column ``col`` of one cell, its sensor given as its level (0 coarse, 1 fine), or None
    if the table has no such cell (rows without a ``law`` are the paper's law's)."""
    lv = sensor_levels(table, controller)
    if not 0 <= level < len(lv):
        return None
    for r in table:
        if (r["trajectory"], r["controller"], r["sensor_accuracy_um"], r["identification"],
                r.get("law", "paper")) == (trajectory, controller, lv[level], identification,
                                           law):
            return r.get(col)
    return None


def _effect(table, controller, vary, trajectory=None, metric="static_um"):
    """Mean |change| and mean relative change of ``metric`` when axis ``vary`` changes,
    the other axes held."""
    rows = _rows(table, controller=controller, **({"trajectory": trajectory} if trajectory
                                                 else {}))
    other = [k for k in ("trajectory", "sensor_accuracy_um", "identification") if k != vary]
    groups: dict[tuple, list[float]] = {}
    for r in rows:
        if r.get(metric) is None:
            continue
        groups.setdefault(tuple(r[k] for k in other), []).append(r[metric])
    pairs = [v for v in groups.values() if len(v) == 2]
    if not pairs:
        return float("nan"), float("nan")
    diffs = [abs(v[0] - v[1]) for v in pairs]
    rel = [abs(v[0] - v[1]) / max(v) for v in pairs]
    return float(np.mean(diffs)), float(np.max(rel))


def depends(table, controller, on, hardly_on, trajectory=None,
            max_rel: float | None = None) -> tuple[bool, str]:
    """``on`` changes the static error at least RATIO times more than ``hardly_on``, and
    (with ``max_rel``) ``hardly_on`` changes it by at most that fraction."""
    a, _ = _effect(table, controller, on, trajectory)
    b, rel = _effect(table, controller, hardly_on, trajectory)
    ok = bool(np.isfinite(a) and np.isfinite(b) and a >= RATIO * b)
    detail = f"change with {_NAME[on]}: {a:.1f} um, with {_NAME[hardly_on]}: {b:.1f} um"
    if max_rel is not None:
        ok = ok and bool(rel <= max_rel)
        detail += f" (at most {100 * rel:.0f} % of the error; reading: <= {100 * max_rel:.0f} %)"
    return ok, detail


_SENSOR, _IDENT = "sensor_accuracy_um", "identification"
_NAME = {_SENSOR: "sensor accuracy", _IDENT: "identification"}


def _scope(trajectory):
    return trajectory or "square and circle"


def vision_depends_on_camera(table, trajectory=None) -> Finding:
    ok, detail = depends(table, "vision_ctc", _SENSOR, _IDENT, trajectory, INSENSITIVE)
    return Finding("vision_sensor", "(d) the vision-based scheme depends on camera accuracy "
                   "and seems insensitive to identification", ok, detail, _scope(trajectory))


def encoder_schemes_depend_on_identification(table, trajectory=None) -> list[Finding]:
    out = []
    for c in ENCODER_SCHEMES:
        ok, detail = depends(table, c, _IDENT, _SENSOR, trajectory, NOT_SENSOR)
        out.append(Finding(f"{c}_identification", f"(c) {c} depends on identification and "
                           "not on encoder resolution", ok, detail, _scope(trajectory)))
    return out


def _static(table, trajectory, controller, identification, level):
    """The static error of a cell under the paper's law (see :func:`cell_value`)."""
    return cell_value(table, "static_um", trajectory, controller, identification, level)


def _cells(table, trajectory):
    """(identification, sensor level index) pairs present for a trajectory."""
    idents = sorted({r["identification"] for r in _rows(table, trajectory=trajectory)})
    return [(i, k) for i in idents for k in (0, 1)]


def _cell_pairs(table, trajectory, first, second, judge) -> tuple[bool, list[str]]:
    """Compare two schemes' static errors cell by cell (identification x sensor level):
    ``judge(a, b)`` gives (holds, text) for one cell; holds in all cells and the texts."""
    parts, ok = [], True
    for ident, k in _cells(table, trajectory):
        a = _static(table, trajectory, first, ident, k)
        b = _static(table, trajectory, second, ident, k)
        if a is None or b is None:
            ok = False
            continue
        good, text = judge(a, b)
        ok = ok and good
        parts.append(f"{ident} {'coarse' if k == 0 else 'fine'}: {text}")
    return ok and bool(parts), parts


def single_axis_close_to_joint_ctc(table, trajectory="square") -> Finding:
    """(a) single-axis and joint CTC "very close": relative gap <= CLOSE in every cell."""
    def judge(sa, jc):
        gap = abs(sa - jc) / max(sa, jc)
        return gap <= CLOSE, f"{sa:.0f} vs {jc:.0f} um ({100 * gap:.0f} %)"

    ok, parts = _cell_pairs(table, trajectory, "single_axis", "joint_ctc", judge)
    return Finding("close", f"(a) single-axis and joint CTC are very close (gap <= "
                   f"{100 * CLOSE:.0f} %)", ok, "; ".join(parts), trajectory)


def cartesian_improves_on_joint(table, trajectory="square") -> Finding:
    """(b) Cartesian CTC a small improvement on joint CTC (lower by more than NOISE and at
    most SMALL), in every cell."""
    def judge(cc, jc):
        gain = (jc - cc) / jc
        return NOISE < gain <= SMALL, f"{cc:.0f} vs {jc:.0f} um ({100 * gain:+.0f} % lower)"

    ok, parts = _cell_pairs(table, trajectory, "cartesian_ctc", "joint_ctc", judge)
    return Finding("cartesian_improves", "(b) Cartesian CTC is a small improvement on "
                   f"joint CTC ({100 * NOISE:.0f} to {100 * SMALL:.0f} % lower)", ok,
                   "; ".join(parts), trajectory)


def vision_most_accurate_on_square(table, identification: str) -> Finding:
    """(b) With the 10 um camera, vision's static error is below every other scheme's (with
    either encoder resolution), at one identification level."""
    vis = _rows(table, trajectory="square", controller="vision_ctc", sensor_accuracy_um=10.0,
                identification=identification)
    others = [r for r in _rows(table, trajectory="square", identification=identification)
              if r["controller"] != "vision_ctc" and r.get("static_um") is not None]
    if not vis or vis[0].get("static_um") is None or not others:
        return Finding("vision_best", "(b) vision most accurate on the square", False,
                       "cells missing", identification)
    v = vis[0]["static_um"]
    best = min(others, key=lambda r: r["static_um"])
    ok = v < best["static_um"]
    return Finding("vision_best", "(b) with the 10 um camera the vision-based scheme is the "
                   "most accurate on the square", ok,
                   f"vision {v:.1f} um; best other: {best['controller']} "
                   f"({best['sensor_accuracy_um']:g} um sensor) {best['static_um']:.1f} um",
                   identification)


def single_axis_overshoots(table, identification: str = "classical",
                           levels: tuple[int, ...] = (0, 1)) -> Finding:
    """(e) At each sensor level (coarse, fine) of one identification level, single-axis runs
    past the square's first corner further than each other scheme at the same level
    (start_overshoot_um, relative to each run's bias, mean over seeds). The paper reads it
    off its Fig. 6 (classical identification)."""
    rows = _rows(table, trajectory="square", identification=identification)
    ok = True
    parts = []
    for level in levels:                    # 0 = coarse, 1 = fine
        here = [r for r in rows if r.get("start_overshoot_um") is not None
                and len(sensor_levels(table, r["controller"])) > level
                and r["sensor_accuracy_um"] == sensor_levels(table, r["controller"])[level]]
        sa = [r for r in here if r["controller"] == "single_axis"]
        rest = [r for r in here if r["controller"] != "single_axis"]
        if not sa or not rest:
            ok = False
            continue
        top = max(rest, key=lambda r: r["start_overshoot_um"])
        if sa[0]["start_overshoot_um"] <= top["start_overshoot_um"]:
            ok = False
        parts.append(f"{'coarse' if level == 0 else 'fine'} sensors: single-axis "
                     f"{sa[0]['start_overshoot_um']:.1f} um, next {top['controller']} "
                     f"{top['start_overshoot_um']:.1f} um")
    which = {(0, 1): "", (0,): " (coarse sensors)", (1,): " (fine sensors)"}.get(levels, "")
    return Finding("single_axis_overshoot", "(e) the single-axis scheme overshoots at the "
                   f"start of the square more than the others{which}", ok and bool(parts),
                   "; ".join(parts), identification)


def evaluate(table) -> list[Finding]:
    """Every finding the paper states, on a full table (the paper's law)."""
    trajs = [t for t in ("square", "circle") if _rows(table, trajectory=t)]
    out = [single_axis_close_to_joint_ctc(table, t) for t in trajs]
    out += [cartesian_improves_on_joint(table, t) for t in trajs]
    out += [vision_most_accurate_on_square(table, i) for i in ("classical", "accurate")]
    out += encoder_schemes_depend_on_identification(table)
    out += [vision_depends_on_camera(table), single_axis_overshoots(table, "classical")]
    # a grid without the cells a finding compares (a partial grid) says nothing of it
    return [f for f in out if f.detail and "cells missing" not in f.detail
            and "nan" not in f.detail]
