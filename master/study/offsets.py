"""The geometric offset of an imperfect identification along the paper's square and circle.

A controller whose model has identification errors closes its loop on its own model, so
the robot ends up where the *true* model puts the joints that the *estimated* model asks
for. Single-axis and joint-space CTC drive the joints to q = IKM_est(X_ref); Cartesian
CTC drives FKM_est(q) to X_ref, which is the same q. Either way the platform sits at

    A(X_ref) = FKM_true(IKM_est(X_ref)) - X_ref,

the composition computed here (``orthoglide.kernels``' ``ikm`` and ``fkm``, the compiled
body of :func:`orthoglide.model.ikm` / :func:`orthoglide.model.fkm`, in one numba loop over
points and draws). Near the isotropic pose X = (0, 0, a) it is almost a constant
translation; to first order (:func:`first_order`)

    A_x = -(dD4_2 + dD6_2) + da,   A_y = -(dD4_3 + dD6_3) + da,   A_z = -(dD4_1 + dD6_1),

so the offset hardly depends on the shape tracked near that pose: for the same draw a
circle there moves by the square's offset to within about 10 %. The paper's Tables I and
II imply (:func:`paper_offsets`: what a constant offset adds in quadrature to the accurate
identification's error) about 100 um on the square and 72-80 um on the circle, a ratio of
0.71-0.80 that one identification cannot give both.

Draw k of ``offsets(draws, seed)`` is the controller's identification of sweep seed
``seed + k`` (the rng of :mod:`master.study.identification`: ``component_seed(seed + k,
"controller", 1)``), at the ``classical`` level, for every reading of
:data:`orthoglide.params.DISTRIBUTIONS`; the same draw is used on every path. The paths
are the reference sampled at the scenario's rate (400 Hz) over its metrics window
(``scenarios/square_joint_ctc.yaml``, ``circle_joint_ctc.yaml``), and for two variants of
the circle (100 mm diameter from the same start; 50 mm centred on the isotropic pose) over
the whole shape.

    python -m master.study.offsets [--draws N] [--seed S]
"""
from __future__ import annotations

import argparse
import functools
import math
import sys
import textwrap
from pathlib import Path

import numpy as np
from numba import njit

from orthoglide import kernels
from orthoglide import trajectory as traj
from orthoglide.interface import TRAJECTORY
from orthoglide.model import ModelError
from orthoglide.params import DISTRIBUTIONS, FIELDS, IDENTIFICATION_LEVELS, Params, perturbed
from orthoglide.status import OK, STATUS_TEXT

from master.library.shipped import SCENARIOS

from . import paper

SQUARE = SCENARIOS / "square_joint_ctc.yaml"
CIRCLE = SCENARIOS / "circle_joint_ctc.yaml"
#: the paths, in the table's order: label -> what it is
PATHS = {
    "square": "the paper's 50 mm square (square_joint_ctc.yaml, metrics window)",
    "circle": "the paper's 50 mm circle (circle_joint_ctc.yaml, metrics window)",
    "circle D100": "the circle at 100 mm diameter, same start (whole shape)",
    "circle at iso": "the 50 mm circle centred on the isotropic pose (whole shape)",
}
#: the encoder schemes (both of the paper's encoder columns hold the same numbers)
ENCODER_SCHEMES = paper.ENCODER_SCHEMES
_GEO = ("D4_1", "D4_2", "D4_3", "D6_1", "D6_2", "D6_3", "a")
_I = {n: FIELDS.index(n) for n in _GEO}
UM = 1e6


# ------------------------------------------------------------------------------ the offset
@njit(cache=True)
def _offsets(X, p_true, p_est):
    """A[j, i] = FKM(IKM(X[i], p_est[j]), p_true) - X[i], and the worst kernel status."""
    n, m = X.shape[0], p_est.shape[0]
    out = np.empty((m, n, 3))
    worst = 0
    for j in range(m):
        for i in range(n):
            q1, q2, q3, s1 = kernels.ikm(X[i, 0], X[i, 1], X[i, 2], p_est[j])
            x, y, z, s2 = kernels.fkm(q1, q2, q3, p_true)
            worst = max(worst, s1, s2)
            out[j, i, 0] = x - X[i, 0]
            out[j, i, 1] = y - X[i, 1]
            out[j, i, 2] = z - X[i, 2]
    return out, worst


