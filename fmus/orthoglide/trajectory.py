"""Reference trajectories: rest-to-rest fifth-order polynomial segments through way-points.

Each segment goes from one way-point to the next along a straight line with the
normalised profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero speed and acceleration at
both ends). For a segment of length L and duration T the peak acceleration is
(10 / sqrt(3)) L / T^2 (at tau = 1/2 -/+ sqrt(3)/6) and the peak speed 1.875 L / T, so a
segment whose peak acceleration must be A lasts T = sqrt(10 L / (sqrt(3) A)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: peak of s''(tau) of the quintic profile: 10 / sqrt(3)
PEAK_ACCEL_FACTOR = 10.0 / math.sqrt(3.0)
#: peak of s'(tau): 15 / 8
PEAK_SPEED_FACTOR = 1.875

SHAPES = ("square",)


def segment_duration(length: float, peak_accel: float) -> float:
    """Duration (s) of a rest-to-rest quintic segment of ``length`` (m) at ``peak_accel``."""
    return math.sqrt(PEAK_ACCEL_FACTOR * length / peak_accel)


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
                u = tau_t / T
                u2 = u * u
                s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
                sd = 30.0 * u2 * (1.0 - 2.0 * u + u2) / T
                sdd = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (T * T)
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


def through(waypoints, peak_accel: float, t_start: float = 0.0) -> Trajectory:
    """Quintic segments through ``waypoints``, each at peak acceleration ``peak_accel``."""
    w = np.asarray(waypoints, dtype=float)
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.any(lengths <= 0.0):
        raise ValueError("trajectory: two consecutive way-points are equal")
    return Trajectory(w, np.array([segment_duration(L, peak_accel) for L in lengths]), t_start)


def square(start, side: float, peak_accel: float, t_start: float = 0.0) -> Trajectory:
    """The paper's square in the XY plane: corners start, +X, +X+Y, +Y, back to start."""
    s = np.asarray(start, dtype=float)
    corners = [s, s + (side, 0, 0), s + (side, side, 0), s + (0, side, 0), s]
    return through(corners, peak_accel, t_start)


def make(shape: str, start, size: float, peak_accel: float, t_start: float = 0.0) -> Trajectory:
    """A named trajectory (one of :data:`SHAPES`)."""
    if shape == "square":
        return square(start, size, peak_accel, t_start)
    raise ValueError(f"trajectory shape: expected one of {', '.join(SHAPES)} instead of {shape!r}")
