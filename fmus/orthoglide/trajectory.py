"""Reference trajectories: rest-to-rest fifth-order polynomial motions.

Every motion follows the normalised profile s(u) = 10 u^3 - 15 u^4 + 6 u^5, u = t / T (zero
speed and acceleration at both ends) along a path of length L.

* Straight segments through way-points (the square): the peak acceleration is
  (10 / sqrt(3)) L / T^2 (at u = 1/2 -/+ sqrt(3)/6) and the peak speed 1.875 L / T, so a
  segment whose peak acceleration must be A lasts T = sqrt(10 L / (sqrt(3) A)).
* A circle of radius R, one turn, the arc length following s(u) (L = 2 pi R): there the
  acceleration has a tangential part L s''(u) / T^2 and a centripetal part (L s'(u) / T)^2 / R.
  **Its "3 m/s^2" bounds the magnitude of the total acceleration**, whose peak is
  (L / T^2) G with G = max_u sqrt(s''(u)^2 + (L / R)^2 s'(u)^4) (G = 22.09 for a full turn,
  where the centripetal part dominates), so T = sqrt(L G / A).
A peak speed, when given, lengthens T to at least 1.875 L / v_max.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: peak of s''(tau) of the quintic profile: 10 / sqrt(3)
PEAK_ACCEL_FACTOR = 10.0 / math.sqrt(3.0)
#: peak of s'(tau): 15 / 8
PEAK_SPEED_FACTOR = 1.875

SHAPES = ("square", "circle", "step", "line")


def segment_duration(length: float, peak_accel: float, max_speed: float = 0.0) -> float:
    """Duration (s) of a rest-to-rest quintic segment of ``length`` (m) whose peak
    acceleration is ``peak_accel`` (m/s^2), lengthened if needed so that its peak speed
    stays below ``max_speed`` (m/s; 0 = no limit)."""
    T = math.sqrt(PEAK_ACCEL_FACTOR * length / peak_accel)
    if max_speed > 0.0:
        T = max(T, PEAK_SPEED_FACTOR * length / max_speed)
    return T


def _profile(u: float) -> tuple[float, float, float]:
    """s(u), s'(u), s''(u) of the normalised quintic."""
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2),
            60.0 * u * (1.0 - 3.0 * u + 2.0 * u2))


def circle_accel_factor(turns: float = 1.0) -> float:
    """G = max_u sqrt(s''^2 + (L/R)^2 s'^4) for an arc of ``turns`` turns (L/R = 2 pi turns)."""
    ratio = 2.0 * math.pi * turns
    u = np.linspace(0.0, 1.0, 20001)
    u2 = u * u
    sd = 30.0 * u2 * (1.0 - 2.0 * u + u2)
    sdd = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)
    return float(np.sqrt(sdd ** 2 + ratio ** 2 * sd ** 4).max())


def circle_duration(radius: float, peak_accel: float, max_speed: float = 0.0) -> float:
    """Duration (s) of one turn of radius ``radius`` (m) at peak total acceleration
    ``peak_accel`` (m/s^2), and peak speed at most ``max_speed`` (m/s; 0 = no limit)."""
    L = 2.0 * math.pi * radius
    T = math.sqrt(L * circle_accel_factor() / peak_accel)
    if max_speed > 0.0:
        T = max(T, PEAK_SPEED_FACTOR * L / max_speed)
    return T


@dataclass(frozen=True)
class Trajectory:
    """Way-points (rows, m) joined by quintic segments, starting at ``t_start`` (s)."""

    waypoints: np.ndarray
    durations: np.ndarray
    t_start: float = 0.0

    @property
    def t_end(self) -> float:
        """Time (s) at which the last segment ends."""
        return self.t_start + float(self.durations.sum())

    def evaluate(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float],
                                          tuple[float, float, float]]:
        """Pose (m), velocity (m/s) and acceleration (m/s^2) at time t (s)."""
        w = self.waypoints
        tau_t = t - self.t_start
        if tau_t <= 0.0:
            p = w[0]
            return (p[0], p[1], p[2]), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        for j, T in enumerate(self._durations):
            if tau_t < T:
                s, sd, sdd = _profile(tau_t / T)
                sd /= T
                sdd /= T * T
                a, b = self._points[j], self._points[j + 1]
                dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
                return ((a[0] + s * dx, a[1] + s * dy, a[2] + s * dz),
                        (sd * dx, sd * dy, sd * dz), (sdd * dx, sdd * dy, sdd * dz))
            tau_t -= T
        p = self._points[-1]
        return (p[0], p[1], p[2]), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

    def __post_init__(self):
        # plain Python copies for the per-step evaluation (no numpy scalar overhead)
        object.__setattr__(self, "_points", [tuple(float(v) for v in r) for r in self.waypoints])
        object.__setattr__(self, "_durations", [float(T) for T in self.durations])


