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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from master.cosim import scenario
from master.cosim.errors import RunError
from master.cosim.pipeline import simulate

from . import camera_models, metrics, plot
from .camera_bench import pm
from .metrics import ci95

SCENARIOS = ("experiment_circle_cartesian_ctc.yaml", "experiment_circle_vision_ctc_image.yaml")
AXES = ("x", "y", "z")
#: the camera models of :mod:`camera_models` run beside the scenario's own camera, their
#: stored values laid over a vision scenario's image camera (named ``camera``)
CAMERA_MODELS = ("mount", "tracker")
#: the camera parameters that decide whether vision and Cartesian CTC come out similar,
#: each with the values its scan runs and what is laid over the camera with it: the
#: mount's natural frequency (at the fitted damping; 0: rigid) sets the dynamic error and
#: whether the loop is stable, the calibration error of the camera's position (m) the
#: static one
SCANS = {
    "mount_fn": ((0.0, 100.0, 50.0, 30.0, 20.0, 15.0, 10.0,
                  camera_models.STORED["mount"]["mount_fn"]),
                 {"mount_zeta": camera_models.STORED["mount"]["mount_zeta"]}),
    "calib_translation": ((0.0, 1e-4, 2e-4, 3.16e-4, 5e-4, 1e-3), {}),
}
UNITS = {"mount_fn": "Hz", "calib_translation": "m"}


@dataclass(frozen=True)
class Scheme:
    label: str                     # the controller kind (and the camera's, for vision)
    scenario: str
    static_um: dict                # axis or "distance" -> um
    dynamic_um: dict
    seeds: int
    failed: str = ""               # a camera model's run that failed: why (its errors NaN)
    static_ci95: dict = field(default_factory=dict)    # 95 % half-widths over the seeds
    dynamic_ci95: dict = field(default_factory=dict)   # (None with one seed)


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


def image_camera(raw: dict) -> dict | None:
    """The parameters of a scenario's image camera named ``camera`` (None: it has none)."""
    cam = (raw.get("components") or {}).get("camera")
    if isinstance(cam, dict) and cam.get("fmu") == "camera_image":
        return cam.setdefault("parameters", {})
    return None


def with_camera(raw: dict, camera: dict) -> dict:
    """The scenario with ``camera`` laid over its image camera's parameters."""
    import copy

    r = copy.deepcopy(raw)
    image_camera(r).update(camera)
    return r


def run(paths, mode: str = "in-process", fmu_dir: Path | None = None, seeds: int = 3,
        progress=None, models=CAMERA_MODELS) -> tuple[list[Scheme], list]:
    """Each scheme's Table IV row, and (label, columns, data) of seed 0 for the figures;
    a scenario with an image camera is run again with each camera model of ``models``
    (:data:`camera_models.STORED` laid over its camera), one row each."""
    from . import camera_models

    schemes, first = [], []
    for path in paths:
        path = Path(path)
        raw = scenario.read_raw(path)
        schemes.append(_scheme(path, raw, mode, fmu_dir, seeds, progress, first))
        if image_camera(raw) is None:
            continue
        for name in models:
            schemes.append(_scheme(path, with_camera(raw, camera_models.STORED[name]), mode,
                                   fmu_dir, seeds, progress, None, f" + {name}"))
    return schemes, first


def scan(path: Path, parameter: str, mode: str = "in-process", fmu_dir: Path | None = None,
         seeds: int = 1, progress=None) -> list[tuple[float, Scheme]]:
    """The vision scenario's Table IV row at each value of ``parameter`` (:data:`SCANS`),
    the rest of its camera the scenario's."""
    path = Path(path)
    raw = scenario.read_raw(path)
    if image_camera(raw) is None:
        raise RunError(path.name, "the scan needs an image camera named camera", 0.0)
    values, base = SCANS[parameter]
    rows = []
    for v in values:
        cam = {**base, parameter: float(v)}
        rows.append((float(v), _scheme(path, with_camera(raw, cam), mode, fmu_dir, seeds,
                                       progress, None, f" + {parameter} = {v:g}")))
    return rows


def scan_md(scanned: dict, cartesian: Scheme | None) -> str:
    """Each scan as a table, the Cartesian CTC's row first."""
    lines = ["# Table IV against the camera parameters that decide vision against "
             "Cartesian CTC (1 seed each; the rest of the camera the scenario's)", ""]
    for parameter, rows in scanned.items():
        extra = f", {SCANS[parameter][1]}" if SCANS[parameter][1] else ""
        lines += [f"## {parameter} ({UNITS[parameter]}{extra})", "",
                  f"| {parameter} ({UNITS[parameter]}) | static distance (um) | dynamic "
                  "distance (um) | static z (um) | dynamic z (um) |", "|---|---|---|---|---|"]
        if cartesian is not None:
            lines.append(f"| Cartesian CTC | {cartesian.static_um['distance']:.0f} "
                         f"| {cartesian.dynamic_um['distance']:.0f} | "
                         f"{cartesian.static_um['z']:.0f} | {cartesian.dynamic_um['z']:.0f} |")
        for v, s in rows:
            if s.failed:
                lines.append(f"| {v:g} | diverged ({s.failed}) | | | |")
                continue
            lines.append(f"| {v:g} | {s.static_um['distance']:.0f} | "
                         f"{s.dynamic_um['distance']:.0f} | {s.static_um['z']:.0f} | "
                         f"{s.dynamic_um['z']:.0f} |")
        lines.append("")
    return "\n".join(lines)


