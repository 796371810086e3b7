"""The behaviour of every co-simulation component, independent of FMI.

Each class declares its variables (:class:`Var`: name, causality, unit, description,
start value) and keeps their values as attributes of the same names. The FMU slaves in
``fmus/<component>/`` expose exactly these variables through pythonfmu (see
:mod:`orthoglide.fmi`); the master's in-process mode drives the same objects directly.

Stepping semantics (what ``step(t, h)`` means):
  * ``Plant`` integrates over [t, t + h] with its force inputs held constant;
  * ``TrajectorySource`` outputs the reference at t + h;
  * the samplers (``Camera``, ``Encoders``) and the controllers read their inputs as the
    values at t + h, the end of the step, and set their outputs for that instant. The
    master steps the plant before them within a tick, so they see the pose it reached.
``initialize()`` is called once parameters and initial inputs are set (FMI: at
exitInitializationMode) and sets the outputs at the start time.
A failure raises :class:`ComponentError` with a sentence for the user.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels as k
from . import trajectory as traj
from .control import CartesianCTC, ReferenceHistory, VelocityFromFrames, triple_pole_gains
from .model import Workspace
from .params import FIELDS, META, Params


class ComponentError(RuntimeError):
    """A component cannot go on (the plant left the workspace, a bad parameter...)."""


@dataclass(frozen=True)
class Var:
    """One interface variable of a component."""

    name: str
    causality: str            # "input", "output" or "parameter"
    unit: str
    description: str
    start: float | int | str = 0.0
    type: str = "Real"        # "Real", "Integer" or "String"


def _vec(prefix: str, causality: str, unit: str, what: str, suffix: str = "",
         start=(0.0, 0.0, 0.0)) -> tuple[Var, ...]:
    return tuple(Var(f"{prefix}{ax}{suffix}", causality, unit, f"{what}, {ax.upper()} component",
                     s) for ax, s in zip("xyz", start))


def _model_params(role: str) -> tuple[Var, ...]:
    true = Params()
    return tuple(Var(n, "parameter", META[n]["unit"], f"{role}: {META[n]['description']}",
                     getattr(true, n)) for n in FIELDS)


class Component:
    """Base: variables as attributes initialised to their start values."""

    VARIABLES: tuple[Var, ...] = ()

    def __init__(self) -> None:
        for v in self.VARIABLES:
            setattr(self, v.name, v.start)

    @classmethod
    def variables(cls, causality: str) -> tuple[Var, ...]:
        return tuple(v for v in cls.VARIABLES if v.causality == causality)

    def params(self) -> Params:
        """The model parameters currently set on this component."""
        return Params(**{n: float(getattr(self, n)) for n in FIELDS})

    def initialize(self) -> None:  # pragma: no cover - overridden
        pass

    def step(self, t: float, h: float) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


_ISO = Params().isotropic_pose


class Plant(Component):
    """The Orthoglide: actuator forces in, true pose and joint state out."""

    DESCRIPTION = ("Orthoglide 3-axis translational parallel robot: full rigid-body dynamics "
                   "(eq. 9), fixed-step RK4 integration")
    VARIABLES = (
        Var("f1", "input", "N", "actuator force of leg 1 (slides along Z)"),
        Var("f2", "input", "N", "actuator force of leg 2 (slides along X)"),
        Var("f3", "input", "N", "actuator force of leg 3 (slides along Y)"),
        *_vec("", "output", "m", "platform position", start=tuple(_ISO)),
        *_vec("v", "output", "m/s", "platform velocity"),
        Var("q1", "output", "m", "actuated joint position of leg 1 (eq. 1)"),
        Var("q2", "output", "m", "actuated joint position of leg 2 (eq. 1)"),
        Var("q3", "output", "m", "actuated joint position of leg 3 (eq. 1)"),
        Var("qd1", "output", "m/s", "actuated joint velocity of leg 1"),
        Var("qd2", "output", "m/s", "actuated joint velocity of leg 2"),
        Var("qd3", "output", "m/s", "actuated joint velocity of leg 3"),
        *_model_params("true plant"),
        *_vec("", "parameter", "m", "initial platform position", suffix="0", start=tuple(_ISO)),
        Var("n_substeps", "parameter", "1", "RK4 sub-steps per communication step", 4,
            "Integer"),
        Var("workspace_low", "parameter", "m", "lower bound of each coordinate of the workspace "
            "box, relative to the isotropic pose", Workspace().low),
        Var("workspace_high", "parameter", "m", "upper bound of each coordinate of the workspace "
            "box, relative to the isotropic pose", Workspace().high),
    )

    def initialize(self) -> None:
        pa = self.params()
        self._p = pa.to_array()
        if int(self.n_substeps) < 1:
            raise ComponentError(f"n_substeps = {self.n_substeps}: expected an integer >= 1")
        self._ws = Workspace(float(self.workspace_low), float(self.workspace_high))
        self._iso = pa.isotropic_pose
        self._state = np.array([self.x0, self.y0, self.z0, 0.0, 0.0, 0.0], dtype=float)
        self._joints = np.zeros(6)
        self._n_sub = int(self.n_substeps)
        problem = self._ws.problem(self._state[:3], pa)
        if problem:
            raise ComponentError(f"initial pose: {problem}")
        k.joint_state(self._state, self._p, self._joints)
        self._publish()

    def _publish(self) -> None:
        self.x, self.y, self.z, self.vx, self.vy, self.vz = self._state.tolist()
        self.q1, self.q2, self.q3, self.qd1, self.qd2, self.qd3 = self._joints.tolist()

    def step(self, t: float, h: float) -> None:
        st = k.plant_step(self._state, self._joints, float(self.f1), float(self.f2),
                          float(self.f3), h, self._n_sub, self._p)
        if st != k.OK:
            raise ComponentError(f"plant at t = {t + h:.6g} s: {k.STATUS_TEXT[st]} near "
                                 f"X = {np.round(self._state[:3] * 1e3, 3).tolist()} mm")
        self._publish()
        lo, hi, a = self._ws.low - Workspace.TOL, self._ws.high + Workspace.TOL, self._iso[2]
        if not (lo <= self.x <= hi and lo <= self.y <= hi and lo <= self.z - a <= hi):
            raise ComponentError(f"plant at t = {t + h:.6g} s: "
                                 f"{self._ws.problem(self._state[:3], self._p)}")


class Encoders(Component):
    """Joint encoders: joint positions quantised at a resolution."""

    DESCRIPTION = "Linear encoders of the three actuated joints, quantised at a resolution"
    VARIABLES = (
        Var("q1", "input", "m", "true joint position of leg 1"),
        Var("q2", "input", "m", "true joint position of leg 2"),
        Var("q3", "input", "m", "true joint position of leg 3"),
        Var("q1_m", "output", "m", "measured joint position of leg 1"),
        Var("q2_m", "output", "m", "measured joint position of leg 2"),
        Var("q3_m", "output", "m", "measured joint position of leg 3"),
        Var("resolution", "parameter", "m", "encoder resolution: the reading is the count "
            "nearest the position times the resolution", 10e-6),
    )

    def initialize(self) -> None:
        if not float(self.resolution) > 0.0:
            raise ComponentError(f"resolution = {self.resolution}: expected a value > 0 m")
        self.step(0.0, 0.0)

    def step(self, t: float, h: float) -> None:
        r = float(self.resolution)
        self.q1_m = round(float(self.q1) / r) * r
        self.q2_m = round(float(self.q2) / r) * r
        self.q3_m = round(float(self.q3) / r) * r


class Camera(Component):
    """High-speed camera: pose with Gaussian noise, at a frame rate, after a latency.

    Frames are taken at t = k / frame_rate (k = 0, 1, ...) from the pose at that instant,
    with independent Gaussian noise of standard deviation ``sigma`` on each axis. A frame
    taken at t_k is output from the first step end >= t_k + latency, and held until the
    next one arrives. The robot is taken at rest before t = 0, so the output at start is a
    frame of the initial pose, dated one frame period earlier.
    """

    DESCRIPTION = "Camera measuring the platform pose: Gaussian noise, frame rate, latency"
    VARIABLES = (
        *_vec("", "input", "m", "true platform position"),
        *_vec("", "output", "m", "measured platform position", suffix="_m"),
        Var("t_frame", "output", "s", "capture time of the frame being output"),
        Var("frame", "output", "1", "number of frames delivered so far", 0, "Integer"),
        Var("sigma", "parameter", "m", "standard deviation of the measurement noise, per axis",
            10e-6),
        Var("latency", "parameter", "s", "time from frame capture to output", 0.0025),
        Var("frame_rate", "parameter", "Hz", "frames per second", 400.0),
        Var("seed", "parameter", "1", "seed of the noise generator", 0, "Integer"),
    )
    _BATCH = 1024

    def initialize(self) -> None:
        if not float(self.frame_rate) > 0.0:
            raise ComponentError(f"frame_rate = {self.frame_rate}: expected a value > 0 Hz")
        if float(self.latency) < 0.0 or float(self.sigma) < 0.0:
            raise ComponentError("latency and sigma: expected values >= 0")
        self._rng = np.random.Generator(np.random.PCG64(int(self.seed)))
        self._noise = []
        self._period = 1.0 / float(self.frame_rate)
        self._eps = 1e-9 * self._period
        self._pending = []            # frames taken, not yet delivered: (t_capture, x, y, z)
        self._latency = float(self.latency)
        self._next_k = 0
        pose = self._noisy()
        self.x_m, self.y_m, self.z_m = pose
        self.t_frame = -self._period
        self.frame = 0
        self._capture(0.0)
        self._deliver(0.0)

    def _noisy(self) -> tuple[float, float, float]:
        if len(self._noise) < 3:
            self._noise = self._rng.standard_normal(3 * self._BATCH).tolist()[::-1]
        s = float(self.sigma)
        n = self._noise
        return (float(self.x) + s * n.pop(), float(self.y) + s * n.pop(),
                float(self.z) + s * n.pop())

    def _capture(self, now: float) -> None:
        while self._next_k * self._period <= now + self._eps:
            self._pending.append((self._next_k * self._period, *self._noisy()))
            self._next_k += 1

    def step(self, t: float, h: float) -> None:
        now = t + h
        if h > self._period + self._eps:
            raise ComponentError(f"camera: frame_rate = {self.frame_rate} Hz is faster than its "
                                 f"step rate {1.0 / h:.6g} Hz; step the camera at the frame rate "
                                 "or faster")
        self._capture(now)
        self._deliver(now)

    def _deliver(self, now: float) -> None:
        lat = self._latency
        pend = self._pending
        while pend and pend[0][0] + lat <= now + self._eps:
            tc, x, y, z = pend.pop(0)
            self.t_frame, self.x_m, self.y_m, self.z_m = tc, x, y, z
            self.frame += 1


class TrajectorySource(Component):
    """Reference trajectory: pose, velocity and acceleration of rest-to-rest quintics."""

    DESCRIPTION = "Reference trajectory: rest-to-rest fifth-order polynomial segments"
    VARIABLES = (
        *_vec("", "output", "m", "reference position", start=tuple(_ISO)),
        *_vec("v", "output", "m/s", "reference velocity"),
        *_vec("a", "output", "m/s2", "reference acceleration"),
        Var("t_end", "output", "s", "time at which the trajectory ends"),
        Var("shape", "parameter", "", f"trajectory shape: {', '.join(traj.SHAPES)}", "square",
            "String"),
        Var("size", "parameter", "m", "size of the shape (side of the square)", 0.05),
        Var("peak_accel", "parameter", "m/s2", "peak acceleration of every segment", 3.0),
        *_vec("", "parameter", "m", "start point of the shape", suffix="0", start=tuple(_ISO)),
        Var("t_start", "parameter", "s", "time at which the motion starts", 0.0),
    )

    def initialize(self) -> None:
        if not float(self.size) > 0.0 or not float(self.peak_accel) > 0.0:
            raise ComponentError("size and peak_accel: expected values > 0")
        try:
            self._traj = traj.make(str(self.shape), (self.x0, self.y0, self.z0),
                                   float(self.size), float(self.peak_accel),
                                   float(self.t_start))
        except ValueError as exc:
            raise ComponentError(str(exc)) from None
        self.t_end = self._traj.t_end
        self._set(0.0)

    def _set(self, t: float) -> None:
        (self.x, self.y, self.z), (self.vx, self.vy, self.vz), (self.ax, self.ay, self.az) = \
            self._traj.evaluate(t)

    def step(self, t: float, h: float) -> None:
        self._set(t + h)


class VisionCTC(Component):
    """Vision-based computed torque control (the paper's Fig. 5).

    Pose from the camera only; velocity by backward difference of consecutive frames
    (:class:`orthoglide.control.VelocityFromFrames`); Cartesian computed torque
    (:class:`orthoglide.control.CartesianCTC`) with the controller's own model parameters.
    With ``delay_compensation`` = 1 the errors are formed against the reference at the
    instant each measurement belongs to (the frame's capture time for the pose, the
    midpoint of the two frames for the velocity), read from the references received so
    far (:class:`orthoglide.control.ReferenceHistory`); with 0, against the current
    reference, as drawn in the paper's Fig. 5.
    """

    DESCRIPTION = "Vision-based Cartesian computed torque controller (pose from the camera)"
    VARIABLES = (
        *_vec("", "input", "m", "reference position", suffix="_ref", start=tuple(_ISO)),
        *_vec("v", "input", "m/s", "reference velocity", suffix="_ref"),
        *_vec("a", "input", "m/s2", "reference acceleration", suffix="_ref"),
        *_vec("", "input", "m", "measured platform position (camera)", suffix="_m",
              start=tuple(_ISO)),
        Var("t_frame", "input", "s", "capture time of the camera frame"),
        Var("f1", "output", "N", "actuator force command of leg 1"),
        Var("f2", "output", "N", "actuator force command of leg 2"),
        Var("f3", "output", "N", "actuator force command of leg 3"),
        *_vec("v", "output", "m/s", "estimated platform velocity", suffix="_est"),
        *_model_params("controller model"),
        Var("bandwidth_hz", "parameter", "Hz", "PID tuning: triple closed-loop pole at "
            "2*pi*bandwidth_hz (Kd = 3w, Kp = 3w^2, Ki = w^3)", 6.0),
        Var("f_max", "parameter", "N", "actuator force saturation", 600.0),
        Var("velocity_cutoff_hz", "parameter", "Hz", "low-pass cut-off of the velocity "
            "estimate (0 = plain backward difference)", 0.0),
        Var("delay_compensation", "parameter", "1", "1: compare each measurement with the "
            "reference of its own instant (frame time stamps); 0: with the current reference",
            1, "Integer"),
    )

    def initialize(self) -> None:
        if not float(self.bandwidth_hz) > 0.0 or not float(self.f_max) > 0.0:
            raise ComponentError("bandwidth_hz and f_max: expected values > 0")
        self._ctc = CartesianCTC(self.params().to_array(),
                                 triple_pole_gains(float(self.bandwidth_hz)), float(self.f_max))
        self._vel = VelocityFromFrames(float(self.velocity_cutoff_hz))
        self._vel.reset(float(self.t_frame), (self.x_m, self.y_m, self.z_m))
        self._compensate = int(self.delay_compensation) != 0
        self._history = ReferenceHistory()
        self._control(0.0, 0.0)

    def _control(self, t: float, h: float) -> None:
        pose = (self.x_m, self.y_m, self.z_m)
        t_frame = self.t_frame
        v = self._vel.update(t_frame, pose)
        ref = (self.x_ref, self.y_ref, self.z_ref)
        vref = (self.vx_ref, self.vy_ref, self.vz_ref)
        if self._compensate:
            hist = self._history
            hist.push(t + h, (*ref, *vref))
            ref = hist.at(t_frame)[:3]
            vref = hist.at(self._vel.t_estimate)[3:]
        e = (ref[0] - pose[0], ref[1] - pose[1], ref[2] - pose[2])
        ev = (vref[0] - v[0], vref[1] - v[1], vref[2] - v[2])
        (self.f1, self.f2, self.f3), st = self._ctc.command(
            e, ev, (self.ax_ref, self.ay_ref, self.az_ref), pose, v, h)
        if st == k.UNREACHABLE:
            raise ComponentError(f"controller at t = {t + h:.6g} s: the measured pose "
                                 f"{[round(c * 1e3, 3) for c in pose]} mm is unreachable for "
                                 "its model")
        self.vx_est, self.vy_est, self.vz_est = v

    def step(self, t: float, h: float) -> None:
        self._control(t, h)


#: every component kind, by the name scenarios and FMUs use
KINDS: dict[str, type[Component]] = {
    "plant": Plant,
    "encoders": Encoders,
    "camera": Camera,
    "trajectory": TrajectorySource,
    "vision_ctc": VisionCTC,
}
