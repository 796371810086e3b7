"""The linear analysis (python-control) against theory and against the co-simulation."""
from __future__ import annotations

import json
import math
import warnings

import control as ct
import numpy as np
import pytest
import yaml

from master.study import linear as A
from master.study import metrics
from master.cosim import engine
from master.cosim import scenario as S

from conftest import SCENARIOS, run_cli

warnings.filterwarnings("ignore", module="control")
SQUARE = SCENARIOS / "square_latency.yaml"   # one frame of latency, improved law


def loop_of(raw, path=SQUARE):
    return A.loops(S.from_dict(raw, path), str(path))[0]


def variant(rate=400.0, latency=0.0025, base=SQUARE):
    """The square scenario with its camera at ``rate`` (one frame per camera step)."""
    raw = S.read_raw(base)
    lcm = {100.0: 400.0, 200.0: 400.0, 400.0: 400.0, 800.0: 800.0}[rate]
    raw["rate_hz"] = lcm
    raw["components"]["controller"]["rate_hz"] = 400.0
    raw["components"]["camera"]["rate_hz"] = rate
    raw["components"]["camera"]["parameters"].update(frame_rate=rate, latency=latency)
    return raw


def close(a, b, rel):
    return abs(a - b) <= rel * abs(b)


@pytest.mark.parametrize("scenario", ["square.yaml", "square_cartesian_ctc.yaml",
                                      "square_single_axis.yaml"])
def test_linear_step_matches_cosimulated_step(scenario, fmu_dir):
    """The co-simulated step of the FMUs (1 mm, from rest at the isotropic pose, Coulomb
    friction and noise off) has the rise time and overshoot the linear model predicts,
    within 10 %."""
    path = SCENARIOS / scenario
    raw = S.read_raw(path)
    lin = A.analyse(loop_of(raw, path))["step"]
    sim = A.cosim_step(raw, path, "fmu", fmu_dir)
    assert close(sim["rise_time_s"], lin["rise_time_s"], 0.10), (sim, lin)
    assert close(sim["overshoot_percent"], lin["overshoot_percent"], 0.10), (sim, lin)
    assert 5.0 < lin["overshoot_percent"] < 60.0        # a real overshoot is being compared


@pytest.mark.parametrize("rate, latency", [(200.0, 0.0), (200.0, 0.005), (800.0, 0.00125),
                                           (400.0, 0.005)])
def test_multi_rate_and_latency_steps_match(rate, latency):
    """The same agreement with a slower or faster camera (multi-rate) and more latency."""
    raw = variant(rate, latency)
    lin = A.analyse(loop_of(raw))["step"]
    sim = A.cosim_step(raw, SQUARE, "in-process")
    assert close(sim["rise_time_s"], lin["rise_time_s"], 0.10), (sim, lin)
    assert close(sim["overshoot_percent"], lin["overshoot_percent"], 0.10), (sim, lin)


def test_latency_limit_matches_the_cosimulation():
    """At the largest latency the linear model calls stable the co-simulated square stays
    on track; one frame more and it diverges."""
    lp = loop_of(S.read_raw(SQUARE))
    limit = A.analyse(lp)["max_stable_latency_s"]
    frames = round(limit * 400)
    assert 1 <= frames <= 10

    def square_error(frames):
        raw = S.read_raw(SQUARE)
        raw["components"]["camera"]["parameters"]["latency"] = frames / 400.0
        sc = S.from_dict(raw, SQUARE)
        return metrics.summary(engine.run(sc, engine.make_instances(sc, "in-process")))[
            "max_error_um"]

    assert square_error(frames) < 300.0
    assert square_error(frames + 1) > 1000.0


@pytest.mark.slow
def test_small_sample_period_tends_to_the_continuous_design():
    """With a 0.1 ms loop and no delay, the discrete model's margins and bandwidth are the
    continuous PID + double integrator's, (Kd s^2 + Kp s + Ki) / s^3 with a triple pole,
    less the phase of one sample of delay at the crossover (half a sample from the
    zero-order hold, half from the backward-difference velocity)."""
    lp = loop_of(S.read_raw(SCENARIOS / "square_cartesian_ctc.yaml"),
                 SCENARIOS / "square_cartesian_ctc.yaml")
    lp = lp.with_(k=1.0, c=0.0, T=1e-4, spacing=1e-4)
    d = A.analyse(lp, t_end=0.3)
    s = ct.tf([1, 0], [1])
    Lc = (lp.kd * s ** 2 + lp.kp * s + lp.ki) / s ** 3
    gm, pm, _, _, wgc, _ = ct.stability_margins(Lc)
    f_c = wgc / (2 * math.pi)
    assert d["phase_margin_deg"] == pytest.approx(pm - 360 * f_c * lp.T, abs=0.05)
    assert d["crossover_hz"] == pytest.approx(wgc / (2 * math.pi), rel=0.01)
    # the reference enters through Kp and Ki (Kd acts on the measured velocity)
    Tc = (lp.kp * s + lp.ki) / (s ** 3 + lp.kd * s ** 2 + lp.kp * s + lp.ki)
    w = np.logspace(0, 3, 20000)
    mag = np.abs(ct.frequency_response(Tc, w).complex).ravel()
    bw_c = w[np.flatnonzero(mag < mag[0] / math.sqrt(2))[0]] / (2 * math.pi)
    assert d["bandwidth_hz"] == pytest.approx(bw_c, rel=0.02)
    w0 = 2 * math.pi * 6.0
    poles = np.array([complex(*p) for p in d["closed_loop_poles"]])
    slow = poles[np.argsort(np.abs(np.log(poles) / lp.T + w0))[:3]]
    s_poles = np.log(slow) / lp.T
    # the triple pole at -w: a triple root splits as the cube root of the perturbation
    # (here the sampling), so its centroid is the sharp check
    assert np.mean(s_poles).real == pytest.approx(-w0, rel=0.02)
    assert np.all(np.abs(s_poles + w0) < 0.3 * w0)


