"""Each component FMU, built by pythonfmu and driven by fmpy alone, against the model code."""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from master.library import build
from orthoglide import components as C
from orthoglide import kernels as k
from orthoglide import trajectory as traj
from orthoglide.params import Params

H = 1.0 / 400.0


class Driven:
    """An FMU driven step by step through fmpy's FMU2Slave (not through our master)."""

    def __init__(self, path, name, params):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.set(params)
        self.fmu.enterInitializationMode()

    def set(self, values: dict):
        for n, v in values.items():
            var = self.vars[n]
            if var.type == "Real":
                self.fmu.setReal([var.valueReference], [float(v)])
            elif var.type == "Integer":
                self.fmu.setInteger([var.valueReference], [int(v)])
            else:
                self.fmu.setString([var.valueReference], [str(v)])

    def get(self, names):
        out = []
        for n in names:
            var = self.vars[n]
            f = self.fmu.getReal if var.type == "Real" else self.fmu.getInteger
            out.append(f([var.valueReference])[0])
        return out

    def close(self):
        import shutil

        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def outputs_of(cls):
    return [v.name for v in cls.variables("output")]


def drive_both(kind, params, inputs_seq, h=H):
    """Run the FMU (through fmpy) and the component object on the same inputs; returns
    both output histories (rows = after init, then after each step)."""
    cls = C.KINDS[kind]
    names = outputs_of(cls)
    fmu = Driven(build.fmu_path(kind), kind, params)
    obj = cls()
    for n, v in params.items():
        setattr(obj, n, v)
    first = inputs_seq[0] if inputs_seq else {}
    fmu.set(first)
    for n, v in first.items():
        setattr(obj, n, v)
    fmu.fmu.exitInitializationMode()
    obj.initialize()
    a, b = [fmu.get(names)], [[getattr(obj, n) for n in names]]
    for i, inp in enumerate(inputs_seq[1:]):
        fmu.set(inp)
        for n, v in inp.items():
            setattr(obj, n, v)
        fmu.fmu.doStep(i * h, h)
        obj.step(i * h, h)
        a.append(fmu.get(names))
        b.append([getattr(obj, n) for n in names])
    fmu.close()
    return np.array(a, float), np.array(b, float), names


@pytest.mark.parametrize("kind", list(build.SOURCES))
def test_fmpy_validate(fmu_dir, kind):
    """fmpy's model-description validation finds no problem in any of our FMUs."""
    assert validate_fmu(str(build.fmu_path(kind, fmu_dir))) == []


@pytest.mark.parametrize("kind", list(build.SOURCES))
def test_every_variable_has_unit_and_description(fmu_dir, kind):
    md = read_model_description(str(build.fmu_path(kind, fmu_dir)))
    assert md.coSimulation is not None and md.description
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type in ("Real", "Float64") and v.causality != "independent":
            assert v.unit, f"{kind}.{v.name} has no unit"
    declared = {v.name for v in C.KINDS[kind].VARIABLES}
    # FMI 3.0 adds its independent variable, time
    assert declared == {v.name for v in md.modelVariables if v.causality != "independent"}


def test_plant_fmu_against_the_integrator(fmu_dir):
    """The plant FMU under constant forces follows the model package's RK4 integrator."""
    forces = {"f1": 120.0, "f2": -60.0, "f3": 45.0}
    seq = [forces] * 41
    fmu, obj, names = drive_both("plant", {"n_substeps": 4}, seq)
    p = Params().to_array()
    state = np.array([0.0, 0.0, 0.31, 0.0, 0.0, 0.0])
    ref = [state[:3].copy()]
    for _ in range(40):
        assert k.integrate(state, 120.0, -60.0, 45.0, H, 4, p) == k.OK
        ref.append(state[:3].copy())
    ref = np.array(ref)
    pos = fmu[:, [names.index(a) for a in "xyz"]]
    assert np.max(np.abs(pos - ref)) < 1e-12
    assert np.max(np.abs(fmu - obj)) < 1e-12
    assert np.max(np.abs(pos[-1] - pos[0])) > 1e-3        # it did move
    # joint outputs are the inverse kinematics of the pose
    q = fmu[-1, [names.index(n) for n in ("q1", "q2", "q3")]]
    q_ref = k.ikm(*pos[-1], p)[:3]
    assert np.allclose(q, q_ref, atol=1e-15)


def test_encoder_fmu_quantises(fmu_dir):
    rng = np.random.default_rng(3)
    seq = [{"q1": a, "q2": b, "q3": c} for a, b, c in rng.uniform(-0.05, 0.05, (20, 3))]
    fmu, obj, names = drive_both("encoders", {"resolution": 10e-6}, seq)
    q = np.array([[s["q1"], s["q2"], s["q3"]] for s in seq])
    expected = np.round(q / 10e-6) * 10e-6
    assert np.allclose(fmu, expected, atol=1e-15)
    assert np.max(np.abs(fmu - q)) <= 5e-6 + 1e-15
    assert np.max(np.abs(fmu - q)) > 1e-6            # it does quantise


