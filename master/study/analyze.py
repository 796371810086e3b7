"""The ``analyze`` command: the linear analysis of a scenario's loop, its co-simulated step,
the plots, and (with ``--studies``) margins and co-simulated accuracy against camera latency,
camera rate and tuning bandwidth."""
from __future__ import annotations

import copy
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from master.cosim import scenario
from master.cosim.errors import ScenarioError
from master.cosim.results import strict_json

from . import linear, metrics
from master.cosim.pipeline import simulate


@dataclass(frozen=True)
class Analysis:
    """What ``analyze`` gives: the report (``analysis.json``) and the figures written."""

    report: dict
    files: list[Path]


@dataclass(frozen=True)
class Studies:
    """What ``analyze --studies`` gives: one table per study, the tuning with the lowest
    static error, and the files written."""

    tables: dict[str, list[dict]]
    best_tuning_hz: float | None
    files: list[Path]


def _figures(d: dict) -> dict:
    """An analysis without its step response (the JSON holds figures, the plots curves)."""
    return {k: v for k, v in d.items() if k != "response"}


def _lcm_rate(a: float, b: float) -> float:
    """The smallest rate both a and b divide (rates in Hz, whole numbers)."""
    ia, ib = round(a), round(b)
    if abs(a - ia) > 1e-9 or abs(b - ib) > 1e-9:
        raise ScenarioError(f"rates {a:g} and {b:g} Hz: expected whole numbers of Hz")
    return float(ia * ib // math.gcd(ia, ib))


def plots(out: Path, name: str, loop: linear.Loop, res: dict, cosim: dict | None) -> list[Path]:
    import control as ct
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    # Bode of the open loop, margins marked
    L = linear.open_loop(loop)
    w = np.logspace(-1, math.log10(0.999 * math.pi / loop.T), 3000)
    fr = ct.frequency_response(L, w)
    g = np.asarray(fr.complex).ravel()
    hz = w / (2 * math.pi)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    a1.semilogx(hz, 20 * np.log10(np.abs(g)), "C0")
    a1.axhline(0, color="k", lw=0.6)
    a1.set_ylabel("|L| [dB]")
    a1.grid(alpha=0.3, which="both")
    ph = np.degrees(np.unwrap(np.angle(g)))
    ph -= 360.0 * np.round((ph[np.argmin(np.abs(hz - (res["crossover_hz"] or 1)))] + 180) / 360)
    a2.semilogx(hz, ph, "C0")
    a2.axhline(-180, color="k", lw=0.6)
    a2.set_ylabel("phase of L [deg]")
    a2.set_xlabel("frequency [Hz]")
    a2.grid(alpha=0.3, which="both")
    if res["crossover_hz"]:
        for ax in (a1, a2):
            ax.axvline(res["crossover_hz"], color="C1", lw=0.8, ls="--")
    a1.set_title(f"{name}: open loop of axis {loop.axis} (PM {res['phase_margin_deg']:.1f} deg at "
                 f"{res['crossover_hz']:.1f} Hz, GM {res['gain_margin_db']:.1f} dB)", fontsize=9)
    fig.tight_layout()
    files.append(out / "bode.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    # step, linear against co-simulated
    fig, ax = plt.subplots(figsize=(7.5, 4))
    lin = res["response"]
    ax.plot(lin.t, lin.y, "C0", lw=1.4, label="linear model")
    if cosim:
        ax.plot(cosim["response"].t, cosim["response"].y, "C1--", lw=1.2,
                label=f"co-simulation ({cosim['step_size_m'] * 1e3:g} mm step, FMUs)")
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xlim(0, min(0.5, lin.t[-1]))
    ax.set_xlabel("time after the step [s]")
    ax.set_ylabel("x / step")
    ax.grid(alpha=0.3)
    s = res["step"]
    ax.set_title(f"{name}: step response (rise {s['rise_time_s'] * 1e3:.1f} ms, overshoot "
                 f"{s['overshoot_percent']:.1f} %)", fontsize=9)
    ax.legend()
    fig.tight_layout()
    files.append(out / "step.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    # pole-zero map of the closed loop
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    th = np.linspace(0, 2 * math.pi, 400)
    ax.plot(np.cos(th), np.sin(th), "k", lw=0.6)
    poles = np.array([complex(*p) for p in res["closed_loop_poles"]])
    sys, _ = linear.closed_loop(loop)
    zeros = ct.zeros(ct.minreal(ct.ss2tf(sys), verbose=False))
    zeros = zeros[np.abs(zeros) < 3]
    ax.plot(poles.real, poles.imag, "x", color="C3", ms=8, label="closed-loop poles")
    ax.plot(zeros.real, zeros.imag, "o", mfc="none", color="C0", label="zeros")
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(f"{name}: closed loop, T = {loop.T * 1e3:g} ms", fontsize=9)
    fig.tight_layout()
    files.append(out / "poles.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


#: what :func:`analyse_scenario` does, in order (its ``stage`` callback hears each)
STAGES = ("linear analysis of each axis", "co-simulated step (FMUs built if stale)",
          "figures")


def analyse_scenario(path: Path, out: Path, with_cosim: bool = True, mode: str = "fmu",
                     fmu_dir: Path | None = None, report=None, stage=None) -> Analysis:
    """The linear analysis of a scenario's loop, checked against a co-simulated step
    (``report(text)`` hears of FMU builds); writes ``analysis.json`` and the figures into
    ``out``. A loop the analysis cannot model is refused before anything is built.
    ``stage(text)`` hears of each of :data:`STAGES` as it begins."""
    stage = stage or (lambda text: None)
    raw = scenario.read_raw(path)
    sc = scenario.from_dict(raw, path)
    loops = linear.loops(sc, str(path))
    stage(STAGES[0])
    per_axis = {lp.axis: linear.analyse(lp) for lp in loops}
    main = per_axis["x"]
    if with_cosim:
        stage(STAGES[1])
    cosim = linear.cosim_step(raw, path, mode, fmu_dir, report) if with_cosim else None
    stage(STAGES[2])
    lp = loops[0]
    report = {
        "scenario": sc.name,
        "controller": lp.controller,
        "axis": "x",
        "gains": {"bandwidth_hz": float(sc.component(sc.controller).value("bandwidth_hz")),
                  "kp": lp.kp, "ki": lp.ki, "kd": lp.kd},
        "phase_margin_deg": main["phase_margin_deg"],
        "gain_margin_db": main["gain_margin_db"],
        "delay_margin_s": main["delay_margin_s"],
        "crossover_hz": main["crossover_hz"],
        "bandwidth_hz": main["bandwidth_hz"],
        "max_stable_latency_s": main["max_stable_latency_s"],
        "stable": main["stable"],
        "closed_loop_poles": main["closed_loop_poles"],
        "step": main["step"],
        "cosim_step": _figures(cosim) if cosim else None,
        "loop": main["loop"],
        "axes": {a: {k: v for k, v in _figures(r).items() if k not in ("loop",)}
                 for a, r in per_axis.items()},
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "analysis.json").write_text(strict_json(report, indent=2, default=float) + "\n")
    return Analysis(report, plots(out, sc.name, lp, main, cosim))


# -- studies ----------------------------------------------------------------------------------
def _camera(raw):
    comps = raw["components"]
    name = next((n for n, c in comps.items() if c.get("fmu") == "camera"), None)
    return name


def _variant_margins(raw, path):
    sc = scenario.from_dict(raw, path)
    return linear.analyse(linear.loops(sc, str(path))[0])


def _accuracy(raw, path, seeds, mode, fmu_dir) -> tuple[float, float, bool]:
    st, dy, ok = [], [], True
    for seed in range(seeds):
        r = copy.deepcopy(raw)
        r["seed"] = seed
        sc = scenario.from_dict(r, path)
        res = simulate(sc, mode, fmu_dir)
        s = metrics.summary(res)
        ok = ok and res.completed
        if res.completed:
            st.append(s["static_error_um"])
            dy.append(s["dynamic_error_um"])
    return (float(np.mean(st)) if st else float("nan"), float(np.mean(dy)) if dy else
            float("nan"), ok)


#: the studies' points: camera latency in frames, camera rates, tuning bandwidths
LATENCY_FRAMES = tuple(range(0, 7))
CAMERA_RATES_HZ = (100.0, 200.0, 400.0, 500.0, 800.0, 1000.0)
BANDWIDTHS_HZ = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0)


def study_points(path: Path) -> int:
    """How many points :func:`studies` runs for the scenario (its ``progress`` calls):
    the latency and camera-rate points where the scenario has a camera, the tunings."""
    has_camera = _camera(scenario.read_raw(path)) is not None
    return len(BANDWIDTHS_HZ) + (len(LATENCY_FRAMES) + len(CAMERA_RATES_HZ)
                                 if has_camera else 0)


def studies(path: Path, out: Path, seeds: int = 3, mode: str = "fmu", fmu_dir=None,
            progress=None) -> Studies:
    """Margins and co-simulated accuracy against latency, camera rate and bandwidth."""
    base = scenario.read_raw(path)
    sc = scenario.from_dict(base, path)
    ctrl = sc.controller
    cam = _camera(base)
    f_ctrl = 1.0 / (sc.step * sc.component(ctrl).every)
    tables: dict[str, list[dict]] = {}

    # the camera's measured noise, once: what the linear model's noise gains multiply
    noise = (linear.measurement_noise(base, path, mode, fmu_dir)
             if sc.component(ctrl).kind == "vision_ctc" else None)

    def predicted_noise_um(raw) -> float | None:
        """The rms position noise (um, over the three axes) the linear model predicts from
        the measured measurement noise."""
        if noise is None:
            return None
        loops = linear.loops(scenario.from_dict(raw, path), str(path))
        try:
            gains = {lp.axis: linear.noise_gain(lp) for lp in loops}
        except ValueError:
            return None                    # a camera at another rate than the controller
        return float(math.sqrt(sum((gains[a] * noise[a]) ** 2 for a in gains)) * 1e6)

    def point(raw, **labels):
        lin = _variant_margins(raw, path)
        static, dynamic, ok = _accuracy(raw, path, seeds, mode, fmu_dir)
        if progress:
            progress()
        return {**labels, "phase_margin_deg": lin["phase_margin_deg"],
                "gain_margin_db": lin["gain_margin_db"], "delay_margin_s": lin["delay_margin_s"],
                "crossover_hz": lin["crossover_hz"], "bandwidth_hz": lin["bandwidth_hz"],
                "stable": lin["stable"], "noise_pred_um": predicted_noise_um(raw),
                "static_um": static, "dynamic_um": dynamic, "cosim_completed": ok}

    if cam is not None:
        cp = base["components"][cam].setdefault("parameters", {})
        fr = float(cp.get("frame_rate", 400.0))
        rows = []
        for frames in LATENCY_FRAMES:
            r = copy.deepcopy(base)
            r["components"][cam]["parameters"]["latency"] = frames / fr
            rows.append(point(r, latency_frames=frames, latency_s=frames / fr))
        tables["latency"] = rows
        rows = []
        for rate in CAMERA_RATES_HZ:
            r = copy.deepcopy(base)
            lcm = _lcm_rate(f_ctrl, rate)
            # the base tick serves both rates; the plant and the trajectory run at it (so
            # the accuracy is measured against the exact reference at every tick)
            r["rate_hz"] = lcm
            r["components"][ctrl]["rate_hz"] = f_ctrl
            r["components"][cam]["rate_hz"] = rate
            r["components"][cam]["parameters"].update(frame_rate=rate, latency=1.0 / rate)
            rows.append(point(r, camera_rate_hz=rate, latency_s=1.0 / rate))
        tables["camera_rate"] = rows
    rows = []
    for bw in BANDWIDTHS_HZ:
        r = copy.deepcopy(base)
        r["components"][ctrl].setdefault("parameters", {})["bandwidth_hz"] = bw
        rows.append(point(r, tuning_hz=bw))
    done = [x for x in rows if x["cosim_completed"] and math.isfinite(x["static_um"])]
    best = min(done, key=lambda x: x["static_um"]) if done else None
    for x in rows:
        x["best"] = x is best
    tables["bandwidth"] = rows
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, rows in tables.items():
        files += [out / f"study_{name}.csv", out / f"study_{name}.png"]
        with open(out / f"study_{name}.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        _study_plot(out / f"study_{name}.png", name, rows, sc.name)
    md = [f"# {sc.name}: margins and co-simulated accuracy ({seeds} seeds, {mode})", ""]
    for name, rows in tables.items():
        cols = list(rows[0])
        md += [f"## {name}", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for x in rows:
            md.append("| " + " | ".join(fmt(x[c]) for c in cols) + " |")
        md.append("")
    if best:
        md.append(f"Best tuning for this scenario: {best['tuning_hz']:g} Hz "
                  f"(static {best['static_um']:.1f} um, dynamic {best['dynamic_um']:.1f} um).")
    (out / "studies.md").write_text("\n".join(md) + "\n")
    return Studies(tables, best["tuning_hz"] if best else None, [out / "studies.md", *files])


def fmt(v) -> str:
    """A table cell."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return "-" if v is None else str(v)


def _study_plot(path: Path, name: str, rows: list[dict], scenario: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = {"latency": "latency_frames", "camera_rate": "camera_rate_hz",
           "bandwidth": "tuning_hz"}[name]
    label = {"latency": "camera latency [frames]", "camera_rate": "camera rate [Hz] "
             "(latency one frame)", "bandwidth": "PID tuning [Hz] (triple pole)"}[name]
    x = [r[key] for r in rows]
    pm = [r["phase_margin_deg"] if r["stable"] and r["phase_margin_deg"] is not None
          else float("nan") for r in rows]
    st = [r["static_um"] for r in rows]
    dy = [r["dynamic_um"] for r in rows]
    fig, a1 = plt.subplots(figsize=(7.5, 4.2))
    a1.plot(x, st, "o-", color="C0", label="static error (mean)")
    a1.plot(x, dy, "s--", color="C0", alpha=0.6, label="dynamic error (std)")
    a1.set_yscale("log")
    a1.set_xlabel(label)
    a1.set_ylabel("co-simulated square error [um]", color="C0")
    a2 = a1.twinx()
    a2.plot(x, pm, "^-", color="C1", label="phase margin (linear)")
    a2.axhline(0, color="C1", lw=0.5)
    a2.set_ylabel("phase margin [deg] (unstable: no point)", color="C1")
    for r in rows:
        if r.get("best"):
            a1.axvline(r[key], color="C2", lw=1.2, ls=":")
            a1.annotate(f"best: {r[key]:g} Hz", (r[key], r["static_um"]),
                        textcoords="offset points", xytext=(6, 10), color="C2")
    h1, l1 = a1.get_legend_handles_labels()
    h2, l2 = a2.get_legend_handles_labels()
    a1.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper center")
    a1.grid(alpha=0.3)
    a1.set_title(f"{scenario}: {name.replace('_', ' ')} study", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
