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

from . import kernel_api as k
from . import trajectory as traj
from .control import BackwardDifference, ReferenceHistory, control_options, triple_pole_gains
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
    min: float | None = None  # the range a parameter may take (inclusive; None: unbounded),
    max: float | None = None  # declared as the FMI variable's min and max


def _vec(prefix: str, causality: str, unit: str, what: str, suffix: str = "",
         start=(0.0, 0.0, 0.0)) -> tuple[Var, ...]:
    return tuple(Var(f"{prefix}{ax}{suffix}", causality, unit, f"{what}, {ax.upper()} component",
                     s) for ax, s in zip("xyz", start))


def _joints(name: str, causality: str, unit: str, what: str) -> tuple[Var, ...]:
    """Variables q1.. (``name`` with {i} for the leg) for the three legs."""
    axes = {1: "Z", 2: "X", 3: "Y"}
    return tuple(Var(name.format(i=i), causality, unit, f"{what} of leg {i} (slides along "
                     f"{axes[i]})") for i in (1, 2, 3))


def _model_params(role: str) -> tuple[Var, ...]:
    true = Params()
    return tuple(Var(n, "parameter", META[n]["unit"], f"{role}: {META[n]['description']}",
                     getattr(true, n), min=META[n]["min"], max=META[n]["max"]) for n in FIELDS)


class ComponentModel:
    """Base: variables as attributes initialised to their start values."""

    VARIABLES: tuple[Var, ...] = ()
    #: for a sensor: the parameter that states its accuracy, in m (the sweep tables'
    #: "sensor accuracy" of the sensor that feeds the controller); None for the others
    ACCURACY: str | None = None
    #: what the component is, for studies that pick components by role: "plant",
    #: "sensor", "trajectory" or "controller"
    ROLE: str | None = None

    def __init__(self) -> None:
        for v in self.VARIABLES:
            setattr(self, v.name, v.start)

    @classmethod
    def variables(cls, causality: str) -> tuple[Var, ...]:
        return tuple(v for v in cls.VARIABLES if v.causality == causality)

    @classmethod
    def problems(cls, values: dict, step_hz: float,
                 stop_time: float = 0.0) -> list[tuple[str, str]]:
        """What is wrong with these parameter values (name -> value, every parameter) for a
        component stepped at ``step_hz`` in a run of ``stop_time`` s (0: not known):
        (parameter, sentence) pairs. The master calls it before anything runs;
        ``initialize`` repeats the checks it can (see :meth:`_check_parameters`) for other
        masters."""
        return []

    def _check_parameters(self, step_hz: float = 0.0) -> None:
        """Raise ComponentError if :meth:`problems` finds anything in the values set."""
        values = {v.name: getattr(self, v.name) for v in self.variables("parameter")}
        trouble = self.problems(values, step_hz)
        if trouble:
            raise ComponentError(f"{type(self).__name__}: "
                                 + "; ".join(f"{name}: {text}" for name, text in trouble))

    def _check_step(self, h: float) -> None:
        """Repeat the checks for the rate a step of ``h`` implies, once per step size (for
        a master that did not check the rates beforehand; h = t(n+1) - t(n) varies in its
        last bits, so only a change beyond 1e-9 relative counts). ``initialize`` sets
        ``_checked_h = None``."""
        checked = self._checked_h
        if checked is None or abs(h - checked) > 1e-9 * checked:
            self._check_parameters(1.0 / h)
            self._checked_h = h

    def params(self) -> Params:
        """The model parameters currently set on this component."""
        return Params(**{n: float(getattr(self, n)) for n in FIELDS})

    def initialize(self) -> None:  # pragma: no cover - overridden
        pass

    def step(self, t: float, h: float) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


_ISO = Params().isotropic_pose


