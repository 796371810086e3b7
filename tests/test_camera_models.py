"""The two candidate physics of the image camera for Table III (issue 23): the compliant
target mount against the analytic base-excited oscillator, the tracker's re-acquisition
against its frame count, the defaults unchanged, and camera-bench's report of both."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import REPO, run_cli
from master.cosim import scenario
from master.cosim.pipeline import simulate
from master.study import camera_bench, camera_models
from orthoglide import vision

BENCH = REPO / "scenarios" / "camera_bench.yaml"


def test_the_mount_lags_a_constant_acceleration_by_a_over_w_squared():
    """Steady state under x_c = a t^2 / 2: e = -a / w^2, to the (w h)^2 / 12 the carriage's
    linear interpolation between samples leaves (0.2 % at 400 Hz, 2e-5 at 4 kHz)."""
    fn, zeta, a = 9.65, 0.2, 3.0
    for h, tol in ((1.0 / 400, 3e-3), (1.0 / 4000, 5e-5)):
        t = np.arange(0.0, 3.0, h)
        xp = vision.mount_response(t, 0.5 * a * t ** 2, fn, zeta)
        lag = xp[-1] - 0.5 * a * t[-1] ** 2
        assert lag == pytest.approx(-a * vision.mount_sag_per_accel(fn), rel=tol)
    assert vision.mount_sag_per_accel(fn) == pytest.approx(1 / (2 * math.pi * fn) ** 2)


@pytest.mark.parametrize("zeta", [0.04, 1.0, 2.0])
def test_the_mount_s_gain_at_resonance_and_beyond_is_the_oscillator_s(zeta):
    """A sine of the carriage at r = f / fn = 1 and 2, steady state: the amplitude ratio of
    the base-excited mass-spring-damper (under-, critically and over-damped)."""
    fn, h = 10.0, 1.0 / 4000
    for r in (1.0, 2.0):
        f = r * fn
        t = np.arange(0.0, 12.0 / (zeta * 2 * math.pi * fn) + 3.0 / f, h)   # e^-12 left
        xp = vision.mount_response(t, 1e-3 * np.sin(2 * math.pi * f * t), fn, zeta)
        last = t > t[-1] - 2.0 / f
        amp = 0.5 * (xp[last].max() - xp[last].min()) / 1e-3
        assert amp == pytest.approx(vision.mount_gain(fn, zeta, f), rel=2e-3)


def test_the_mount_converges_with_the_step():
    """The pattern under a quintic move sampled at 400, 800, 1600 and 3200 Hz: the
    difference to the finest halves twice per halving of the step (second order: the
    carriage is linear between its samples, the mount exact over each step)."""
    def pattern(rate):
        t = np.arange(0.0, 0.6 + 0.5 / rate, 1.0 / rate)
        s = np.clip(t / 0.4, 0.0, 1.0)
        x = 0.2 * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
        return t, vision.mount_response(t, x, 9.65, 0.04)

    t_ref, ref = pattern(3200)
    errs = []
    for rate in (400, 800, 1600):
        t, xp = pattern(rate)
        errs.append(np.max(np.abs(xp - ref[:: 3200 // rate][: len(xp)])))
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0
    assert errs[0] < 1e-5           # m, on a 200 mm move whose deflection peaks near 1 mm


def _bench(camera, accel=1.0, seed=0):
    raw = scenario.read_raw(BENCH)
    return camera_bench.bench_run(raw, BENCH, accel, seed, camera=camera)


def test_the_camera_sees_the_pattern_on_its_mount_and_the_truth_is_the_carriage():
    """In the camera, under the bench's move, the measure with the mount minus the measure
    without it is the mount's deflection (vision.mount_response on the carriage's samples)
    at the frames' mid-exposure, 2.25 ms before delivery, within the pixels' noise."""
    rigid = _bench({})
    mount = _bench({"mount_fn": 5.0, "mount_zeta": 0.05})
    t, xc = mount.time, mount.column("trajectory.x")
    deflection = vision.mount_response(t, xc, 5.0, 0.05) - xc
    shift = mount.column("camera.x_m") - rigid.column("camera.x_m")
    seen = np.interp(mount.column("camera.t_frame"), t, deflection)
    assert np.max(np.abs(deflection)) > 1e-3
    assert np.max(np.abs(shift - seen)) < 80e-6     # m: the two images differ in noise
    assert np.array_equal(mount.column("trajectory.x"), rigid.column("trajectory.x"))


def test_the_defaults_are_the_paper_s_camera_bit_for_bit():
    """The models off (mount_fn = 0, reacquire_frames = 0) give the same trajectory, to
    the last bit, as the camera without the options' variables set at all."""
    base = _bench({}, accel=10.0)
    off = _bench({"mount_fn": 0.0, "mount_zeta": 0.3, "reacquire_frames": 0}, accel=10.0)
    assert np.array_equal(base.data, off.data)
    assert camera_bench.lost_frames(base) == 0


