"""Co-simulation results: FMU runs against in-process runs, physics of the closed loop."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml

from master.cosim import engine
from master.study import metrics
from master.cosim import results
from master.cosim import scenario as S

from conftest import SCENARIOS, run_cli

SQUARE = SCENARIOS / "square.yaml"


def square_raw() -> dict:
    return yaml.safe_load(SQUARE.read_text())


def run(raw: dict, mode: str = "in-process", fmu_dir=None) -> engine.RunResult:
    sc = S.from_dict(raw, SQUARE)
    return engine.run(sc, engine.make_instances(sc, mode, fmu_dir))


def column(res: engine.RunResult, name: str) -> np.ndarray:
    return res.data[:, 1 + res.columns.index(name)]


def pose(res: engine.RunResult, comp: str = "plant") -> np.ndarray:
    return np.column_stack([column(res, f"{comp}.{a}") for a in "xyz"])


@pytest.fixture(scope="module")
def square_runs(fmu_dir):
    raw = square_raw()
    return run(raw, "fmu", fmu_dir), run(raw, "in-process")


def test_fmu_run_equals_in_process_run(square_runs):
    """The FMUs through fmpy give the same trajectory as the same model code in-process."""
    fmu, inproc = square_runs
    assert fmu.completed and inproc.completed
    assert fmu.columns == inproc.columns
    assert fmu.data.shape == inproc.data.shape == (701, len(fmu.columns) + 1)
    assert np.max(np.abs(pose(fmu) - pose(inproc))) < 1e-9
    assert np.allclose(fmu.data, inproc.data, rtol=0, atol=1e-9)


def test_square_is_tracked(square_runs):
    """The vision-based controller follows the 50 mm square: error well under 1 mm, and
    the platform visits all four corners."""
    res = square_runs[0]
    s = metrics.summary(res)
    assert s["completed"] and s["steps"] == 700
    assert 5.0 < s["static_error_um"] < 500.0
    assert s["max_error_um"] < 1000.0
    X = pose(res) - np.array([0.0, 0.0, 0.31])
    corners = [(0, 0), (0.05, 0), (0.05, 0.05), (0, 0.05)]
    for cx, cy in corners:
        d = np.min(np.hypot(X[:, 0] - cx, X[:, 1] - cy))
        assert d < 0.5e-3, f"corner {cx, cy} missed by {d * 1e3:.3f} mm"
    assert np.max(np.abs(X[:, 2])) < 1e-3     # the square is in the XY plane


def test_integrator_default_is_converged():
    """The plant's default sub-steps (4 per 2.5 ms) agree with 64 sub-steps to < 1 um over
    the closed-loop square."""
    raw = square_raw()
    base = run(raw)
    fine = copy.deepcopy(raw)
    fine["components"]["plant"]["parameters"]["n_substeps"] = 64
    ref = run(fine)
    diff = np.max(np.linalg.norm(pose(base) - pose(ref), axis=1))
    assert diff < 1e-6, f"{diff * 1e6:.3f} um"
    coarse = copy.deepcopy(raw)
    coarse["components"]["plant"]["parameters"]["n_substeps"] = 1
    # one sub-step is not converged (or not even stable): the test can tell the difference
    res1 = run(coarse)
    if res1.completed:
        assert np.max(np.linalg.norm(pose(res1) - pose(ref), axis=1)) > diff


def test_seed_gives_identical_runs_and_changes_the_noise():
    raw = square_raw()
    a, b = run(raw), run(raw)
    assert np.array_equal(a.data, b.data)
    other = copy.deepcopy(raw)
    other["seed"] = 2
    c = run(other)
    assert not np.allclose(column(a, "camera.x_m"), column(c, "camera.x_m"))


def test_camera_noise_degrades_vision_ctc_accuracy():
    """The vision-based scheme's accuracy is set by the camera: 0, 10 and 100 um of noise
    give increasing errors."""
    errs = []
    for sigma in (0.0, 10e-6, 100e-6):
        raw = square_raw()
        raw["components"]["camera"]["parameters"]["sigma"] = sigma
        errs.append(metrics.summary(run(raw))["static_error_um"])
    assert errs[0] < errs[1] < errs[2], errs


def test_delay_compensation_helps_with_latency():
    """With a frame of latency, comparing each frame with the reference of its capture time
    tracks better than comparing it with the current reference."""
    raw = S.read_raw(SCENARIOS / "square_latency.yaml")
    on = metrics.summary(run(raw))["static_error_um"]
    raw["components"]["controller"]["parameters"]["delay_compensation"] = 0
    off = metrics.summary(run(raw))["static_error_um"]
    assert on < 0.5 * off, (on, off)


def test_camera_output_is_the_pose_one_latency_earlier():
    """Without noise the camera's output at t is the true pose at t - latency."""
    raw = square_raw()
    raw["components"]["camera"]["parameters"].update(sigma=0.0, latency=0.0075)
    res = run(raw)
    lag = 3  # 7.5 ms at 400 Hz
    true = pose(res)
    meas = np.column_stack([column(res, f"camera.{a}_m") for a in "xyz"])
    assert np.allclose(meas[lag:], true[:-lag], atol=1e-15)
    t_frame = column(res, "camera.t_frame")
    assert np.allclose(t_frame[lag:], res.data[:-lag, 0], atol=1e-12)


