"""Linear analysis of a scenario's control loop with python-control.

The loop of each axis, linearised at the isotropic pose (where the Orthoglide's joint and
Cartesian axes coincide and its mass matrix is diagonal), is built from the same gains and
model code the controller FMU uses:

* plant, from the control signal w (m/s^2) to the position x (m):
  P(s) = k / (s^2 + c s). Under computed torque k = M_hat / M (the identification mismatch as
  a gain error) and c is the viscous friction the loop leaves uncompensated: all of it,
  f_v / M, when the controller compensates friction at the reference velocities (a
  feed-forward, outside the loop), (f_v - f_v_hat) / M when it does so at the estimated
  ones. For single-axis PID the plant is the joint's, 1 / (m_q s^2 + f_v s), times the
  controller's constant axis mass m_q_hat. Coulomb friction is left out (it is not linear).
* sampling: the plant is driven through a zero-order hold at the loop period T, the
  controller's period, or the camera's frame period when the camera is slower (its frames
  are then held over several controller samples, and the loop is analysed at the frame
  rate; this is the one approximation: the integral still grows between frames in the
  co-simulation);
* measurement: the pose sampled delta = latency seconds before each sample, exactly, with
  the modified z-transform of the held plant (whole frames at the frame rate, a fraction of
  a controller period for a faster camera);
* the PID as the FMU implements it: w = Kp e + Ki I - Kd v_hat with I_n = I_(n-1) + T e_n and
  v_hat the backward difference of the last two measurements, Delta = 1 / frame_rate apart
  (optionally low-passed); with delay compensation the reference is compared at the
  measurement's own instant, which delays it by the latency.

From it: the margins (gain, phase, delay), the crossover frequency, the closed-loop
bandwidth (|T(e^{jwT})| on a dense grid: python-control's ``bandwidth`` evaluates discrete
systems at z = jw), the closed-loop poles, the step response's rise time, overshoot and
settling time, and the largest latency (in whole frames) that keeps the loop stable.
The margins come from the open loop's frequency response on a dense grid (see
:func:`analyse`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.linalg import expm

from orthoglide.components import CONTROLLERS
from orthoglide.control import control_options, triple_pole_gains
from orthoglide.model import joint_mass_matrix, mass_matrix
from orthoglide.params import FIELDS, Params

from master.cosim.errors import ScenarioError
from master.cosim.scenario import Scenario

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Loop:
    """Everything the linear model of one axis needs."""

    controller: str
    axis: str
    k: float               # plant gain (model / true mass)
    c: float               # uncompensated viscous friction / mass, 1/s
    kp: float
    ki: float
    kd: float
    T: float               # loop period, s
    delay: float           # measurement delay (latency), s
    spacing: float         # interval of the velocity's backward difference, s
    cutoff_hz: float       # velocity low-pass (0 = none)
    compensated: bool      # reference compared at the measurement's instant
    frame_rate: float | None
    controller_rate: float

    def with_(self, **changes) -> "Loop":
        return replace(self, **changes)


def model_params(comp) -> Params:
    """A plant's or a controller's model parameters, as the scenario sets them."""
    return Params(**{f: float(comp.value(f)) for f in FIELDS})


def mean_frame_age(f_ctrl: float, f_cam: float, periods: int = 1000) -> float:
    """Mean age (s) of the newest frame at the controller's samples (no latency)."""
    t = np.arange(periods) / f_ctrl
    return float(np.mean(t - np.floor(t * f_cam + 1e-9) / f_cam))