def offset(X, true: Params, estimates) -> np.ndarray:
    """A = FKM_true(IKM_est(X)) - X (m) for poses X (n, 3) and estimates (Params or their
    arrays, m of them): shape (m, n, 3)."""
    X = np.ascontiguousarray(np.atleast_2d(X), dtype=float)
    P = np.ascontiguousarray([e.to_array() if isinstance(e, Params) else e
                              for e in estimates], dtype=float)
    A, worst = _offsets(X, true.to_array(), P)
    if worst != OK:
        raise ModelError(f"offset: {STATUS_TEXT[worst]} (estimated or true model)")
    return A


def first_order(true: Params, est: Params) -> np.ndarray:
    """A at the isotropic pose to first order in the errors d = est - true (m)."""
    d = {n: getattr(est, n) - getattr(true, n) for n in _GEO}
    return np.array([-(d["D4_2"] + d["D6_2"]) + d["a"], -(d["D4_3"] + d["D6_3"]) + d["a"],
                     -(d["D4_1"] + d["D6_1"])])


# ------------------------------------------------------------------------------ the paths
@functools.lru_cache(maxsize=None)
def _scenario(path: Path):
    from master.cosim import scenario

    return scenario.load(path)


def path_of(path: Path = SQUARE, size: float | None = None, centred: bool = False,
            whole: bool = False) -> tuple[np.ndarray, Params]:
    """The reference of a scenario sampled at its rate over its metrics window (``whole``:
    from the start of the motion to its end), and the plant's (true) parameters.
    ``size`` replaces the shape's size; ``centred`` moves a circle's centre onto the
    isotropic pose (the circle starts at centre - (R, 0, 0))."""
    sc = _scenario(path)
    given = dict(sc.component("trajectory").parameters)
    tp = {v.name: v.start for v in TRAJECTORY if v.causality == "parameter"} | given
    plant = sc.component("plant").parameters
    true = Params(**{k: float(v) for k, v in plant.items() if k in FIELDS})
    size = float(tp["size"]) if size is None else size
    start = np.array([tp["x0"], tp["y0"], tp["z0"]], dtype=float)
    if centred:
        if tp["shape"] != "circle":
            raise ValueError("centred: only a circle")
        start = true.isotropic_pose - (size / 2, 0.0, 0.0)
    shape = traj.make(str(tp["shape"]), start, size, float(tp["peak_accel"]),
                      float(tp["t_start"]), float(tp["max_speed"]))
    lo, hi = (shape.t_start, shape.t_end) if whole else sc.window
    n = np.arange(math.ceil(lo * sc.rate_hz - 1e-9), math.floor(hi * sc.rate_hz + 1e-9) + 1)
    X = np.array([shape.evaluate(t)[0] for t in sc.time(n)])
    return X, true


def paths() -> tuple[dict[str, np.ndarray], Params]:
    """The four paths of :data:`PATHS` and the true parameters (the plant's)."""
    sq, true = path_of(SQUARE)
    ci, true_c = path_of(CIRCLE)
    if true_c != true:
        raise ValueError("the square's and the circle's plants differ")
    return {"square": sq, "circle": ci,
            "circle D100": path_of(CIRCLE, size=0.10, whole=True)[0],
            "circle at iso": path_of(CIRCLE, centred=True, whole=True)[0]}, true


def estimates(true: Params, reading: str, draws: int, seed: int = 0,
              level: str = "classical") -> list[Params]:
    """The controller's identification of sweep seeds seed .. seed + draws - 1."""
    from master.cosim.scenario import component_seed

    geo, dyn = IDENTIFICATION_LEVELS[level]
    return [perturbed(true, geo, dyn, np.random.default_rng(
        component_seed(seed + k, "controller", 1)), reading) for k in range(draws)]


# ------------------------------------------------------------------------------ the paper
#: what the paper's Tables I and II imply (:func:`master.study.paper.implied_offsets`)
paper_offsets = paper.implied_offsets


def common_offset() -> dict:
    """The one offset c (um) that, added in quadrature to the paper's accurate static
    errors, best fits (least worst deviation) its six classical encoder cells."""
    cells = [(paper.value(tr, c, paper.SENSOR_UM[c][1], "classical")[0],
              paper.value(tr, c, paper.SENSOR_UM[c][1], "accurate")[0], tr, c)
             for tr in ("square", "circle") for c in ENCODER_SCHEMES]
    grid = np.arange(0.0, 200.0, 0.01)
    dev = np.array([np.sqrt(ac ** 2 + grid ** 2) - cl for cl, ac, _, _ in cells])
    k = int(np.argmin(np.abs(dev).max(axis=0)))
    return {"offset_um": float(grid[k]), "max_dev_um": float(np.abs(dev[:, k]).max()),
            "deviation_um": {(tr, c): float(dev[i, k]) for i, (_, _, tr, c) in enumerate(cells)}}