class Circle:
    """One counter-clockwise turn of a circle in the XY plane, starting and ending at rest
    at ``start``, centred at start + (radius, 0, 0); arc length s(u) L over ``duration``."""

    def __init__(self, start, radius: float, duration: float, t_start: float = 0.0):
        self.start = tuple(float(v) for v in start)
        self.radius = float(radius)
        self.duration = float(duration)
        self.t_start = float(t_start)
        self._c = (self.start[0] + self.radius, self.start[1], self.start[2])
        self._L = 2.0 * math.pi * self.radius

    @property
    def t_end(self) -> float:
        return self.t_start + self.duration

    def evaluate(self, t: float):
        """Pose (m), velocity (m/s) and acceleration (m/s^2) at time t (s)."""
        T = self.duration
        u = min(max((t - self.t_start) / T, 0.0), 1.0)
        s, sd, sdd = _profile(u)
        R, L = self.radius, self._L
        s *= L
        sd *= L / T
        sdd *= L / (T * T)
        th = math.pi + s / R
        c, si = math.cos(th), math.sin(th)
        cx, cy, cz = self._c
        cen = sd * sd / R
        return ((cx + R * c, cy + R * si, cz), (-sd * si, sd * c, 0.0),
                (-sdd * si - cen * c, sdd * c - cen * si, 0.0))


class Step:
    """A step of the reference: ``start`` until ``t_start``, then start + (size, 0, 0), with
    zero velocity and acceleration (to measure a loop's step response)."""

    def __init__(self, start, size: float, t_start: float = 0.0):
        self.start = tuple(float(v) for v in start)
        self.size = float(size)
        self.t_start = float(t_start)

    @property
    def t_end(self) -> float:
        return self.t_start

    def evaluate(self, t: float):
        x, y, z = self.start
        if t >= self.t_start:
            x += self.size
        return (x, y, z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)


def through(waypoints, peak_accel: float, t_start: float = 0.0,
            max_speed: float = 0.0) -> Trajectory:
    """Quintic segments through ``waypoints``, each at peak acceleration ``peak_accel``."""
    w = np.asarray(waypoints, dtype=float)
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.any(lengths <= 0.0):
        raise ValueError("trajectory: two consecutive way-points are equal")
    return Trajectory(w, np.array([segment_duration(L, peak_accel, max_speed) for L in lengths]),
                      t_start)


def square(start, side: float, peak_accel: float, t_start: float = 0.0,
           max_speed: float = 0.0) -> Trajectory:
    """The paper's square in the XY plane: corners start, +X, +X+Y, +Y, back to start."""
    s = np.asarray(start, dtype=float)
    corners = [s, s + (side, 0, 0), s + (side, side, 0), s + (0, side, 0), s]
    return through(corners, peak_accel, t_start, max_speed)


def circle(start, diameter: float, peak_accel: float, t_start: float = 0.0,
           max_speed: float = 0.0) -> Circle:
    """One turn of the circle of ``diameter`` (m) through ``start`` (see :class:`Circle`)."""
    R = 0.5 * diameter
    return Circle(start, R, circle_duration(R, peak_accel, max_speed), t_start)


def make(shape: str, start, size: float, peak_accel: float, t_start: float = 0.0,
         max_speed: float = 0.0):
    """A named trajectory (one of :data:`SHAPES`); ``size`` is the square's side, the
    circle's diameter, or the step's height or the line's length (one rest-to-rest quintic,
    the paper's camera bench) along X, m."""
    if shape == "square":
        return square(start, size, peak_accel, t_start, max_speed)
    if shape == "circle":
        return circle(start, size, peak_accel, t_start, max_speed)
    if shape == "step":
        return Step(start, size, t_start)
    if shape == "line":
        s = np.asarray(start, dtype=float)
        return through([s, s + (size, 0.0, 0.0)], peak_accel, t_start, max_speed)
    raise ValueError(f"trajectory shape: expected one of {', '.join(SHAPES)} instead of {shape!r}")