@pytest.mark.slow
def test_latency_and_noise_change_the_margins_as_expected():
    """A frame of latency costs phase (360 f_c T per frame at the crossover), not gain at low
    frequency; the velocity filter costs phase too."""
    lp = loop_of(S.read_raw(SQUARE))
    base = A.analyse(lp.with_(delay=0.0))
    one = A.analyse(lp.with_(delay=0.0025))
    lost = base["phase_margin_deg"] - one["phase_margin_deg"]
    assert lost == pytest.approx(360 * base["crossover_hz"] * 0.0025, rel=0.05)
    filt = A.analyse(lp.with_(cutoff_hz=50.0))
    assert filt["phase_margin_deg"] < A.analyse(lp)["phase_margin_deg"]


@pytest.mark.slow
def test_analyze_cli_writes_json_and_plots(tmp_path, fmu_dir):
    out = tmp_path / "analysis"
    proc = run_cli("analyze", str(SQUARE), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "phase margin" in proc.stdout and "deg" in proc.stdout
    rep = json.loads((out / "analysis.json").read_text())
    for key in ("gains", "phase_margin_deg", "gain_margin_db", "delay_margin_s", "crossover_hz",
                "bandwidth_hz", "max_stable_latency_s", "step", "cosim_step"):
        assert rep[key] is not None, key
    assert rep["gains"]["bandwidth_hz"] == 6.0
    assert rep["gains"]["kd"] == pytest.approx(3 * 2 * math.pi * 6.0)
    assert 20.0 < rep["phase_margin_deg"] < 60.0
    assert rep["stable"] is True
    for png in ("bode.png", "step.png", "poles.png"):
        assert (out / png).stat().st_size > 10_000


@pytest.mark.parametrize("change, needle", [
    (lambda r: r["components"]["camera"]["parameters"].update(latency=2.0),
     "latency: 2 s is not shorter than the run"),
    (lambda r: r["components"]["camera"]["parameters"].update(frame_rate=5.0),
     "frame_rate: 5 Hz is out of range"),
    (lambda r: r["components"]["camera"]["parameters"].update(latency=0.001),
     "not a whole number of frames"),
    (lambda r: r.update(controller="trajectory"), "has no linear model"),
])
def test_analyze_bad_input(tmp_path, change, needle):
    raw = S.read_raw(SQUARE)
    change(raw)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("analyze", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("exposure, latency", [(0.0005, 0.0025), (0.002, 0.0025),
                                               (0.0005, 0.006)])
def test_the_image_camera_s_fractional_delay_matches_the_cosimulation(exposure, latency):
    """With the image-level camera the measure's age at the controller's sample is a
    fraction of a frame (delivered at the first tick after trigger + latency, the pose of
    mid-exposure): the linear model fed that age gives the co-simulated step's rise time
    and overshoot, within 3 %."""
    path = SCENARIOS / "experiment_circle_vision_ctc_image.yaml"
    raw = S.read_raw(path)
    raw["components"]["camera"]["parameters"].update(exposure=exposure, latency=latency)
    lp = loop_of(raw, path)
    assert lp.delay == pytest.approx(math.ceil(latency * 400 - 1e-9) / 400 - exposure / 2)
    lin = A.analyse(lp)["step"]
    sim = A.cosim_step(raw, path, "in-process")
    assert close(sim["rise_time_s"], lin["rise_time_s"], 0.03), (sim, lin)
    assert close(sim["overshoot_percent"], lin["overshoot_percent"], 0.03), (sim, lin)


@pytest.mark.parametrize("scenario, params, axes, tol", [
    ("square.yaml", {"sigma": 100e-6}, "xyz", 0.05),
    # the image camera: its depth noise (z) is what moves the platform; across (x, y) the
    # per-axis model misses the coupling from that noise (1.7 against 4.5 um co-simulated)
    ("experiment_circle_vision_ctc_image.yaml", {}, "z", 0.10)])
def test_the_noise_gain_predicts_the_position_noise_at_rest(scenario, params, axes, tol):
    """The loop holding still under the camera's noise: the true position's standard
    deviation is the linear model's noise gain (the H2 norm from the measurement noise to
    the position) times the measured noise."""
    from master.cosim.pipeline import simulate

    path = SCENARIOS / scenario
    raw = S.read_raw(path)
    raw["components"]["camera"]["parameters"].update(params)
    noise = A.measurement_noise(raw, path, duration=3.0)
    sc = S.from_dict(A.rest_scenario(raw, 3.0), path)
    loops = {lp.axis: lp for lp in A.loops(sc, str(path))}
    res = simulate(sc, "in-process")
    keep = res.time > 0.5
    for a in axes:
        predicted = A.noise_gain(loops[a]) * noise[a]
        assert close(float(np.std(res.column(f"plant.{a}")[keep])), predicted, tol), a