def loops(sc: Scenario, where: str) -> list[Loop]:
    """The linear loop of each axis of a scenario, or ScenarioError if it has none."""
    if sc.controller is None:
        raise ScenarioError(f"{where}: controller: the scenario has no controller to analyse")
    ctrl = sc.component(sc.controller)
    if ctrl.kind not in CONTROLLERS:
        raise ScenarioError(f"{where}: components.{ctrl.name}: {ctrl.label} has no linear model "
                            f"(expected one of {', '.join(CONTROLLERS)})")
    feeds = {c.src for c in sc.connections if c.dst == ctrl.name}
    plants = [c for c in sc.components if c.kind == "plant"]
    if not plants:
        raise ScenarioError(f"{where}: components: no plant to linearise")
    true, model = model_params(plants[0]), model_params(ctrl)
    iso = true.isotropic_pose
    g = triple_pole_gains(float(ctrl.value("bandwidth_hz")))
    f_ctrl = 1.0 / (sc.step * ctrl.every)
    cam = next((c for c in sc.components if c.name in feeds
                and c.kind in ("camera", "camera_image")), None)
    if ctrl.kind == "vision_ctc":
        if cam is None:
            raise ScenarioError(f"{where}: connections: the vision controller is not fed by a "
                                "camera")
        fr = float(cam.value("frame_rate"))
        f_cam_step = 1.0 / (sc.step * cam.every)
        latency = float(cam.value("latency"))
        if latency < 0.0 or latency > 0.5:
            raise ScenarioError(f"{where}: components.{cam.name}.parameters.latency: "
                                f"{latency:g} s is out of range (0 to 0.5 s)")
        if not 10.0 <= fr <= 10_000.0:
            raise ScenarioError(f"{where}: components.{cam.name}.parameters.frame_rate: "
                                f"{fr:g} Hz is out of range (10 Hz to 10 kHz)")
        if abs(fr - f_cam_step) > 1e-9 * fr:
            raise ScenarioError(f"{where}: components.{cam.name}: frame_rate {fr:g} Hz differs "
                                f"from its step rate {f_cam_step:g} Hz; the linear model needs "
                                "one frame per camera step")
        ratio = f_ctrl / fr
        if ratio >= 1.0 and abs(ratio - round(ratio)) > 1e-9:
            raise ScenarioError(f"{where}: components.{cam.name}: a {fr:g} Hz camera does not "
                                f"divide the controller's {f_ctrl:g} Hz")
        T = max(1.0 / f_ctrl, 1.0 / fr)
        frames = latency * fr
        if cam.kind == "camera_image":
            # delivered at the first camera step at or after trigger + latency, and the
            # measure is the pose at mid-exposure (for a motion linear over the exposure):
            # its age at the controller's sample, a fraction of a frame in general
            age = math.ceil(frames - 1e-9) / fr - 0.5 * float(cam.value("exposure"))
            delay, spacing, frame_rate = age, 1.0 / fr, fr
        elif abs(frames - round(frames)) > 1e-6:
            raise ScenarioError(f"{where}: components.{cam.name}.parameters.latency: "
                                f"{latency:g} s is not a whole number of frames at {fr:g} Hz")
        else:
            delay, spacing, frame_rate = round(frames) / fr, 1.0 / fr, fr
        if ratio < 1.0:
            # a faster camera: the newest frame at a controller sample is up to a frame old;
            # exact when the rates are multiples (age 0), else its mean age is added (the
            # one approximation for such rates: the age then varies from sample to sample)
            delay += mean_frame_age(f_ctrl, fr)
    else:
        T, delay, spacing, frame_rate = 1.0 / f_ctrl, 0.0, 1.0 / f_ctrl, None
    M, Mh = mass_matrix(iso, true), mass_matrix(iso, model)
    Mq, Mqh = joint_mass_matrix(iso, true), joint_mass_matrix(iso, model)
    # the scenario check has refused values the options cannot take
    opts = control_options(ctrl.value("law"), ctrl.value("delay_compensation"),
                           ctrl.value("friction_compensation"), ctrl.value("computation_delay"))
    if opts.computation_delay:
        raise ScenarioError(f"{where}: components.{ctrl.name}.parameters.computation_delay: "
                            "the linear model has no computation delay; set it to 0")
    # friction compensated at the estimated velocities cancels the model's viscous term in
    # the feedback; at the reference velocities (a feed-forward) or not at all, it does not
    cancelled = model.f_viscous if opts.friction == "estimate" else 0.0
    out = []
    for i, axis in enumerate(AXES):
        if ctrl.kind == "single_axis":
            j = {0: 1, 1: 2, 2: 0}[i]          # X is leg 2, Y leg 3, Z leg 1
            k = Mqh[j, j] / Mq[j, j]
            c = true.f_viscous / Mq[j, j]
        else:
            k = Mh[i, i] / M[i, i]
            c = (true.f_viscous - cancelled) / M[i, i]
        out.append(Loop(ctrl.kind, axis, k, c, g.kp, g.ki, g.kd, T, delay, spacing,
                        float(ctrl.value("velocity_cutoff_hz")),
                        opts.delay_compensation, frame_rate, f_ctrl))
    return out