def test_a_lost_blob_is_re_acquired_after_its_cost_in_frames():
    """9 px windows at 1 m/s^2. Without re-acquisition no frame is lost (a blob that
    reaches its window's border still has grey levels in it: its moment is pulled towards
    the window's centre and the window follows). The re-acquiring tracker takes a blob at
    the border as lost: each loss costs N frames with no measure (the output held over
    them), then the frames come again."""
    never = _bench({"window_px": 9}, accel=1.0)
    assert camera_bench.lost_frames(never) == 0
    for n in (1, 3):
        res = _bench({"window_px": 9, "reacquire_frames": n}, accel=1.0)
        frame, lost = res.column("camera.frame"), res.column("camera.lost")
        x = res.column("camera.x_m")
        inc = np.diff(lost)                    # the frames lost at each tick (0 or 1)
        assert set(np.unique(inc)) == {0.0, 1.0}
        runs, k = [], 0
        for v in inc:
            if v:
                k += 1
            elif k:
                runs.append(k)
                k = 0
        assert len(runs) > 5 and all(r == n for r in runs)   # each loss: n frames
        held = np.flatnonzero(inc) + 1
        assert np.all(x[held] == x[held - 1])
        assert frame[-1] > frame[np.flatnonzero(inc)[-1]]    # measured again after the last


@pytest.mark.slow
def test_camera_bench_reports_both_models_beside_the_paper(tmp_path):
    proc = run_cli("camera-bench", str(BENCH), "--seeds", "1", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    md = (tmp_path / "table3_models.md").read_text()
    for label in ("paper (um)", "default camera (um)", "compliant target mount (um)",
                  "tracker with re-acquisition (um)", "rms log error", "mount_fn = 8.13 Hz",
                  "reacquire_frames = 3 frames", "per m/s^2"):
        assert label in md, label
    rows = (tmp_path / "table3_models.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows] == ["camera", "paper", "default", "mount", "tracker"]
    assert "tracker" in proc.stdout and "mount" in proc.stdout


def test_the_stored_models_are_what_the_bench_measures_of_them():
    """The stored values' figures (one seed) fit Table III better than the default camera,
    and the tracker's growth is near the paper's A^1.2."""
    dflt = camera_models.evaluate(BENCH, "tracker", {})
    for name in camera_models.MODELS:
        f = camera_models.evaluate(BENCH, name)
        assert f.rms_log < 0.3 < dflt.rms_log
    assert camera_models.evaluate(BENCH, "tracker").exponent == pytest.approx(1.2, abs=0.15)


def test_a_bad_mount_value_is_refused_naming_its_key(tmp_path):
    bad = tmp_path / "bench.yaml"
    bad.write_text(BENCH.read_text().replace("latency: 0.0025      # s",
                                             "latency: 0.0025\n      mount_fn: -1.0"))
    proc = run_cli("run", str(bad), "--mode", "in-process", "--out", str(tmp_path / "o"))
    assert proc.returncode != 0
    assert "mount_fn" in proc.stderr and "Traceback" not in proc.stderr