def test_trajectory_fmu_is_the_quintic_square(fmu_dir):
    seq = [{}] * 600
    fmu, obj, names = drive_both("trajectory", {"size": 0.05, "peak_accel": 3.0}, seq)
    ref = traj.square((0.0, 0.0, 0.31), 0.05, 3.0)
    assert math.isclose(fmu[0, names.index("t_end")], 4 * traj.segment_duration(0.05, 3.0))
    for i in (0, 1, 77, 124, 300, 599):
        p, v, a = ref.evaluate(i * H)
        row = fmu[i]
        assert np.allclose([row[names.index(n)] for n in ("x", "y", "z")], p, atol=1e-15)
        assert np.allclose([row[names.index(n)] for n in ("vx", "vy", "vz")], v, atol=1e-15)
        assert np.allclose([row[names.index(n)] for n in ("ax", "ay", "az")], a, atol=1e-12)
    acc = np.linalg.norm(fmu[:, [names.index(n) for n in ("ax", "ay", "az")]], axis=1)
    assert 2.9 < acc.max() <= 3.0 + 1e-9          # the peak acceleration is 3 m/s^2


def test_camera_fmu_noise_rate_latency(fmu_dir):
    """Gaussian noise of the set sigma, frames at the set rate, output after the latency."""
    n = 2001
    seq = [{"x": 0.01 * i * H, "y": 0.0, "z": 0.31} for i in range(n)]
    params = {"sigma": 1e-5, "latency": 0.005, "frame_rate": 200.0, "seed": 7}
    fmu, obj, names = drive_both("camera", params, seq)
    assert np.array_equal(fmu, obj)
    t = np.arange(n) * H
    frame = fmu[:, names.index("frame")]
    tf = fmu[:, names.index("t_frame")]
    # 200 Hz frames with a 400 Hz step: a new frame every second step, 5 ms old
    assert np.all(np.diff(frame[4:]) == np.tile([1, 0], (n - 5) // 2 + 1)[: n - 5]) or \
        np.all(np.diff(frame[4:]) == np.tile([0, 1], (n - 5) // 2 + 1)[: n - 5])
    new = np.flatnonzero(np.diff(frame)) + 1
    assert np.allclose(t[new] - tf[new], 0.005, atol=1e-12)
    noise = fmu[new, names.index("y_m")]
    assert abs(np.std(noise) - 1e-5) < 0.1e-5
    assert abs(np.mean(noise)) < 0.2e-5


def test_two_instances_of_one_fmu(fmu_dir):
    """Two cameras in one process (the second pythonfmu instance) run, each its own noise."""
    a = Driven(build.fmu_path("camera"), "cam_a", {"seed": 1})
    b = Driven(build.fmu_path("camera"), "cam_b", {"seed": 2})
    for d in (a, b):
        d.set({"x": 0.0, "y": 0.0, "z": 0.31})
        d.fmu.exitInitializationMode()
    for i in range(3):
        a.fmu.doStep(i * H, H)
        b.fmu.doStep(i * H, H)
    xa, xb = a.get(["x_m"])[0], b.get(["x_m"])[0]
    assert xa != xb and abs(xa) < 1e-4 and abs(xb) < 1e-4
    a.close()
    b.close()


def test_vision_ctc_fmu_against_the_law(fmu_dir):
    """The controller FMU gives the forces of the computed torque law of the model package."""
    ref = traj.square((0.0, 0.0, 0.31), 0.05, 3.0)
    rng = np.random.default_rng(0)
    seq = []
    for i in range(200):
        p, v, a = ref.evaluate(i * H)
        m = np.array(p) + rng.normal(0, 2e-5, 3)
        seq.append({"x_ref": p[0], "y_ref": p[1], "z_ref": p[2], "vx_ref": v[0], "vy_ref": v[1],
                    "vz_ref": v[2], "ax_ref": a[0], "ay_ref": a[1], "az_ref": a[2],
                    "x_m": m[0], "y_m": m[1], "z_m": m[2], "t_frame": (i - 1) * H})
    fmu, obj, names = drive_both("vision_ctc", {"bandwidth_hz": 6.0}, seq)
    assert np.array_equal(fmu, obj)
    f = fmu[:, [names.index(n) for n in ("f1", "f2", "f3")]]
    assert np.all(np.abs(f) <= 600.0) and np.max(np.abs(f)) > 10.0
    # at rest at the start, with zero error, the force is the model's gravity compensation
    g = k.inverse_dynamics(seq[0]["x_m"], seq[0]["y_m"], seq[0]["z_m"], 0, 0, 0,
                           *(np.array([seq[0]["x_ref"], seq[0]["y_ref"], seq[0]["z_ref"]])
                             - [seq[0]["x_m"], seq[0]["y_m"], seq[0]["z_m"]])
                           * (2 * np.pi * 6) ** 2 * 3, Params().to_array())
    assert np.allclose(f[0], g[:3], atol=1e-9)