# -- the loop as one discrete state-space model ---------------------------------------------
class _Realisation:
    """The sampled loop of one axis, as exact discrete state-space matrices.

    The state holds the plant state s[n] and its K previous values, the K previous inputs,
    the integral and the velocity filter. Any pose x(t_n - d) with d <= K T is then an exact
    linear function of the state: with d = m T + r (0 <= r < T), x = C s[n-m] if r = 0, else
    C Phi(T - r) s[n-m-1] + C Gamma(T - r) u[n-m-1] (the modified z-transform of the held
    plant).
    """

    def __init__(self, loop: Loop):
        self.loop = loop
        T = loop.T
        self.A = np.array([[0.0, 1.0], [0.0, -loop.c]])
        self.B = np.array([[0.0], [loop.k]])
        self.Phi, self.Gam = self._phi_gamma(T)
        self.K = int(math.ceil((loop.delay + loop.spacing) / T - 1e-9)) + 1
        K = self.K
        self.n_hist = 2 * (K + 1) + K          # s_0..s_K, u_1..u_K
        self.filt = loop.cutoff_hz > 0.0
        self.alpha = (1.0 - math.exp(-2.0 * math.pi * loop.cutoff_hz * loop.spacing)
                      if self.filt else 1.0)

    def _phi_gamma(self, s):
        big = np.zeros((3, 3))
        big[:2, :2], big[:2, 2:] = self.A * s, self.B * s
        e = expm(big)
        return e[:2, :2], e[:2, 2:]

    def _s(self, j):
        return 2 * j                           # index of s[n-j] in the state

    def _u(self, j):
        return 2 * (self.K + 1) + (j - 1)      # index of u[n-j], j >= 1

    def sample(self, d: float) -> np.ndarray:
        """Row vector giving x(t_n - d) from the history part of the state."""
        T = self.loop.T
        row = np.zeros(self.n_hist)
        m = math.floor(d / T + 1e-9)
        r = d - m * T
        C = np.array([1.0, 0.0])
        if r <= 1e-12 * T:
            row[self._s(m):self._s(m) + 2] = C
        else:
            Ps, Gs = self._phi_gamma(T - r)
            row[self._s(m + 1):self._s(m + 1) + 2] = C @ Ps
            row[self._u(m + 1)] = (C @ Gs).item()
        return row

    def history_dynamics(self):
        """(A_h, B_h): the history part's update under the input u[n]."""
        K, n = self.K, self.n_hist
        A = np.zeros((n, n))
        B = np.zeros((n, 1))
        A[0:2, 0:2] = self.Phi
        B[0:2, 0] = self.Gam[:, 0]
        for j in range(1, K + 1):
            A[self._s(j):self._s(j) + 2, self._s(j - 1):self._s(j - 1) + 2] = np.eye(2)
        B[self._u(1), 0] = 1.0
        for j in range(2, K + 1):
            A[self._u(j), self._u(j - 1)] = 1.0
        return A, B

    def rows(self):
        lp = self.loop
        y = self.sample(lp.delay)
        v = (y - self.sample(lp.delay + lp.spacing)) / lp.spacing
        return y, v


def _loop_matrices(loop: Loop):
    """The open loop's (A, B, C) and how a measurement noise w[n] enters it: (Bw, Dw, Dp),
    with w added to every measurement sample, so that the states get Bw w[n] and the
    feedback output Dw w[n] + Dp w[n-1] (w[n-1] through the velocity's backward
    difference, which needs the previous sample's noise: a camera at the loop's rate)."""
    R = _Realisation(loop)
    Ah, Bh = R.history_dynamics()
    y, v = R.rows()
    n = R.n_hist
    extra = 2 if R.filt else 1                 # integral of y, velocity filter
    N = n + extra
    A = np.zeros((N, N))
    B = np.zeros((N, 1))
    A[:n, :n], B[:n] = Ah, Bh
    Bw = np.zeros((N, 1))
    # the extra states hold last sample's values: J[n] = sum_(j<n) T y_j and vf[n] = vf_(n-1);
    # this sample's y_n and v_n come from the history part of the state
    A[n, n] = 1.0
    A[n, :n] += loop.T * y
    Bw[n, 0] = loop.T
    C = np.zeros((1, N))
    C[0, :n] = loop.kp * y + loop.ki * loop.T * y       # Kp y_n + Ki (J + T y_n) ...
    C[0, n] = loop.ki
    Dw = loop.kp + loop.ki * loop.T
    dv = 1.0 / loop.spacing                  # v_hat's noise: (w[n] - w[n-1]) / spacing
    if R.filt:
        a = R.alpha
        A[n + 1, n + 1] = 1.0 - a
        A[n + 1, :n] += a * v
        Bw[n + 1, 0] = a * dv
        C[0, :n] += loop.kd * a * v                     # ... + Kd ((1 - a) vf + a v_n)
        C[0, n + 1] = loop.kd * (1.0 - a)
        Dw += loop.kd * a * dv
        Dp = -loop.kd * a * dv
        Bp = np.zeros((N, 1))
        Bp[n + 1, 0] = -a * dv
    else:
        C[0, :n] += loop.kd * v                         # ... + Kd v_n
        Dw += loop.kd * dv
        Dp = -loop.kd * dv
        Bp = np.zeros((N, 1))
    return A, B, C, Bw, Dw, Dp, Bp