# ------------------------------------------------------------------------------ the study
def offsets(draws: int = 200, seed: int = 0) -> dict:
    """Per reading and path: the path-mean |A| (um) averaged over draws, its 10-90 %
    range, and the per-draw ratio path / square (min, median, max); the paper's implied
    offsets and the common offset that fits both tables.

    Returns {"draws", "seed", "rows": [dict(reading, path, mean_um, p10_um, p90_um,
    ratio_min, ratio_median, ratio_max)], "per_draw": {(reading, path): array of the
    path-mean |A| in um}, "paper": :func:`paper_offsets`, "common": :func:`common_offset`}.
    """
    P, true = paths()
    rows, per_draw = [], {}
    for reading in DISTRIBUTIONS:
        est = estimates(true, reading, draws, seed)
        for name, X in P.items():
            per_draw[(reading, name)] = np.linalg.norm(offset(X, true, est), axis=2).mean(
                axis=1) * UM
        sq = per_draw[(reading, "square")]
        for name in P:
            v = per_draw[(reading, name)]
            r = v / sq
            rows.append(dict(reading=reading, path=name, mean_um=float(v.mean()),
                             p10_um=float(np.percentile(v, 10)),
                             p90_um=float(np.percentile(v, 90)), ratio_min=float(r.min()),
                             ratio_median=float(np.median(r)), ratio_max=float(r.max())))
    return {"draws": draws, "seed": seed, "rows": rows, "per_draw": per_draw,
            "paper": paper_offsets(), "common": common_offset()}


def report(res: dict) -> str:
    """The study as plain aligned text, with a conclusion computed from it."""
    out = [f"Offset A = FKM_true(IKM_est(X_ref)) - X_ref, classical identification "
           f"({IDENTIFICATION_LEVELS['classical'][0] * UM:.0f} um), {res['draws']} draws "
           f"(sweep seeds {res['seed']}..{res['seed'] + res['draws'] - 1}); um", ""]
    head = (f"{'reading':8s} {'path':14s} {'mean |A|':>9s} {'p10-p90':>11s}   "
            f"{'ratio to square, per draw: min':>30s} {'median':>7s} {'max':>6s}")
    out += [head, "-" * len(head)]
    last = None
    for r in res["rows"]:
        shown = r["reading"] if r["reading"] != last else ""
        last = r["reading"]
        out.append(f"{shown:8s} {r['path']:14s} {r['mean_um']:9.1f} "
                   f"{r['p10_um']:5.0f}-{r['p90_um']:<5.0f}   {r['ratio_min']:30.3f} "
                   f"{r['ratio_median']:7.3f} {r['ratio_max']:6.3f}")
    out += ["", "paths:"] + [f"  {k:14s} {v}" for k, v in PATHS.items()] + [""]
    po, co = res["paper"], res["common"]
    titles = {"single_axis": "Single-axis", "joint_ctc": "Joint CTC",
              "cartesian_ctc": "Cartesian CTC"}

    def line(label, values, fmt):
        return f"{label:16s}" + "".join(f"{v:{fmt}}" for v in values)

    out.append("Paper: implied offset sqrt(classical^2 - accurate^2) of the static error, um")
    out.append(f"{'':16s}" + "".join(f"{titles[c]:>15s}" for c in ENCODER_SCHEMES))
    for tr in ("square", "circle"):
        out.append(line(tr, [po[(tr, c)] for c in ENCODER_SCHEMES], "15.1f"))
    ratio = [po[("circle", c)] / po[("square", c)] for c in ENCODER_SCHEMES]
    out.append(line("circle/square", ratio, "15.3f"))
    out.append(f"One offset c for all six classical cells, sqrt(accurate^2 + c^2): "
               f"c = {co['offset_um']:.1f} um; fit - paper, um:")
    for tr in ("square", "circle"):
        out.append(line(tr, [co["deviation_um"][(tr, c)] for c in ENCODER_SCHEMES], "+15.1f")
                   + (f"   (worst {co['max_dev_um']:.1f})" if tr == "circle" else ""))
    out.append(f"P(circle/square <= {max(ratio):.3f}), independent draws (i != j): "
               + ", ".join(f"{k} {v:.2f}" for k, v in independent(res).items()))
    out.append(f"{'':20s}with the same draw (i = j): "
               + ", ".join(f"{k} {v:.2f}" for k, v in independent(res, same=True).items()))
    out += ["", textwrap.fill(conclusion(res), 92)]
    return "\n".join(out)


