"""The two variants of the control laws (paper | improved), the computation delay, the
settled start, the bias/tracking split of the error, and the exact multi-rate timing."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from master.cosim import engine
from master.study import metrics
from master.cosim import scenario as S
from orthoglide import components as C
from orthoglide import kernels as k
from orthoglide import model as m
from orthoglide import trajectory as traj
from orthoglide.control import control_options
from orthoglide.params import Params

from conftest import SCENARIOS, run_cli
from test_bad_input import check, square

P = Params()
ISO = P.isotropic_pose
H = 1.0 / 400.0


# --- the options of each law --------------------------------------------------------------

def test_the_laws_resolve_to_their_features():
    paper = control_options("paper")
    assert (paper.delay_compensation, paper.friction, paper.computation_delay) == \
        (False, "none", False)
    improved = control_options("improved")
    assert (improved.delay_compensation, improved.friction, improved.computation_delay) == \
        (True, "reference", False)
    # each feature switchable alone, whatever the law
    assert control_options("paper", delay_compensation=1).delay_compensation is True
    assert control_options("paper", friction_compensation=2).friction == "estimate"
    assert control_options("improved", friction_compensation=0).friction == "none"
    assert control_options("paper", computation_delay=1).computation_delay is True


@pytest.mark.parametrize("kwargs, needle", [
    ({"law": "papr"}, "law: expected one of paper, improved"),
    ({"law": "paper", "delay_compensation": 2}, "delay_compensation: expected -1"),
    ({"law": "paper", "friction_compensation": 3}, "friction_compensation: expected -1"),
    ({"law": "paper", "computation_delay": -1}, "computation_delay: expected 0 or 1"),
])
def test_bad_options_are_named(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        control_options(**kwargs)


def _moving_vision_ctc(law: str, **params):
    """A vision CTC fed a reference in motion (on the square's first side) and a camera
    frame exactly on it: zero position error, so the force is the model's alone."""
    comp = C.VisionCTC()
    comp.law = law
    for name, value in params.items():
        setattr(comp, name, value)
    tr = traj.square(ISO, 0.05, 3.0)
    t = 0.1
    p, v, a = tr.evaluate(t)
    for n, val in zip(("x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref", "ax_ref",
                       "ay_ref", "az_ref"), (*p, *v, *a)):
        setattr(comp, n, val)
    comp.x_m, comp.y_m, comp.z_m = p
    comp.t_frame = 0.0
    comp.initialize()
    return comp, p, v, a


def test_paper_law_has_no_friction_term_and_improved_feeds_it_forward():
    """With no error, the paper's law outputs eq. (9)'s rigid-body forces (no friction term);
    the improved law adds the model's friction at the reference joint velocities."""
    paper, p, v, a = _moving_vision_ctc("paper")
    improved, *_ = _moving_vision_ctc("improved")
    pa = P.to_array()
    # at initialisation the velocity estimate is zero: the velocity error is v_ref
    g = C.triple_pole_gains(6.0)
    w = tuple(a[i] + g.kd * v[i] for i in range(3))
    rigid = k.rigid_inverse_dynamics(*p, 0.0, 0.0, 0.0, *w, pa)[:3]
    assert_allclose([paper.f1, paper.f2, paper.f3], rigid, rtol=1e-12, atol=1e-9)
    qd_ref = m.d_inv(p, P) @ np.asarray(v)
    fric = [k.friction(q, pa) for q in qd_ref]
    assert max(abs(f) for f in fric) > 5.0          # the square's first side is moving
    assert_allclose([improved.f1, improved.f2, improved.f3], np.add(rigid, fric),
                    rtol=1e-12, atol=1e-9)


def test_paper_law_compares_a_late_frame_with_the_current_reference():
    """A frame taken 2.5 ms ago: the paper's law compares it with the reference of now, the
    delay compensation with the reference of its capture time."""
    tr = traj.square(ISO, 0.05, 3.0)
    out = {}
    for law in ("paper", "improved"):
        comp = C.VisionCTC()
        comp.law = law
        comp.initialize()
        for n in range(40):                     # the reference moves, the frames follow late
            t = (n + 1) * H
            p, v, a = tr.evaluate(t)
            for name, val in zip(("x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref",
                                  "ax_ref", "ay_ref", "az_ref"), (*p, *v, *a)):
                setattr(comp, name, val)
            comp.x_m, comp.y_m, comp.z_m = tr.evaluate(t - H)[0]
            comp.t_frame = t - H
            comp.step(n * H, H)
        out[law] = np.array([comp.f1, comp.f2, comp.f3])
    # the late frame looks like an error of the distance travelled in 2.5 ms (about
    # 0.1 mm here) to the paper's law, and like none to the compensated one
    assert abs(out["paper"][1] - out["improved"][1]) > 10.0


def test_computation_delay_applies_each_force_one_sample_later():
    """The force sequence with computation_delay = 1 is the sequence without, one sample
    later (the first sample repeats the force computed at initialisation)."""
    tr = traj.square(ISO, 0.05, 3.0)
    seqs = {}
    for delay in (0, 1):
        rng = np.random.default_rng(3)          # the same measurements for both
        comp = C.JointCTC()
        comp.computation_delay = delay
        comp.initialize()
        forces = [(comp.f1, comp.f2, comp.f3)]
        for n in range(60):
            p, v, a = tr.evaluate((n + 1) * H)
            for name, val in zip(("x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref",
                                  "ax_ref", "ay_ref", "az_ref"), (*p, *v, *a)):
                setattr(comp, name, val)
            q = m.ikm(p, P) + rng.normal(0.0, 5e-6, 3)
            comp.q1_m, comp.q2_m, comp.q3_m = q
            comp.step(n * H, H)
            forces.append((comp.f1, comp.f2, comp.f3))
        seqs[delay] = np.array(forces)
    assert_allclose(seqs[1][1:], seqs[0][:-1], rtol=0, atol=0)
    assert np.max(np.abs(seqs[0][1:] - seqs[0][:-1])) > 1.0     # a sequence that moves


# --- the settled start and the metrics window ---------------------------------------------

def _run(raw, path=SCENARIOS / "square_single_axis.yaml"):
    sc = S.from_dict(raw, path)
    return sc, engine.run(sc, engine.make_instances(sc, "in-process"))


def test_settled_start_holds_the_pose_before_the_square():
    """The single-axis PID starts with an empty integral under gravity: Z sags by about
    0.5 mm in the first 50 ms. With the settled start (the reference held for 0.5 s) that
    sag is over before the square begins, and the metrics window starts with the square."""
    raw = S.read_raw(SCENARIOS / "square_single_axis.yaml")
    sc, res = _run(raw)
    assert sc.window == (0.5, 1.75)
    z = res.data[:, 1 + res.columns.index("plant.z")] - ISO[2]
    t = res.data[:, 0]
    assert np.min(z[t < 0.1]) < -200e-6           # the sag, before the square
    assert np.max(np.abs(z[t >= 0.5])) < 0.1 * abs(np.min(z[t < 0.1]))   # settled
    cold = copy.deepcopy(raw)
    cold["components"]["trajectory"]["parameters"]["t_start"] = 0.0
    cold["stop_time"] = 1.25
    _, res0 = _run(cold)
    settled = metrics.summary(res)["static_error_um"]
    unsettled = metrics.summary(res0)["static_error_um"]
    assert unsettled > settled + 20.0, (unsettled, settled)


def test_bias_and_tracking_split_the_error(tmp_path):
    """A constant offset is all bias: tracking 0, and no start overshoot counted; a
    sinusoidal error around zero is all tracking."""
    sc = S.load(SCENARIOS / "square.yaml")
    n = sc.n_ticks + 1
    t = np.arange(n) * sc.step
    tr = traj.square(ISO, 0.05, 3.0, t_start=0.5)
    ref = np.array([tr.evaluate(x)[0] for x in t])
    offset = np.array([30e-6, -40e-6, 0.0])
    cols = ["trajectory.x", "trajectory.y", "trajectory.z", "plant.x", "plant.y", "plant.z"]

    def summary(act):
        data = np.column_stack([t, ref, act])
        return metrics.summary(engine.RunResult(sc, "in-process", cols, data, True, None,
                                                n - 1, 1.0, 0.0))

    s = summary(ref + offset)
    assert s["bias_um"] == pytest.approx(50.0, rel=1e-9)
    assert s["static_error_um"] == pytest.approx(50.0, rel=1e-9)
    assert s["tracking_mean_um"] == pytest.approx(0.0, abs=1e-6)
    assert s["start_overshoot_um"] < 0.01     # the reference alone passes its corner by 1e-4 um
    wave = np.column_stack([20e-6 * np.sin(2 * np.pi * 7 * t), np.zeros(n), np.zeros(n)])
    s = summary(ref + wave)
    assert s["bias_um"] < 1.0
    assert s["tracking_mean_um"] == pytest.approx(s["static_error_um"], rel=0.05)


def test_window_from_a_parameter_and_its_errors(tmp_path):
    raw = square()
    raw["metrics"]["window"] = ["trajectory.t_strat", None]
    check(tmp_path, raw, "metrics.window[0]", "not a Real parameter of trajectory",
          "did you mean 't_start'")
    raw["metrics"]["window"] = ["trajectory.t_start", 0.2]
    check(tmp_path, raw, "metrics.window", "expected start_time <= start < end")


# --- exact multi-rate timing --------------------------------------------------------------

def test_camera_frames_between_its_steps_are_refused(tmp_path):
    """A 250 Hz camera stepped at 400 Hz would sample the pose at the ticks and stamp its
    frames with instants in between: refused before anything runs, with rates that work."""
    raw = square()
    raw["components"]["camera"]["parameters"]["frame_rate"] = 250.0
    line = check(tmp_path, raw, "components.camera.parameters.frame_rate",
                 "250 Hz fall between the camera's steps at 400 Hz", "400, 200, 133.333, 100")
    assert "multiple of 250 Hz" in line


def test_camera_fmu_refuses_such_a_step_in_another_master(fmu_dir):
    """The same check inside the component, for a master that did not make it."""
    cam = C.Camera()
    cam.frame_rate = 250.0
    cam.initialize()
    with pytest.raises(C.ComponentError, match="fall between the camera's steps"):
        cam.step(0.0, H)


def test_a_slower_reference_is_refused_for_the_metrics(tmp_path):
    """A trajectory stepped at 100 Hz in a 400 Hz loop holds its reference between steps;
    the error would be measured against stale values: refused."""
    raw = square()
    raw["components"]["trajectory"]["rate_hz"] = 100.0
    check(tmp_path, raw, "metrics.reference", "trajectory steps at 100 Hz",
          "slower than the base tick (400 Hz)")


def test_a_bad_law_is_refused_before_anything_runs(tmp_path):
    raw = square()
    raw["components"]["controller"]["parameters"]["law"] = "papr"
    check(tmp_path, raw, "components.controller.parameters.law",
          "expected one of paper, improved")


def test_a_bad_cartesian_velocity_is_refused_before_anything_runs(tmp_path):
    raw = yaml.safe_load((SCENARIOS / "square_cartesian_ctc.yaml").read_text())
    raw["components"]["controller"]["parameters"]["velocity"] = "jacobi"
    check(tmp_path, raw, "components.controller.parameters.velocity",
          "expected one of pose_difference, jacobian instead of 'jacobi'")


def test_improved_law_runs_from_the_command_line(tmp_path):
    raw = square()
    raw["components"]["controller"]["parameters"]["law"] = "improved"
    path = tmp_path / "improved.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"), "--mode", "in-process")
    assert proc.returncode == 0, proc.stderr
    assert "improved law" in proc.stdout and "bias" in proc.stdout


@pytest.mark.slow
def test_summary_and_figure_say_which_window_the_figures_cover(tmp_path):
    """summary.json names the metrics window; the figure greys the settle time out."""
    import json

    out = tmp_path / "out"
    proc = run_cli("run", str(SCENARIOS / "square.yaml"), "--out", str(out), "--mode",
                   "in-process", "--plot")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["metrics_window_s"] == [0.5, 1.75]
    assert "accuracy over 0.5 to 1.75 s" in proc.stdout
    assert (out / "path_error.png").stat().st_size > 20_000