class Plant(ComponentModel):
    """The Orthoglide: actuator forces in, true pose and joint state out."""

    ROLE = "plant"

    DESCRIPTION = ("Orthoglide 3-axis translational parallel robot: full rigid-body dynamics "
                   "(eq. 9), fixed-step RK4 integration")
    VARIABLES = (
        *_joints("f{i}", "input", "N", "actuator force"),
        *_vec("", "output", "m", "platform position", start=tuple(_ISO)),
        *_vec("v", "output", "m/s", "platform velocity"),
        *_joints("q{i}", "output", "m", "actuated joint position (eq. 1)"),
        *_joints("qd{i}", "output", "m/s", "actuated joint velocity"),
        *_model_params("true plant"),
        *_vec("", "parameter", "m", "initial platform position", suffix="0", start=tuple(_ISO)),
        Var("n_substeps", "parameter", "1", "RK4 sub-steps per communication step", 4,
            "Integer", min=1, max=1000),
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


class Encoders(ComponentModel):
    """Joint encoders: joint positions quantised at a resolution."""

    ROLE = "sensor"

    DESCRIPTION = "Linear encoders of the three actuated joints, quantised at a resolution"
    ACCURACY = "resolution"
    VARIABLES = (
        *_joints("q{i}", "input", "m", "true joint position"),
        *_joints("q{i}_m", "output", "m", "measured joint position"),
        Var("resolution", "parameter", "m", "encoder resolution: the reading is the count "
            "nearest the position times the resolution", 10e-6, min=0.0),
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


def frame_timing_problems(frame_rate: float, step_hz: float) -> list[tuple[str, str]]:
    """A camera samples the pose it is given at its step points, so every frame instant
    k / frame_rate must be one: the step rate must be a whole multiple of the frame rate.
    Otherwise a frame would be stamped with an instant whose pose it never saw."""
    ratio = step_hz / frame_rate
    n = round(ratio)
    if n >= 1 and abs(ratio - n) <= 1e-9 * ratio:
        return []
    work = ", ".join(f"{step_hz / m:.6g}" for m in range(1, 5))
    return [("frame_rate", f"frames at {frame_rate:g} Hz fall between the camera's steps at "
             f"{step_hz:g} Hz (a frame would be stamped with an instant whose pose it never "
             f"saw); use a frame rate of {step_hz:g} Hz divided by a whole number ({work}, "
             f"... Hz), or step the camera at a whole multiple of {frame_rate:g} Hz")]


class Camera(ComponentModel):
    """High-speed camera: pose with Gaussian noise, at a frame rate, after a latency.

    Frames are taken at t = k / frame_rate (k = 0, 1, ...) from the pose at that instant,
    with independent Gaussian noise of standard deviation ``sigma`` on each axis. A frame
    taken at t_k is output from the first step end >= t_k + latency, and held until the
    next one arrives. The robot is taken at rest before t = 0, so the output at start is a
    frame of the initial pose, dated one frame period earlier.
    """

    ROLE = "sensor"

    DESCRIPTION = "Camera measuring the platform pose: Gaussian noise, frame rate, latency"
    ACCURACY = "sigma"
    VARIABLES = (
        *_vec("", "input", "m", "true platform position"),
        *_vec("", "output", "m", "measured platform position", suffix="_m"),
        Var("t_frame", "output", "s", "capture time of the frame being output"),
        Var("frame", "output", "1", "number of frames delivered so far", 0, "Integer"),
        Var("sigma", "parameter", "m", "standard deviation of the measurement noise, per axis",
            10e-6, min=0.0),
        Var("latency", "parameter", "s", "time from frame capture to output", 0.0025, min=0.0),
        Var("frame_rate", "parameter", "Hz", "frames per second", 400.0, min=0.0),
        Var("seed", "parameter", "1", "seed of the noise generator", 0, "Integer", min=0,
            max=2 ** 31 - 1),
    )
    _BATCH = 1024

    @classmethod
    def problems(cls, values: dict, step_hz: float,
                 stop_time: float = 0.0) -> list[tuple[str, str]]:
        out = []
        latency = float(values["latency"])
        if stop_time > 0.0 and latency >= stop_time:
            out.append(("latency", f"{latency:g} s is not shorter than the run "
                                   f"({stop_time:g} s): no frame would ever arrive"))
        rate = float(values["frame_rate"])
        if not rate > 0.0:
            return out + [("frame_rate", f"expected a value > 0 Hz instead of "
                                         f"{values['frame_rate']}")]
        if float(values["latency"]) < 0.0:
            out.append(("latency", f"expected a value >= 0 s instead of {values['latency']}"))
        if float(values["sigma"]) < 0.0:
            out.append(("sigma", f"expected a value >= 0 m instead of {values['sigma']}"))
        if step_hz > 0.0:
            out += frame_timing_problems(rate, step_hz)
        return out

    def initialize(self) -> None:
        self._check_parameters()
        self._rng = np.random.Generator(np.random.PCG64(int(self.seed)))
        self._noise = []
        self._period = 1.0 / float(self.frame_rate)
        self._eps = 1e-9 * self._period
        self._pending = []            # frames taken, not yet delivered: (t_capture, x, y, z)
        self._latency = float(self.latency)
        self._next_k = 0
        self._checked_h = None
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
        self._check_step(h)
        self._capture(now)
        self._deliver(now)

    def _deliver(self, now: float) -> None:
        lat = self._latency
        pend = self._pending
        while pend and pend[0][0] + lat <= now + self._eps:
            tc, x, y, z = pend.pop(0)
            self.t_frame, self.x_m, self.y_m, self.z_m = tc, x, y, z
            self.frame += 1


class ImageCamera(ComponentModel):
    """The paper's visual measure at the image level (:mod:`orthoglide.vision`).

    A frame is triggered at t_k = k / frame_rate (the controller's synchronisation
    signal). The shutter is open over [t_k, t_k + exposure]; each blob of the pattern on
    the platform is rendered in its tracking window as a Gaussian spot averaged over
    ``blur_samples`` instants of that interval (the platform's path between the pose
    samples the camera is given is taken as linear), with pixel noise and grey-level
    quantisation. Each blob's centroid is the first-order moment of the grey levels above
    ``threshold`` in a window of ``window_px`` pixels centred on its last centroid; a blob
    with nothing above the threshold there, or outside the region of interest, is lost
    and the frame gives no measure (``lost`` counts them, the output holds). The pose comes
    from POSIT on the centroids, undistorted with the calibrated intrinsics, and is turned
    into the platform position with the calibrated extrinsics; the calibration differs
    from the true optics by errors drawn once from ``seed`` (``calib_*``), which give a
    static bias. The measure is stamped with the mid-exposure instant (``t_frame``) and
    delivered at the first step end >= t_k + latency + a jitter drawn per frame
    (|normal| of standard deviation ``jitter``).

    Geometry (assumptions; the paper gives none): the camera looks along the machine's -Z
    axis at ``target_x/y/z`` (default: the isotropic pose) from ``distance``, image x
    along the machine's x; its region of interest is ``roi_px`` square with the optical
    axis at its centre. The pattern: five blobs at (0, 0, 0), (s, 0, 0), (0, s, 0),
    (-s, -s, 0) and (s, s, s / 2) from the platform point, s = ``pattern_size``.
    """

    ROLE = "sensor"

    DESCRIPTION = ("Image-level camera: blobs rendered with motion blur, noise and "
                   "quantisation, centroids, POSIT, calibration error, latency and jitter")
    VARIABLES = (
        *_vec("", "input", "m", "true platform position"),
        *_vec("", "output", "m", "measured platform position", suffix="_m"),
        Var("t_frame", "output", "s", "mid-exposure instant of the frame being output"),
        Var("frame", "output", "1", "number of frames delivered so far", 0, "Integer"),
        Var("lost", "output", "1", "frames that gave no measure (a blob lost)", 0, "Integer"),
        Var("frame_rate", "parameter", "Hz", "frames per second (the trigger)", 400.0, min=0.0),
        Var("latency", "parameter", "s", "from the trigger to delivery: exposure, "
            "processing and transmission", 0.0025, min=0.0),
        Var("jitter", "parameter", "s", "standard deviation of the delivery time's "
            "variation (half-normal)", 0.0, min=0.0),
        Var("exposure", "parameter", "s", "time the shutter is open", 0.0005, min=0.0),
        Var("blur_samples", "parameter", "1", "instants the blob is rendered at over the "
            "exposure", 8, "Integer", min=1, max=1000),
        Var("focal_px", "parameter", "px", "focal length in pixels", 2000.0, min=0.0),
        Var("k1", "parameter", "1", "radial distortion, r^2 term", 0.0),
        Var("k2", "parameter", "1", "radial distortion, r^4 term", 0.0),
        Var("roi_px", "parameter", "px", "side of the region of interest read", 360, "Integer",
            min=1, max=4096),
        Var("distance", "parameter", "m", "from the camera to the target point", 1.0, min=0.0),
        Var("target_x", "parameter", "m", "point the camera looks at, x", float(_ISO[0])),
        Var("target_y", "parameter", "m", "point the camera looks at, y", float(_ISO[1])),
        Var("target_z", "parameter", "m", "point the camera looks at, z", float(_ISO[2])),
        Var("pattern_size", "parameter", "m", "spacing of the pattern's blobs", 0.02, min=0.0),
        Var("blob_sigma_px", "parameter", "px", "standard deviation of a blob's spot", 1.5,
            min=0.0),
        Var("blob_peak", "parameter", "1", "a blob's height above the background, grey levels",
            200.0, min=0.0),
        Var("background", "parameter", "1", "grey level of the background", 20.0, min=0.0),
        Var("threshold", "parameter", "1", "grey level below which a pixel is not counted",
            40.0, min=0.0),
        Var("pixel_noise", "parameter", "1", "standard deviation of a pixel's noise, grey "
            "levels", 2.0, min=0.0),
        Var("bits", "parameter", "1", "bits per pixel (0: no quantisation)", 8, "Integer",
            min=0, max=16),
        Var("window_px", "parameter", "px", "side of a blob's tracking window", 11, "Integer",
            min=3, max=255),
        Var("calib_rotation", "parameter", "rad", "standard deviation of each angle of the "
            "calibrated camera orientation's error", 0.0, min=0.0),
        Var("calib_translation", "parameter", "m", "standard deviation of each coordinate of "
            "the calibrated camera position's error", 0.0, min=0.0),
        Var("calib_focal", "parameter", "1", "relative standard deviation of the calibrated "
            "focal length's error", 0.0, min=0.0),
        Var("seed", "parameter", "1", "seed of the noise and calibration draws", 0, "Integer",
            min=0, max=2 ** 31 - 1),
    )

    @classmethod
    def problems(cls, values: dict, step_hz: float,
                 stop_time: float = 0.0) -> list[tuple[str, str]]:
        out = []
        rate = float(values["frame_rate"])
        if not rate > 0.0:
            return [("frame_rate", f"expected a value > 0 Hz instead of {values['frame_rate']}")]
        latency, exposure = float(values["latency"]), float(values["exposure"])
        if exposure > latency:
            out.append(("latency", f"{latency:g} s is shorter than the exposure "
                                   f"({exposure:g} s): a frame cannot be out before it is taken"))
        if exposure >= 1.0 / rate:
            out.append(("exposure", f"{exposure:g} s is not shorter than the frame period "
                                    f"({1.0 / rate:g} s)"))
        if stop_time > 0.0 and latency >= stop_time:
            out.append(("latency", f"{latency:g} s is not shorter than the run "
                                   f"({stop_time:g} s): no frame would ever arrive"))
        if float(values["threshold"]) >= float(values["background"]) + float(values["blob_peak"]):
            out.append(("threshold", "at or above the blobs' peak grey level: no blob would "
                                     "ever be seen"))
        for name in ("focal_px", "distance", "pattern_size", "blob_sigma_px"):
            if not float(values[name]) > 0.0:
                out.append((name, f"expected a value > 0 instead of {values[name]}"))
        if step_hz > 0.0:
            out += frame_timing_problems(rate, step_hz)
        return out

    # -- set-up ---------------------------------------------------------------------------
    def initialize(self) -> None:
        from . import vision

        self._check_parameters()
        self._v = vision
        rng = np.random.Generator(np.random.PCG64(int(self.seed)))
        self._rng = rng
        s = float(self.pattern_size)
        self._pattern = np.array([[0, 0, 0], [s, 0, 0], [0, s, 0], [-s, -s, 0],
                                  [s, s, 0.5 * s]], dtype=float)
        self._pinv = np.linalg.pinv(self._pattern[1:] - self._pattern[0])
        target = np.array([float(self.target_x), float(self.target_y), float(self.target_z)])
        eye = target + np.array([0.0, 0.0, float(self.distance)])
        self._R, self._t = vision.look_at(eye, target, np.array([0.0, 1.0, 0.0]))
        c = 0.5 * (int(self.roi_px) - 1)
        f = float(self.focal_px)
        self._K = np.array([[f, 0.0, c], [0.0, f, c], [0.0, 0.0, 1.0]])
        # the calibration the pose is computed with: the truth with errors drawn once
        rot = float(self.calib_rotation) * rng.standard_normal(3)
        self._R_cal = vision.rotation(*rot) @ self._R
        eye_cal = eye + float(self.calib_translation) * rng.standard_normal(3)
        self._t_cal = -self._R_cal @ eye_cal
        self._K_cal = self._K.copy()
        self._K_cal[0, 0] = self._K_cal[1, 1] = f * (1.0 + float(self.calib_focal)
                                                      * rng.standard_normal())
        self._period = 1.0 / float(self.frame_rate)
        self._eps = 1e-9 * self._period
        self._latency = float(self.latency)
        self._exposure = float(self.exposure)
        self._checked_h = None
        pose = np.array([float(self.x), float(self.y), float(self.z)])
        self._history = [(-1.0, pose), (0.0, pose)]     # at rest before t = 0
        self._centres = self._pixels(np.array([pose]))[0]   # the windows start on the blobs
        self._next_k = 0
        self._taken = []        # triggered, not yet rendered: t_k
        self._pending = []      # rendered, not yet delivered: (t_due, t_mid, x, y, z or None)
        self.frame = 0
        self.lost = 0
        self.t_frame = -self._period
        first = self._measure(-self._period)              # a frame of the initial pose
        self.x_m, self.y_m, self.z_m = first if first is not None else pose
        self._advance(0.0)

    def _pixels(self, poses: np.ndarray) -> np.ndarray:
        """True pixel positions (S, N, 2) of the blobs for platform positions (S, 3)."""
        pts = poses[:, None, :] + self._pattern[None, :, :]
        cam = pts @ self._R.T + self._t
        return self._v.project(cam, self._K, float(self.k1), float(self.k2))

    def _pose_at(self, times: np.ndarray) -> np.ndarray:
        """Platform positions at ``times``, linear between the samples the camera has."""
        ts = np.array([t for t, _ in self._history])
        ps = np.array([p for _, p in self._history])
        return np.stack([np.interp(times, ts, ps[:, a]) for a in range(3)], axis=-1)

    def _measure(self, t_k: float):
        """Render, track and solve the frame triggered at t_k: the platform position, or
        None if a blob is lost."""
        v = self._v
        n = int(self.blur_samples)
        te = self._exposure
        times = t_k + te * (np.arange(n) + 0.5) / n if te > 0.0 else np.full(1, t_k)
        paths = self._pixels(self._pose_at(times))                 # (S, N, 2)
        size = int(self.window_px)
        origins = v.windows(self._centres, size)
        image = v.render(paths, origins, size, float(self.blob_sigma_px),
                         float(self.blob_peak), float(self.background))
        image = v.sensor(image, float(self.pixel_noise), int(self.bits), self._rng)
        roi = int(self.roi_px)
        grid = np.arange(size)
        inside = ((origins[:, None, 1, None] + grid[None, :, None] >= 0)
                  & (origins[:, None, 1, None] + grid[None, :, None] < roi)
                  & (origins[:, None, None, 0] + grid[None, None, :] >= 0)
                  & (origins[:, None, None, 0] + grid[None, None, :] < roi))
        image = np.where(inside, image, 0.0)                      # not read: outside the ROI
        found, mass = v.centroids(image, origins, float(self.threshold))
        if np.any(mass <= 0.0):
            return None
        self._centres = found
        xy = v.undistort(found, self._K_cal, float(self.k1), float(self.k2))
        R, T, _ = v.posit(self._pattern, xy, pinv=self._pinv)
        return self._R_cal.T @ (T - self._t_cal)

    # -- stepping -------------------------------------------------------------------------
    def step(self, t: float, h: float) -> None:
        now = t + h
        self._check_step(h)
        self._history.append((now, np.array([float(self.x), float(self.y), float(self.z)])))
        if len(self._history) > 64:
            del self._history[:-32]
        self._advance(now)

    def _advance(self, now: float) -> None:
        eps = self._eps
        while self._next_k * self._period <= now + eps:          # the trigger
            self._taken.append(self._next_k * self._period)
            self._next_k += 1
        # a frame is rendered once its exposure is over (its poses are known)
        while self._taken and self._taken[0] + self._exposure <= now + eps:
            t_k = self._taken.pop(0)
            pose = self._measure(t_k)
            due = t_k + self._latency + abs(float(self.jitter) * self._rng.standard_normal()) \
                if float(self.jitter) > 0.0 else t_k + self._latency
            self._pending.append((due, t_k + 0.5 * self._exposure, pose))
        pend = self._pending
        while pend and pend[0][0] <= now + eps:
            _, t_mid, pose = pend.pop(0)
            if pose is None:
                self.lost += 1
                continue
            self.t_frame = t_mid
            self.x_m, self.y_m, self.z_m = (float(a) for a in pose)
            self.frame += 1


class TrajectorySource(ComponentModel):
    """Reference trajectory: pose, velocity and acceleration of rest-to-rest quintics."""

    ROLE = "trajectory"

    DESCRIPTION = "Reference trajectory: rest-to-rest fifth-order polynomial segments"
    VARIABLES = (
        *_vec("", "output", "m", "reference position", start=tuple(_ISO)),
        *_vec("v", "output", "m/s", "reference velocity"),
        *_vec("a", "output", "m/s2", "reference acceleration"),
        Var("t_end", "output", "s", "time at which the trajectory ends"),
        Var("shape", "parameter", "", f"trajectory shape: {', '.join(traj.SHAPES)}", "square",
            "String"),
        Var("size", "parameter", "m", "size of the shape: side of the square, diameter of the "
            "circle, height of the step or length of the line (along X)", 0.05, min=0.0),
        Var("peak_accel", "parameter", "m/s2", "peak acceleration: of each side of the square; "
            "of the total (tangential + centripetal) acceleration on the circle", 3.0, min=0.0),
        Var("max_speed", "parameter", "m/s", "peak speed limit (0 = none)", 0.0, min=0.0),
        *_vec("", "parameter", "m", "start point of the shape", suffix="0", start=tuple(_ISO)),
        Var("t_start", "parameter", "s", "time at which the motion starts", 0.0, min=0.0),
    )

    @classmethod
    def problems(cls, values: dict, step_hz: float,
                 stop_time: float = 0.0) -> list[tuple[str, str]]:
        out = []
        if str(values["shape"]) not in traj.SHAPES:
            out.append(("shape", f"expected one of {', '.join(traj.SHAPES)} instead of "
                                 f"{values['shape']!r}"))
        for name in ("size", "peak_accel"):
            if not float(values[name]) > 0.0:
                out.append((name, f"expected a value > 0 instead of {values[name]}"))
        if float(values["max_speed"]) < 0.0:
            out.append(("max_speed", "expected a value >= 0 (0 = no limit)"))
        return out

    def initialize(self) -> None:
        self._check_parameters()
        try:
            self._traj = traj.make(str(self.shape), (self.x0, self.y0, self.z0),
                                   float(self.size), float(self.peak_accel),
                                   float(self.t_start), float(self.max_speed))
        except ValueError as exc:
            raise ComponentError(str(exc)) from None
        self.t_end = self._traj.t_end
        self._set(0.0)

    def _set(self, t: float) -> None:
        (self.x, self.y, self.z), (self.vx, self.vy, self.vz), (self.ax, self.ay, self.az) = \
            self._traj.evaluate(t)

    def step(self, t: float, h: float) -> None:
        self._set(t + h)


_REFERENCE_INPUTS = (
    *_vec("", "input", "m", "reference position", suffix="_ref", start=tuple(_ISO)),
    *_vec("v", "input", "m/s", "reference velocity", suffix="_ref"),
    *_vec("a", "input", "m/s2", "reference acceleration", suffix="_ref"),
)
_ENCODER_INPUTS = _joints("q{i}_m", "input", "m", "measured joint position (encoder)")
_CONTROLLER_COMMON = (
    *_joints("f{i}", "output", "N", "actuator force command"),
    *_model_params("controller model"),
    Var("bandwidth_hz", "parameter", "Hz", "PID tuning: triple closed-loop pole at "
        "2*pi*bandwidth_hz (Kd = 3w, Kp = 3w^2, Ki = w^3)", 6.0, min=0.0),
    Var("f_max", "parameter", "N", "actuator force saturation", 600.0, min=0.0),
    Var("velocity_cutoff_hz", "parameter", "Hz", "low-pass cut-off of the velocity "
        "estimate (0 = plain backward difference)", 0.0, min=0.0),
    Var("law", "parameter", "", "control law variant: 'paper' (the paper's scheme: "
        "measurements compared with the current reference, eq. (9) with no friction term, no "
        "computation delay) or 'improved' (adds delay compensation and a friction "
        "feed-forward at the reference velocities)", "paper", "String"),
    Var("delay_compensation", "parameter", "1", "-1: as the law ('paper' 0, 'improved' 1); "
        "1: compare each measurement (and velocity estimate) with the reference of its own "
        "instant; 0: with the current reference", -1, "Integer", min=-1, max=1),
    Var("friction_compensation", "parameter", "1", "-1: as the law ('paper' 0, 'improved' 1); "
        "0: no friction term (eq. 9); 1: the model's joint friction at the reference joint "
        "velocities (feed-forward); 2: at the estimated joint velocities", -1, "Integer", min=-1,
        max=2),
    Var("computation_delay", "parameter", "1", "1: the force computed at a sample is applied "
        "one control period later; 0: at once (the paper's simulation)", 0, "Integer", min=0,
        max=1),
)


class _Controller(ComponentModel):
    """What the four controllers share: gains, saturation, velocity estimation, the law's
    options (:func:`orthoglide.control.control_options`) and the reference history that
    aligns each measurement with the reference of its instant.

    ``law`` = ``paper`` (the default) runs the scheme as the paper describes it: errors
    against the current reference, the rigid-body model of eq. (9) with no friction term,
    velocities by backward differences of the measurements, no computation delay.
    ``improved`` adds delay compensation and a friction feed-forward; each can be set
    alone with its own switch:

    * ``delay_compensation``: the errors are formed against the reference at the instant
      each measurement belongs to (the camera frame's capture time, or now for the
      encoders; for the velocity, the midpoint of the two samples of its backward
      difference), read back from the references received so far
      (:class:`orthoglide.control.ReferenceHistory`).
    * ``friction_compensation``: none; the model's joint friction at the reference joint
      velocities (a noise-free feed-forward: compensating the Coulomb term at a noisy
      velocity estimate that crosses zero flips +/- f_coulomb at random); or at the
      estimated ones.
    * ``computation_delay``: the force computed at a sample is output one sample later.

    Subclasses define the measurement (:meth:`_measure`), the space of the errors
    (:meth:`_references`) and the law (:meth:`_law`).
    """

    ROLE = "controller"

    @classmethod
    def problems(cls, values: dict, step_hz: float,
                 stop_time: float = 0.0) -> list[tuple[str, str]]:
        out = []
        if not float(values["bandwidth_hz"]) > 0.0:
            out.append(("bandwidth_hz", f"expected a value > 0 Hz instead of "
                        f"{values['bandwidth_hz']}"))
        if not float(values["f_max"]) > 0.0:
            out.append(("f_max", f"expected a value > 0 N instead of {values['f_max']}"))
        try:
            control_options(values["law"], values["delay_compensation"],
                            values["friction_compensation"], values["computation_delay"])
        except ValueError as exc:
            name, _, text = str(exc).partition(": ")
            out.append((name, text))
        return out

    def initialize(self) -> None:
        self._check_parameters()
        opts = control_options(self.law, self.delay_compensation, self.friction_compensation,
                               self.computation_delay)
        self._p = self.params().to_array()
        self._g = triple_pole_gains(float(self.bandwidth_hz))
        self._fmax = float(self.f_max)
        self._integral = np.zeros(3)
        self._vel = BackwardDifference(float(self.velocity_cutoff_hz))
        self._compensate = opts.delay_compensation
        self._friction = opts.friction
        self._delayed = opts.computation_delay
        self._history = ReferenceHistory()
        self._setup()
        t_meas, y = self._measure(0.0)
        self._vel.reset(t_meas, y)
        self._control(0.0, 0.0)
        # with a computation delay the force computed now is applied at the next sample;
        # before the start the loop is taken to have computed the same force
        self._held = (self.f1, self.f2, self.f3)

    def step(self, t: float, h: float) -> None:
        self._control(t, h)
        if self._delayed:
            held = self._held
            self._held = (self.f1, self.f2, self.f3)
            self.f1, self.f2, self.f3 = held

    def _setup(self) -> None:
        pass

    def _control(self, t: float, h: float) -> None:
        now = t + h
        t_meas, y = self._measure(now)
        v = self._vel.update(t_meas, y)
        ref, vref, aref = self._references(t)
        if self._compensate:
            hist = self._history
            hist.push(now, (*ref, *vref))
            ref = hist.at(t_meas)[:3]
            vref = hist.at(self._vel.t_estimate)[3:]
        e = (ref[0] - y[0], ref[1] - y[1], ref[2] - y[2])
        ev = (vref[0] - v[0], vref[1] - v[1], vref[2] - v[2])
        self.f1, self.f2, self.f3, st = self._law(e, ev, aref, y, v, h)
        if st == k.UNREACHABLE:
            raise ComponentError(f"{type(self).__name__} at t = {now:.6g} s: the measured state "
                                 f"{[round(c * 1e3, 3) for c in y]} mm is unreachable for its "
                                 "model")

    def _cartesian_refs(self):
        return ((self.x_ref, self.y_ref, self.z_ref), (self.vx_ref, self.vy_ref, self.vz_ref),
                (self.ax_ref, self.ay_ref, self.az_ref))

    def _joint_refs(self, t):
        r = k.joint_reference(self.x_ref, self.y_ref, self.z_ref, self.vx_ref, self.vy_ref,
                              self.vz_ref, self.ax_ref, self.ay_ref, self.az_ref, self._p)
        if r[9] == k.UNREACHABLE:
            raise ComponentError(f"{type(self).__name__} at t = {t:.6g} s: the reference pose "
                                 "is unreachable for its model")
        return r[0:3], r[3:6], r[6:9]

    def _friction_velocities(self, qd_est):
        """Joint velocities the model's friction is evaluated at: the reference ones, the
        estimated ones, or zero (no friction term: friction(0) = 0 exactly)."""
        if self._friction == "none":
            return (0.0, 0.0, 0.0)
        if self._friction == "estimate":
            return qd_est
        r = k.joint_reference(self.x_ref, self.y_ref, self.z_ref, self.vx_ref, self.vy_ref,
                              self.vz_ref, 0.0, 0.0, 0.0, self._p)
        return r[3:6]

    def _cartesian_joint_rates(self, X, V):
        """qdot = D_inv(X) Xdot of the controller's model."""
        r = k.joint_reference(X[0], X[1], X[2], V[0], V[1], V[2], 0.0, 0.0, 0.0, self._p)
        return r[3:6]

    def _encoders(self, now):
        return now, (self.q1_m, self.q2_m, self.q3_m)


class VisionCTC(_Controller):
    """Vision-based computed torque control (the paper's Fig. 5).

    The pose comes from the camera only, with the frame's capture time; the velocity by a
    backward difference of consecutive frames; the Cartesian computed torque law
    (:func:`orthoglide.kernels.ctc_law`) uses the controller's own model parameters.
    """

    DESCRIPTION = "Vision-based Cartesian computed torque controller (pose from the camera)"
    VARIABLES = (
        *_REFERENCE_INPUTS,
        *_vec("", "input", "m", "measured platform position (camera)", suffix="_m",
              start=tuple(_ISO)),
        Var("t_frame", "input", "s", "capture time of the camera frame"),
        *_CONTROLLER_COMMON,
    )

    def _measure(self, now):
        return self.t_frame, (self.x_m, self.y_m, self.z_m)

    def _references(self, t):
        return self._cartesian_refs()

    def _law(self, e, ev, a, X, V, h):
        g = self._g
        fq = self._friction_velocities(
            self._cartesian_joint_rates(X, V) if self._friction == "estimate" else None)
        return k.ctc_law(e[0], e[1], e[2], ev[0], ev[1], ev[2], a[0], a[1], a[2],
                         X[0], X[1], X[2], V[0], V[1], V[2], fq[0], fq[1], fq[2],
                         self._integral, h, g.kp, g.ki, g.kd, self._fmax, self._p)


class CartesianCTC(_Controller):
    """Cartesian computed torque control with the pose from the encoders by forward
    kinematics (the paper's Fig. 4): X_hat = FKM(q_m), Xdot_hat = D(X_hat) qdot_hat, with
    qdot_hat a backward difference of the encoder readings; then the law of
    :class:`VisionCTC`."""

    DESCRIPTION = "Cartesian computed torque controller, pose by forward kinematics of encoders"
    VARIABLES = (*_REFERENCE_INPUTS, *_ENCODER_INPUTS, *_CONTROLLER_COMMON)

    def _measure(self, now):
        return self._encoders(now)

    def _control(self, t: float, h: float) -> None:
        # the velocity is estimated in joint space, then the errors are Cartesian
        now = t + h
        q = (self.q1_m, self.q2_m, self.q3_m)
        qd = self._vel.update(now, q)
        x, y, z, vx, vy, vz, st = k.pose_from_joints(q[0], q[1], q[2], qd[0], qd[1], qd[2],
                                                     self._p)
        if st != k.OK:
            raise ComponentError(f"CartesianCTC at t = {now:.6g} s: forward kinematics of the "
                                 f"joints {[round(c * 1e3, 3) for c in q]} mm: "
                                 f"{k.STATUS_TEXT[st]}")
        ref, vref, aref = self._cartesian_refs()
        if self._compensate:
            hist = self._history
            hist.push(now, (*ref, *vref))
            vref = hist.at(self._vel.t_estimate)[3:]
        e = (ref[0] - x, ref[1] - y, ref[2] - z)
        ev = (vref[0] - vx, vref[1] - vy, vref[2] - vz)
        fq = self._friction_velocities(qd)
        g = self._g
        self.f1, self.f2, self.f3, st = k.ctc_law(
            e[0], e[1], e[2], ev[0], ev[1], ev[2], aref[0], aref[1], aref[2], x, y, z,
            vx, vy, vz, fq[0], fq[1], fq[2], self._integral, h, g.kp, g.ki, g.kd, self._fmax,
            self._p)


class JointCTC(_Controller):
    """Joint-space computed torque control (the paper's Fig. 3).

    Joint references q_ref = IKM(X_ref), their rates and accelerations
    (:func:`orthoglide.kernels.joint_reference`), joint errors from the encoders, and the
    joint control signal turned into actuator forces through the model at the pose
    estimated by forward kinematics (:func:`orthoglide.kernels.joint_ctc_law`).
    """

    DESCRIPTION = "Joint-space computed torque controller (encoders)"
    VARIABLES = (*_REFERENCE_INPUTS, *_ENCODER_INPUTS, *_CONTROLLER_COMMON)

    def _measure(self, now):
        return self._encoders(now)

    def _references(self, t):
        return self._joint_refs(t)

    def _law(self, e, ev, a, q, qd, h):
        x, y, z, vx, vy, vz, st = k.pose_from_joints(q[0], q[1], q[2], qd[0], qd[1], qd[2],
                                                     self._p)
        if st != k.OK:
            return 0.0, 0.0, 0.0, k.UNREACHABLE
        g = self._g
        fq = self._friction_velocities(qd)
        return k.joint_ctc_law(e[0], e[1], e[2], ev[0], ev[1], ev[2], a[0], a[1], a[2],
                               x, y, z, vx, vy, vz, fq[0], fq[1], fq[2], self._integral, h,
                               g.kp, g.ki, g.kd, self._fmax, self._p)


class SingleAxisPID(_Controller):
    """Single-axis control (the paper's Fig. 2): one PID per joint from its encoder.

    Joint references from the inverse kinematics of the trajectory; each axis has the same
    PID as the other schemes, scaled by a constant axis mass m_i (the joint-space mass
    matrix's diagonal at the isotropic pose, from the controller's model) and fed forward
    with the reference joint acceleration. No model of the coupling, gravity or friction.
    """

    DESCRIPTION = "Single-axis PID controller on each joint (encoders)"
    VARIABLES = (*_REFERENCE_INPUTS, *_ENCODER_INPUTS, *_CONTROLLER_COMMON)

    def _setup(self) -> None:
        from .model import joint_mass_matrix

        pa = self.params()
        self._m = np.diag(joint_mass_matrix(pa.isotropic_pose, pa)).tolist()

    def _measure(self, now):
        return self._encoders(now)

    def _references(self, t):
        return self._joint_refs(t)

    def _law(self, e, ev, a, q, qd, h):
        g, m = self._g, self._m
        return k.single_axis_law(e[0], e[1], e[2], ev[0], ev[1], ev[2], a[0], a[1], a[2],
                                 m[0], m[1], m[2], self._integral, h, g.kp, g.ki, g.kd,
                                 self._fmax)


#: every component kind, by the name scenarios and FMUs use
KINDS: dict[str, type[ComponentModel]] = {
    "plant": Plant,
    "encoders": Encoders,
    "encoders_fmi3": Encoders,          # the same encoders, as an FMI 3.0 FMU (pythonfmu3)
    "camera": Camera,
    "camera_image": ImageCamera,
    "trajectory": TrajectorySource,
    "single_axis": SingleAxisPID,
    "joint_ctc": JointCTC,
    "cartesian_ctc": CartesianCTC,
    "vision_ctc": VisionCTC,
}

#: the controller kinds (their ROLE)
CONTROLLERS = tuple(name for name, cls in KINDS.items() if cls.ROLE == "controller")
