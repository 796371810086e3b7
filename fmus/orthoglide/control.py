"""Pieces shared by the controller FMUs and the linear analysis: the tuning, the velocity
estimator and the reference history. The control laws themselves are compiled kernels
(:func:`orthoglide.kernels.ctc_law`, ``joint_ctc_law``, ``single_axis_law``).

PID tuning "at 6 Hz" (the paper's words) is read here as a triple closed-loop pole at
w = 2 pi f on each decoupled axis of a computed-torque loop, whose error obeys
e''' + Kd e'' + Kp e' + Ki e = 0 (per unit mass): (s + w)^3 gives
Kd = 3 w, Kp = 3 w^2, Ki = w^3.

The PID is discrete, as the controller FMUs run it at their sample period h:
the integral is a rectangle sum I_n = I_{n-1} + h e_n (it is not advanced at the first
sample), and it is frozen on a sample where a force saturates (conditional integration).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

#: the two variants of every control law (the controllers' ``law`` parameter)
LAWS = ("paper", "improved")

#: how a controller compensates the actuated joints' friction (``friction_compensation``)
FRICTION_MODES = {0: "none", 1: "reference", 2: "estimate"}


@dataclass(frozen=True)
class ControlOptions:
    """The features of a control law, resolved from the controllers' parameters.

    ``law = paper`` is the schemes of the paper's Figs. 2-5 as it describes them: each
    measurement is compared with the reference of the current instant, the model is the
    rigid-body dynamics of eq. (9) with no friction term, and the output is applied without
    computation delay. ``law = improved`` adds what the paper lacks: delay compensation
    (each measurement compared with the reference of its own instant) and a friction
    feed-forward at the reference joint velocities. Each feature can also be set alone; a
    switch left at -1 follows the law.

    delay_compensation: compare each measurement with the reference of its own instant.
    friction: "none" (eq. 9 as printed), "reference" (compensate the model's joint
      friction at the reference joint velocities: a feed-forward) or "estimate" (at the
      estimated joint velocities).
    computation_delay: the force computed at a sample is applied one control period later
      (the computation takes a period); off in both laws, as in the paper's simulation.
    """

    law: str
    delay_compensation: bool
    friction: str
    computation_delay: bool


def control_options(law: str, delay_compensation: int = -1, friction_compensation: int = -1,
                    computation_delay: int = 0) -> ControlOptions:
    """Resolve the controllers' parameters into :class:`ControlOptions`.

    Raises ValueError with a sentence naming the parameter and what was expected.
    """
    law = str(law)
    if law not in LAWS:
        raise ValueError(f"law: expected one of {', '.join(LAWS)} instead of {law!r}")
    improved = law == "improved"
    dc, fc, cd = int(delay_compensation), int(friction_compensation), int(computation_delay)
    if dc not in (-1, 0, 1):
        raise ValueError(f"delay_compensation: expected -1 (as the law), 0 or 1 instead of {dc}")
    if fc != -1 and fc not in FRICTION_MODES:
        raise ValueError("friction_compensation: expected -1 (as the law), 0 (none), "
                         f"1 (reference velocities) or 2 (estimated velocities) instead of {fc}")
    if cd not in (0, 1):
        raise ValueError(f"computation_delay: expected 0 or 1 instead of {cd}")
    return ControlOptions(
        law=law,
        delay_compensation=improved if dc == -1 else bool(dc),
        friction=FRICTION_MODES[(1 if improved else 0) if fc == -1 else fc],
        computation_delay=bool(cd))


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


class ReferenceHistory:
    """The references a controller has received, read back at a past instant.

    A controller that knows when its measurement was taken compares it with the
    reference of that instant rather than of now: the loop then acts on the true, if
    delayed, error instead of on the distance travelled during the latency.
    Values between samples are interpolated linearly; before the first sample the first
    value holds (the robot rests at the start). ``horizon`` (s) bounds what is kept.
    """

    def __init__(self, horizon: float = 1.0):
        self.horizon = horizon
        self.times: list[float] = []
        self.values: list[tuple] = []

    def push(self, t: float, values: tuple) -> None:
        self.times.append(t)
        self.values.append(values)
        if len(self.times) > 64 and self.times[0] < t - 2.0 * self.horizon:
            cut = bisect.bisect_left(self.times, t - self.horizon)
            del self.times[:cut], self.values[:cut]

    def at(self, t: float) -> tuple:
        times = self.times
        for back in (1, 2):             # the usual cases: the latest or the one before
            if len(times) >= back and abs(times[-back] - t) <= 1e-12:
                return self.values[-back]
        j = bisect.bisect_left(times, t)
        if j < len(times) and times[j] - t <= 1e-12:
            return self.values[j]
        if j == 0:
            return self.values[0]
        if j == len(times):
            return self.values[-1]
        t0, t1 = times[j - 1], times[j]
        w = (t - t0) / (t1 - t0)
        a, b = self.values[j - 1], self.values[j]
        return tuple([x + w * (y - x) for x, y in zip(a, b)])


class BackwardDifference:
    """Velocity estimated from a stream of time-stamped measurements (poses or joints).

    A backward difference between the two most recent distinct samples,
    v = (y_k - y_(k-1)) / (t_k - t_(k-1)), held until the next sample arrives; optionally
    smoothed by a first-order low-pass of cut-off ``cutoff_hz`` (0 = no smoothing).
    It starts at zero velocity (the robot is at rest before t = 0). ``t_estimate`` is the
    instant the estimate belongs to: the midpoint of the two samples it came from.
    """

    def __init__(self, cutoff_hz: float = 0.0):
        self.cutoff_hz = cutoff_hz
        self.t_prev = None
        self.t_estimate = 0.0
        self.x_prev = (0.0, 0.0, 0.0)
        self.v = (0.0, 0.0, 0.0)

    def reset(self, t: float, y) -> None:
        self.t_prev = t
        self.t_estimate = t
        self.x_prev = (y[0], y[1], y[2])
        self.v = (0.0, 0.0, 0.0)

    def update(self, t: float, y) -> tuple[float, float, float]:
        """Feed the current measurement (taken at t); returns the velocity estimate."""
        if self.t_prev is None:
            self.reset(t, y)
            return self.v
        dt = t - self.t_prev
        if dt <= 0.0:
            return self.v
        x0, x1, x2 = self.x_prev
        v = ((y[0] - x0) / dt, (y[1] - x1) / dt, (y[2] - x2) / dt)
        if self.cutoff_hz > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            o = self.v
            v = (o[0] + alpha * (v[0] - o[0]), o[1] + alpha * (v[1] - o[1]),
                 o[2] + alpha * (v[2] - o[2]))
        self.v = v
        self.t_estimate = 0.5 * (self.t_prev + t)
        self.t_prev = t
        self.x_prev = (y[0], y[1], y[2])
        return v