def open_loop(loop: Loop):
    """L(z) as a state-space system, broken at the plant input: input u, output the
    feedback part of the control signal (Kp y + Ki I + Kd v_hat for a zero reference), so
    that the closed loop is 1 / (1 + L)."""
    import control as ct

    A, B, C, *_ = _loop_matrices(loop)
    return ct.ss(A, B, C, np.zeros((1, 1)), loop.T)


def _noise_gain_or_none(loop: Loop) -> float | None:
    try:
        return noise_gain(loop)
    except ValueError:
        return None


def rest_scenario(raw: dict, duration: float) -> dict:
    """The scenario's loop holding its start pose for 0.5 s + ``duration``: the trajectory
    not started, Coulomb friction off, no metrics."""
    import copy

    r = copy.deepcopy(raw)
    r["stop_time"] = 0.5 + duration
    r["metrics"] = None
    r["name"] = f"{r.get('name', 'scenario')}_at_rest"
    for c in r["components"].values():
        params = c.setdefault("parameters", {})
        if c.get("fmu") == "trajectory":
            params["t_start"] = 10.0 * r["stop_time"]
        elif c.get("fmu") == "plant":
            params["f_coulomb"] = 0.0
    return r


def measurement_noise(raw: dict, path, mode: str = "in-process", fmu_dir=None,
                      duration: float = 1.5) -> dict:
    """The standard deviation (m) of the measurement error along each axis, measured on
    the loop at rest (:func:`rest_scenario`) over ``duration`` after 0.5 s: what
    :func:`noise_gain` multiplies."""
    from pathlib import Path

    from master.cosim import scenario
    from master.cosim.pipeline import simulate

    r = rest_scenario(raw, duration)
    cam = next((n for n, c in r["components"].items()
                if c.get("fmu") in ("camera", "camera_image")), None)
    if cam is None:
        raise ValueError("measurement_noise: the scenario has no camera")
    sc = scenario.from_dict(r, Path(path))
    plant = next(c.name for c in sc.components if c.kind == "plant")
    res = simulate(sc, mode, fmu_dir)
    keep = res.time > 0.5
    return {a: float(np.std(res.column(f"{cam}.{a}_m")[keep] - res.column(f"{plant}.{a}")[keep]))
            for a in "xyz"}


def noise_gain(loop: Loop) -> float:
    """The standard deviation of the true position per unit standard deviation of a white
    measurement noise on every sample (m per m): the H2 norm of the closed loop from the
    noise to x(t_n). Needs one fresh frame per loop sample (a camera at the loop's rate)."""
    import scipy.linalg

    if abs(loop.spacing - loop.T) > 1e-12 * loop.T:
        raise ValueError("noise_gain: the camera and the controller must share one rate")
    A, B, C, Bw, Dw, Dp, Bp = _loop_matrices(loop)
    N = A.shape[0]
    # state (s, w[n-1]); u = -(C s + Dw w[n] + Dp w[n-1])
    Acl = np.zeros((N + 1, N + 1))
    Acl[:N, :N] = A - B @ C
    Acl[:N, N] = (Bp - B * Dp)[:, 0]
    Bcl = np.zeros((N + 1, 1))
    Bcl[:N, 0] = (Bw - B * Dw)[:, 0]
    Bcl[N, 0] = 1.0
    if np.max(np.abs(np.linalg.eigvals(Acl))) >= 1.0:
        return float("inf")
    P = scipy.linalg.solve_discrete_lyapunov(Acl, Bcl @ Bcl.T)
    return float(math.sqrt(max(P[0, 0], 0.0)))            # x(t_n) = s[0]


