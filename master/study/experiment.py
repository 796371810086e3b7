"""The paper's experiment (Sec. IV, Figs. 9 and 10, Table IV): the 60 mm circle at 0.2 m/s
tracked by the Cartesian computed torque with the forward kinematics (encoders) and by the
vision-based computed torque, at the same lowered gains.

By default the vision scheme's camera is the image-level one
(``experiment_circle_vision_ctc_image.yaml``). Table IV gives, for each scheme, the static
(mean |error|) and dynamic (standard deviation) errors along each axis and of the distance,
over the scenario's metrics window, averaged over ``seeds`` runs; Fig. 9 the XY paths and
Fig. 10 the Z errors (seed 0).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from master.cosim import scenario
from master.cosim.errors import RunError
from master.cosim.pipeline import simulate

from . import metrics, plot

SCENARIOS = ("experiment_circle_cartesian_ctc.yaml", "experiment_circle_vision_ctc_image.yaml")
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Scheme:
    label: str                     # the controller kind (and the camera's, for vision)
    scenario: str
    static_um: dict                # axis or "distance" -> um
    dynamic_um: dict
    seeds: int


def axis_errors(res) -> tuple[dict, dict]:
    """Static and dynamic errors (um) per axis and of the distance, over the window."""
    t, err, ref, act = metrics.error_signal(res, full=True)
    static = {a: float(np.mean(np.abs(act[:, i] - ref[:, i])) * 1e6) for i, a in enumerate(AXES)}
    dynamic = {a: float(np.std(act[:, i] - ref[:, i]) * 1e6) for i, a in enumerate(AXES)}
    static["distance"] = float(np.mean(err) * 1e6)
    dynamic["distance"] = float(np.std(err) * 1e6)
    return static, dynamic


def _label(sc) -> str:
    ctrl = sc.component(sc.controller).label if sc.controller else sc.name
    cams = [c.label for c in sc.components if c.label.startswith("camera")]
    return f"{ctrl} ({cams[0]})" if cams and ctrl == "vision_ctc" else ctrl


def run(paths, mode: str = "in-process", fmu_dir: Path | None = None, seeds: int = 3,
        progress=None) -> tuple[list[Scheme], list]:
    """Each scheme's Table IV row, and (label, columns, data) of seed 0 for the figures."""
    schemes, first = [], []
    for path in paths:
        path = Path(path)
        raw = scenario.read_raw(path)
        st, dy = [], []
        for seed in range(seeds):
            sc = scenario.from_dict({**raw, "seed": seed}, path)
            res = simulate(sc, mode, fmu_dir)
            if not res.completed:
                raise RunError(sc.name, res.reason or "failed", res.steps / sc.rate_hz)
            s, d = axis_errors(res)
            st.append(s)
            dy.append(d)
            if seed == 0:
                first.append((_label(sc), res.columns, res.data))
            if progress:
                progress()
        keys = list(st[0])
        schemes.append(Scheme(_label(sc), path.name,
                              {k: float(np.mean([s[k] for s in st])) for k in keys},
                              {k: float(np.mean([d[k] for d in dy])) for k in keys}, seeds))
    return schemes, first


def table4_md(schemes: list[Scheme]) -> str:
    cols = [*AXES, "distance"]
    lines = [f"# Table IV: the experiment's 60 mm circle ({schemes[0].seeds} seed(s))", "",
             "| scheme | " + " | ".join(f"static {c}" for c in cols) + " | "
             + " | ".join(f"dynamic {c}" for c in cols) + " |",
             "|---|" + "---|" * (2 * len(cols))]
    for s in schemes:
        lines.append(f"| {s.label} | " + " | ".join(f"{s.static_um[c]:.0f}" for c in cols)
                     + " | " + " | ".join(f"{s.dynamic_um[c]:.0f}" for c in cols) + " |")
    lines += ["", "Errors in um over each scenario's metrics window: static = mean |error|, "
              "dynamic = its standard deviation, along each axis and of the distance. The "
              "paper gives no numbers for its Table IV; it says the tracking is \"similar in "
              "both cases ... with perhaps a slightly better performance in the vision-based "
              "case\".", ""]
    return "\n".join(lines)


def write(schemes: list[Scheme], first: list, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    md = out / "table4.md"
    md.write_text(table4_md(schemes))
    table = out / "table4.csv"
    cols = [*AXES, "distance"]
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scheme", "scenario", *[f"static_{c}_um" for c in cols],
                    *[f"dynamic_{c}_um" for c in cols]])
        for s in schemes:
            w.writerow([s.label, s.scenario, *[s.static_um[c] for c in cols],
                        *[s.dynamic_um[c] for c in cols]])
    fig9 = plot.compare_paths(first, out / "fig9.png",
                              "Fig. 9: the experiment's 60 mm circle, XY paths")
    fig10 = plot.compare_z_error(first, out / "fig10.png",
                                 "Fig. 10: Z error on the experiment's 60 mm circle")
    return [md, table, fig9, fig10]


__all__ = ["run", "write", "table4_md", "axis_errors", "Scheme", "SCENARIOS"]