def independent(res: dict, same: bool = False) -> dict[str, float]:
    """Per random reading, the share of (square draw i, circle draw j), i != j, whose
    ratio circle / square is at most the paper's largest (what two independent
    identifications, one per table, would give); ``same``: of the pairs i = j."""
    po = res["paper"]
    top = max(po[("circle", c)] / po[("square", c)] for c in ENCODER_SCHEMES)
    out = {}
    for reading in DISTRIBUTIONS:
        if reading == "shared":
            continue
        sq, ci = res["per_draw"][(reading, "square")], res["per_draw"][(reading, "circle")]
        r = ci[None, :] / sq[:, None]
        pick = np.eye(len(sq), dtype=bool)
        pick = pick if same else ~pick
        out[reading] = float(np.mean(r[pick] <= top)) if pick.any() else float("nan")
    return out


def conclusion(res: dict) -> str:
    rows = [r for r in res["rows"] if r["path"] == "circle"]
    drawn = [r for r in rows if r["reading"] != "shared"]
    lo, hi = min(r["ratio_min"] for r in drawn), max(r["ratio_max"] for r in drawn)
    alt = [r for r in res["rows"] if r["path"] in ("circle D100", "circle at iso")
           and r["reading"] != "shared"]
    alo, ahi = min(r["ratio_min"] for r in alt), max(r["ratio_max"] for r in alt)
    sh = next(r for r in rows if r["reading"] == "shared")
    po = res["paper"]
    pr = [po[("circle", c)] / po[("square", c)] for c in ENCODER_SCHEMES]
    co = res["common"]
    ind = independent(res)
    circles = [k for k in PATHS if k != "square"]
    n_all = sum(len(res["per_draw"][(r["reading"], p)]) for r in drawn for p in circles)
    n_low = sum(int(np.sum(res["per_draw"][(r["reading"], p)]
                           <= max(pr) * res["per_draw"][(r["reading"], "square")]))
                for r in drawn for p in circles)
    return (
        f"Conclusion: for the same identification draw, the offset on the paper's circle is "
        f"{lo:.3f}-{hi:.3f} times the offset on the square over every random reading "
        f"({', '.join(r['reading'] for r in drawn)}; {res['draws']} draws each), and "
        f"{alo:.3f}-{ahi:.3f} times for a 100 mm circle or a circle centred on the isotropic "
        f"pose; the fixed 'shared' set gives {sh['ratio_median']:.3f}. The paper's tables "
        f"imply a ratio of {min(pr):.3f}-{max(pr):.3f} (circle "
        f"{min(po[('circle', c)] for c in ENCODER_SCHEMES):.0f}-"
        f"{max(po[('circle', c)] for c in ENCODER_SCHEMES):.0f} um against square "
        f"{min(po[('square', c)] for c in ENCODER_SCHEMES):.0f}-"
        f"{max(po[('square', c)] for c in ENCODER_SCHEMES):.0f} um), which {n_low} of the "
        f"{n_all} (draw, circle) pairs reach: near the isotropic pose the offset is an "
        f"almost constant translation, so the circle's shape, size and placement do not "
        f"change it. Either the paper's two tables come from different identification "
        f"draws (independent draws give a ratio that low in "
        f"{min(ind.values()):.0%}-{max(ind.values()):.0%} of pairs) or their gap is "
        f"single-run noise; one common offset of "
        f"{co['offset_um']:.0f} um fits all six classical encoder cells within "
        f"{co['max_dev_um']:.0f} um.")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m master.study.offsets",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--draws", type=int, default=200, help="identification draws (200)")
    ap.add_argument("--seed", type=int, default=0, help="first sweep seed (0)")
    a = ap.parse_args(argv)
    if a.draws < 1:
        ap.error("--draws: expected at least 1")
    print(report(offsets(a.draws, a.seed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