def closed_loop(loop: Loop):
    """From the reference (a step along the axis) to the true position x(t_n), with the
    reference delayed by the latency when the controller compensates delays."""
    import control as ct

    L = open_loop(loop)
    A, B, C = np.asarray(L.A), np.asarray(L.B), np.asarray(L.C)
    N = A.shape[0]
    # u = (Kp + Ki T) r_d + Ki I_r - L_out, I_r the reference's integral (a state)
    Acl = np.zeros((N + 1, N + 1))
    Bcl = np.zeros((N + 1, 1))
    Acl[:N, :N] = A - B @ C
    Acl[:N, N] = loop.ki * B[:, 0]
    Acl[N, N] = 1.0
    Bcl[:N, 0] = (loop.kp + loop.ki * loop.T) * B[:, 0]
    Bcl[N, 0] = loop.T
    Ccl = np.zeros((1, N + 1))
    Ccl[0, 0] = 1.0                            # x(t_n) = C s[n], C = (1, 0)
    sys = ct.ss(Acl, Bcl, Ccl, np.zeros((1, 1)), loop.T)
    shift = round(loop.delay / loop.T) if loop.compensated else 0
    return sys, shift


def feedback_poles(loop: Loop) -> np.ndarray:
    """Poles of the feedback loop (the reference's own integrator left out)."""
    L = open_loop(loop)
    A, B, C = np.asarray(L.A), np.asarray(L.B), np.asarray(L.C)
    return np.linalg.eigvals(A - B @ C)


def is_stable(loop: Loop) -> bool:
    return bool(np.all(np.abs(feedback_poles(loop)) < 1.0 - 1e-9))


def step_metrics(t, y, final: float) -> dict:
    """Rise time (10-90 %, interpolated), overshoot (%) and 2 % settling time of a step."""
    t, y = np.asarray(t, float), np.asarray(y, float) / final

    def crossing(level):
        i = np.flatnonzero(y >= level)
        if not len(i):
            return float("nan")
        j = i[0]
        if j == 0:
            return float(t[0])
        return float(t[j - 1] + (level - y[j - 1]) / (y[j] - y[j - 1]) * (t[j] - t[j - 1]))

    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    settle = float(t[outside[-1] + 1]) if len(outside) and outside[-1] + 1 < len(t) else \
        (float("nan") if len(outside) else float(t[0]))
    return {"rise_time_s": crossing(0.9) - crossing(0.1),
            "overshoot_percent": float(max(0.0, (y.max() - 1.0) * 100.0)),
            "settling_time_s": settle - float(t[0]) if math.isfinite(settle) else settle,
            "peak_time_s": float(t[int(np.argmax(y))])}


def step_response(loop: Loop, t_end: float = 1.0):
    """(t, x) of the linear closed loop for a unit reference step at t = 0."""
    import control as ct

    sys, shift = closed_loop(loop)
    t = np.arange(0.0, t_end + loop.T / 2, loop.T)
    r = (np.arange(len(t)) >= shift).astype(float)
    resp = ct.forced_response(sys, t, r)
    return t, np.asarray(resp.outputs).ravel()


@dataclass(frozen=True)
class StepResponse:
    """A unit step's response: time after the step (s) and the output over the step size."""

    t: np.ndarray
    y: np.ndarray