def _scheme(path, raw, mode, fmu_dir, seeds, progress, first, suffix="") -> Scheme:
    """One row; a run of a camera model (``suffix``) that fails gives a row of NaN that
    says why (the scheme's own scenario failing is an error)."""
    st, dy = [], []
    for seed in range(seeds):
        sc = scenario.from_dict({**raw, "seed": seed}, path)
        res = simulate(sc, mode, fmu_dir)
        if not res.completed and suffix:
            nan = {k: float("nan") for k in (*AXES, "distance")}
            if progress:
                for _ in range(seeds - seed):
                    progress()
            return Scheme(_label(sc) + suffix, path.name, nan, dict(nan), seeds,
                          f"seed {seed}: {res.reason or 'failed'}")
        if not res.completed:
            raise RunError(sc.name, res.reason or "failed", res.steps / sc.rate_hz)
        s, d = axis_errors(res)
        st.append(s)
        dy.append(d)
        if seed == 0 and first is not None:
            first.append((_label(sc), res.columns, res.data))
        if progress:
            progress()
    keys = list(st[0])
    return Scheme(_label(sc) + suffix, path.name,
                  {k: float(np.mean([s[k] for s in st])) for k in keys},
                  {k: float(np.mean([d[k] for d in dy])) for k in keys}, seeds,
                  static_ci95={k: ci95([s[k] for s in st]) for k in keys},
                  dynamic_ci95={k: ci95([d[k] for d in dy]) for k in keys})


def table4_md(schemes: list[Scheme]) -> str:
    cols = [*AXES, "distance"]
    lines = [f"# Table IV: the experiment's 60 mm circle ({schemes[0].seeds} seed(s))", "",
             "| scheme | " + " | ".join(f"static {c}" for c in cols) + " | "
             + " | ".join(f"dynamic {c}" for c in cols) + " |",
             "|---|" + "---|" * (2 * len(cols))]
    for s in schemes:
        if s.failed:
            lines.append(f"| {s.label} | " + " | ".join(["diverged"] * (2 * len(cols))) + " |")
            continue
        lines.append(f"| {s.label} | " + " | ".join(
            pm(s.static_um[c], s.static_ci95.get(c)) for c in cols) + " | " + " | ".join(
            pm(s.dynamic_um[c], s.dynamic_ci95.get(c)) for c in cols) + " |")
    failed = [s for s in schemes if s.failed]
    if failed:
        lines += [""] + [f"- {s.label} failed ({s.failed}): the closed loop diverged."
                         for s in failed]
    lines += ["", "Errors in um over each scenario's metrics window, mean ± 95 % half-width "
              "over the seeds: static = mean |error|, "
              "dynamic = its standard deviation, along each axis and of the distance. The "
              "paper gives no numbers for its Table IV; it says the tracking is \"similar in "
              "both cases ... with perhaps a slightly better performance in the vision-based "
              "case\". Rows \"+ mount\" and \"+ tracker\": the vision scheme with the "
              "camera models fitted to Table III (master.study.camera_models.STORED) laid "
              "over its camera; the camera's geometry stays the scenario's.", ""]
    return "\n".join(lines)


def write(schemes: list[Scheme], first: list, out: Path, scanned=None) -> list[Path]:
    """table4.md, table4.csv, fig9.png, fig10.png (and table4_scan.md and .csv for
    ``scanned``: parameter -> the rows of :func:`scan`)."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "table4.md"
    md.write_text(table4_md(schemes))
    extra = []
    if scanned:
        cart = next((s for s in schemes if s.label.startswith("cartesian_ctc")), None)
        (out / "table4_scan.md").write_text(scan_md(scanned, cart))
        with open(out / "table4_scan.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["parameter", "value", "static_distance_um", "dynamic_distance_um",
                        "static_z_um", "dynamic_z_um", "failed"])
            for parameter, rows in scanned.items():
                for v, sch in rows:
                    w.writerow([parameter, v, sch.static_um["distance"],
                                sch.dynamic_um["distance"], sch.static_um["z"],
                                sch.dynamic_um["z"], sch.failed])
        extra = [out / "table4_scan.md", out / "table4_scan.csv"]
    table = out / "table4.csv"
    cols = [*AXES, "distance"]
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scheme", "scenario", *[f"static_{c}_um" for c in cols],
                    *[f"dynamic_{c}_um" for c in cols], "failed",
                    *[f"static_{c}_um_ci95" for c in cols],
                    *[f"dynamic_{c}_um_ci95" for c in cols]])
        for s in schemes:
            w.writerow([s.label, s.scenario, *[s.static_um[c] for c in cols],
                        *[s.dynamic_um[c] for c in cols], s.failed,
                        *["" if s.static_ci95.get(c) is None else s.static_ci95[c]
                          for c in cols],
                        *["" if s.dynamic_ci95.get(c) is None else s.dynamic_ci95[c]
                          for c in cols]])
    fig9 = plot.compare_paths(first, out / "fig9.png",
                              "Fig. 9: the experiment's 60 mm circle, XY paths")
    fig10 = plot.compare_z_error(first, out / "fig10.png",
                                 "Fig. 10: Z error on the experiment's 60 mm circle")
    return [md, table, fig9, fig10, *extra]


__all__ = ["run", "scan", "scan_md", "with_camera", "image_camera", "SCANS", "write", "table4_md", "axis_errors", "Scheme", "SCENARIOS"]