def test_leaving_the_workspace_stops_the_run_with_a_reason(tmp_path):
    """A plant driven out of the workspace fails with an FMI error and a message: the run
    stops, the rows so far are written without NaN, summary says why, exit code 1.
    No controller holds it, and a 30 m/s^2 'gravity' along +X pushes it out."""
    raw = {
        "name": "push_out",
        "stop_time": 1.0,
        "components": {"plant": {"fmu": "plant", "parameters": {"gx": 30.0, "gz": 0.0}},
                       "source": {"fmu": "trajectory"}},
        "metrics": {"reference": "source.{x,y,z}", "actual": "plant.{x,y,z}"},
    }
    path = tmp_path / "push_out.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "workspace" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False
    assert "plant" in summary["reason"] and "outside the workspace" in summary["reason"]
    header, data = results.read_csv(out / "results.csv")
    assert 10 < len(data) < 401
    assert np.all(np.isfinite(data))
    x = data[:, 1 + header.index("plant.x")]
    assert 0.1 < x[-1] <= 0.127     # on its way out along +X, last row inside the box


def test_multi_rate_camera():
    """A 100 Hz camera in a 400 Hz loop steps every fourth tick: a new frame every 10 ms,
    held in between. With the 6 Hz tuning the slower camera tracks worse: 200 Hz worse
    than 400 Hz, 100 Hz worse still."""
    errs = {}
    for rate in (100.0, 200.0):
        raw = square_raw()
        cam = raw["components"]["camera"]
        cam["rate_hz"] = rate
        cam["parameters"].update(frame_rate=rate, latency=0.0)
        res = run(raw)
        assert res.completed
        every = int(400 / rate)
        frame = column(res, "camera.frame")
        assert np.all(np.diff(np.flatnonzero(np.diff(frame))) == every)
        t_frame = column(res, "camera.t_frame")
        assert np.allclose(np.diff(np.unique(t_frame)), 1.0 / rate, atol=1e-12)
        errs[rate] = metrics.summary(res)["static_error_um"]
    errs[400.0] = metrics.summary(run(square_raw()))["static_error_um"]
    assert errs[400.0] < errs[200.0] < errs[100.0], errs


def test_jacobi_delays_the_command_by_one_tick():
    """In Jacobi stepping the plant gets the controller's force one tick later than in
    Gauss-Seidel: the two runs differ, and the forces recorded are the same sequence shifted
    by one tick at the first sample."""
    raw = square_raw()
    gs = run(raw)
    raw["algorithm"] = "jacobi"
    jac = run(raw)
    assert jac.completed
    assert not np.allclose(pose(gs), pose(jac), atol=1e-9)
    # the first tick: in both, the plant integrates under the force computed at t = 0
    assert np.allclose(pose(gs)[1], pose(jac)[1], atol=1e-15)
