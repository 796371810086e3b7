"""Control laws shared by the controller FMUs and the linear analysis.

PID tuning "at 6 Hz" (the paper's words) is read here as a triple closed-loop pole at
w = 2 pi f on each decoupled axis of a computed-torque loop, whose error obeys
e''' + Kd e'' + Kp e' + Ki e = 0 (per unit mass): (s + w)^3 gives
Kd = 3 w, Kp = 3 w^2, Ki = w^3.

The PID is discrete, as the controller FMUs run it at their sample period h:
the integral is a rectangle sum I_n = I_{n-1} + h e_n (it is not advanced at the first
sample), and it is frozen on a sample where a force saturates (conditional integration).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import kernels as k


@dataclass(frozen=True)
class PidGains:
    """Per-unit-mass PID gains: Kp (1/s^2), Ki (1/s^3), Kd (1/s)."""

    kp: float
    ki: float
    kd: float


def triple_pole_gains(bandwidth_hz: float) -> PidGains:
    """Gains that put the three closed-loop poles of each axis at -2 pi bandwidth_hz."""
    w = 2.0 * math.pi * bandwidth_hz
    return PidGains(kp=3.0 * w * w, ki=w ** 3, kd=3.0 * w)


class VelocityFromFrames:
    """Velocity estimated from a stream of timestamped pose measurements.

    A backward difference between the two most recent distinct frames,
    v = (X_k - X_(k-1)) / (t_k - t_(k-1)), held until the next frame arrives; optionally
    smoothed by a first-order low-pass of cut-off ``cutoff_hz`` (0 = no smoothing).
    It starts at zero velocity (the robot is at rest before t = 0).
    """

    def __init__(self, cutoff_hz: float = 0.0):
        self.cutoff_hz = cutoff_hz
        self.t_prev = None
        self.x_prev = (0.0, 0.0, 0.0)
        self.v = (0.0, 0.0, 0.0)

    def reset(self, t_frame: float, pose) -> None:
        self.t_prev = t_frame
        self.x_prev = tuple(pose)
        self.v = (0.0, 0.0, 0.0)

    def update(self, t_frame: float, pose) -> tuple[float, float, float]:
        """Feed the current measurement; returns the velocity estimate (m/s)."""
        if self.t_prev is None:
            self.reset(t_frame, pose)
            return self.v
        dt = t_frame - self.t_prev
        if dt <= 0.0:
            return self.v
        raw = tuple((pose[i] - self.x_prev[i]) / dt for i in range(3))
        if self.cutoff_hz > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            raw = tuple(self.v[i] + alpha * (raw[i] - self.v[i]) for i in range(3))
        self.v = raw
        self.t_prev = t_frame
        self.x_prev = tuple(pose)
        return self.v


class CartesianCTC:
    """Cartesian-space computed torque control (the paper's Figs. 4 and 5).

    Gamma = IDM_hat(X_hat, Xdot_hat, w) with the control signal
    w = Xdd_ref + Kd (Xdot_ref - Xdot_hat) + Kp (X_ref - X_hat) + Ki sum(e h),
    IDM_hat being the inverse dynamic model (eq. 9) with the controller's own parameters,
    evaluated at the estimated pose and velocity. Forces are clipped to +/- f_max.
    """

    def __init__(self, params_array, gains: PidGains, f_max: float):
        self.p = params_array
        self.g = gains
        self.f_max = f_max
        self.integral = [0.0, 0.0, 0.0]

    def command(self, ref, vref, aref, pose, vel, h: float) -> tuple[tuple[float, float, float], int]:
        """Forces (N) and a kernel status for one sample; h = 0 leaves the integral as is."""
        g = self.g
        e = [ref[i] - pose[i] for i in range(3)]
        old = list(self.integral)
        if h > 0.0:
            self.integral = [self.integral[i] + h * e[i] for i in range(3)]
        w = [aref[i] + g.kd * (vref[i] - vel[i]) + g.kp * e[i] + g.ki * self.integral[i]
             for i in range(3)]
        f1, f2, f3, st = k.inverse_dynamics(pose[0], pose[1], pose[2], vel[0], vel[1], vel[2],
                                            w[0], w[1], w[2], self.p)
        if st == k.UNREACHABLE:
            return (0.0, 0.0, 0.0), st
        fm = self.f_max
        if abs(f1) > fm or abs(f2) > fm or abs(f3) > fm:
            self.integral = old
            f1 = min(max(f1, -fm), fm)
            f2 = min(max(f2, -fm), fm)
            f3 = min(max(f3, -fm), fm)
        return (f1, f2, f3), st