def analyse(loop: Loop, t_end: float = 1.0) -> dict:
    """Margins, crossover, bandwidth, poles, step response and latency limit of one loop."""
    import control as ct

    L = open_loop(loop)
    # on a dense frequency grid: for these discrete loops the polynomial method of
    # stability_margins ('best' picks it) reported a spurious crossover at 1.5 Hz with a
    # phase margin of -15 deg, where the frequency response shows one at 19 Hz and +38 deg
    grid = np.logspace(-1, math.log10(0.999 * math.pi / loop.T), 6000)
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(ct.frd(L, grid), method="frd")
    sys, shift = closed_loop(loop)
    w = np.linspace(1e-2, math.pi / loop.T, 20000)
    resp = ct.frequency_response(sys, w)
    mag = np.abs(np.asarray(resp.complex).ravel())
    # the reference's delay only shifts the phase; the magnitude is |T(e^jwT)|
    dc = mag[0]
    below = np.flatnonzero(mag < dc / math.sqrt(2.0))
    bw = float(w[below[0]] / (2 * math.pi)) if len(below) else float("nan")
    t, y = step_response(loop, t_end)
    poles = feedback_poles(loop)
    stable = bool(np.all(np.abs(poles) < 1.0 - 1e-9))
    frame = 1.0 / loop.frame_rate if loop.frame_rate else loop.T
    max_latency = None
    for n in range(0, 200):
        if not is_stable(loop.with_(delay=n * frame)):
            max_latency = (n - 1) * frame if n else None
            break
    pm_ok = pm is not None and math.isfinite(pm)
    keep = poles[np.abs(poles) > 1e-9]           # the history's zero modes left out
    return {
        "axis": loop.axis,
        "stable": stable,
        "gain_margin_db": float(20 * math.log10(gm)) if math.isfinite(gm) and gm > 0 else None,
        "phase_margin_deg": float(pm) if pm_ok else None,
        "delay_margin_s": float(math.radians(pm) / wgc) if pm_ok and wgc > 0 else None,
        "crossover_hz": float(wgc / (2 * math.pi)) if math.isfinite(wgc) else None,
        "phase_crossover_hz": float(wpc / (2 * math.pi)) if math.isfinite(wpc) else None,
        "bandwidth_hz": bw,
        "closed_loop_poles": [[float(p.real), float(p.imag)] for p in keep],
        "max_stable_latency_s": max_latency,
        "noise_gain": _noise_gain_or_none(loop) if stable else None,
        "step": step_metrics(t, y, 1.0),
        "plant": {"k": float(loop.k), "c_per_s": float(loop.c)},
        "loop": {k: (float(v) if isinstance(v, (np.floating,)) else v)
                 for k, v in asdict(loop).items()},
        "response": StepResponse(t, y),
    }


#: the co-simulated step: height (m) and when it starts (s), after a rest
STEP_SIZE = 1e-3
STEP_AT = 0.1


def step_scenario(raw: dict, duration: float = 0.6) -> dict:
    """The scenario's loop on a small step along X from rest at the isotropic pose, with
    Coulomb friction and sensor noise off (what the linear model describes)."""
    import copy

    r = copy.deepcopy(raw)
    comps = r["components"]
    kinds = {name: c.get("fmu") for name, c in comps.items()}
    for name, kind in kinds.items():
        params = comps[name].setdefault("parameters", {})
        if kind == "trajectory":
            params.update(shape="step", size=STEP_SIZE, t_start=STEP_AT)
        elif kind == "plant":
            params["f_coulomb"] = 0.0
        elif kind == "camera":
            params["sigma"] = 0.0
        elif kind == "camera_image":
            params.update(pixel_noise=0.0, calib_rotation=0.0, calib_translation=0.0,
                          calib_focal=0.0, jitter=0.0)
    r["stop_time"] = STEP_AT + duration
    r["name"] = f"{r.get('name', 'scenario')}_step"
    r.pop("record", None)
    return r


def cosim_step(raw: dict, path, mode: str = "fmu", fmu_dir=None, report=None) -> dict:
    """Rise time and overshoot of the co-simulated step (see :func:`step_scenario`)."""
    from pathlib import Path

    from master.cosim import scenario
    from master.cosim.pipeline import simulate

    sc = scenario.from_dict(step_scenario(raw), Path(path))
    plant = next(c.name for c in sc.components if c.kind == "plant")
    res = simulate(sc, mode, fmu_dir, report=report)
    if not res.completed:
        from master.cosim.errors import RunError
        raise RunError(plant, res.reason or "the step run failed", res.steps * sc.step)
    t = res.data[:, 0]
    x = res.column(f"{plant}.x")
    keep = t >= STEP_AT - 1e-12
    x0 = x[np.flatnonzero(keep)[0]]
    m = step_metrics(t[keep] - STEP_AT, x[keep] - x0, STEP_SIZE)
    m["step_size_m"] = STEP_SIZE
    m["response"] = StepResponse(t[keep] - STEP_AT, (x[keep] - x0) / STEP_SIZE)
    return m
