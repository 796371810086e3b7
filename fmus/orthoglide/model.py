"""The Orthoglide model as a Python API on numpy vectors (poses in m, forces in N).

These functions wrap the compiled kernels of :mod:`orthoglide.kernels` for use outside the
hot loops (analysis, tests, set-up) and add the parts of the paper's model that no loop
needs: D (eq. 7 inverted), the passive-joint sines and cosines (eq. 10), the leg Jacobians
(eq. 11), the workspace check and the energies.

Each leg i has its own bar length D4_i and joint offset D6_i (see :mod:`orthoglide.params`).
Errors (a pose the legs cannot reach, a singularity) raise :class:`ModelError`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernel_api as k
from .params import Params


class ModelError(ValueError):
    """A pose or joint configuration the model cannot handle (unreachable or singular)."""


def _arr(p: Params | np.ndarray) -> np.ndarray:
    return p.to_array() if isinstance(p, Params) else p


def _params(p: Params | np.ndarray) -> Params:
    return p if isinstance(p, Params) else Params(*(float(v) for v in p))


def bar_lengths(p: Params | np.ndarray) -> np.ndarray:
    """The bar lengths (D4_1, D4_2, D4_3) of legs 1..3, m."""
    pa = _params(p)
    return np.array([pa.D4_1, pa.D4_2, pa.D4_3])


def _check(status: int, what: str, value) -> None:
    if status != k.OK:
        raise ModelError(f"{what}: {k.STATUS_TEXT[status]} at {np.round(np.asarray(value), 6)}")


def deltas(X, p: Params) -> np.ndarray:
    """Delta_1..3 of eq. (8), m."""
    d1, d2, d3, st = k.deltas(float(X[0]), float(X[1]), float(X[2]), _arr(p))
    _check(st, "deltas", X)
    return np.array([d1, d2, d3])


def ikm(X, p: Params) -> np.ndarray:
    """Inverse kinematics, eq. (1): joint positions q (m) of pose X (m)."""
    q1, q2, q3, st = k.ikm(float(X[0]), float(X[1]), float(X[2]), _arr(p))
    _check(st, "inverse kinematics", X)
    return np.array([q1, q2, q3])


def fkm(q, p: Params) -> np.ndarray:
    """Forward kinematics, eqs. (2)-(6): pose X (m) of joint positions q (m)."""
    x, y, z, st = k.fkm(float(q[0]), float(q[1]), float(q[2]), _arr(p))
    _check(st, "forward kinematics", q)
    return np.array([x, y, z])


def carriage_points(X, p: Params) -> np.ndarray:
    """The carriage points B_1..3 (rows, m) for pose X, from eq. (1):
    B1 = (0, 0, q1 + D6_1), B2 = (q2 + D6_2 - a, 0, a), B3 = (0, q3 + D6_3 - a, a)."""
    q = ikm(X, p)
    pa = _params(p)
    a = pa.a
    return np.array([[0.0, 0.0, q[0] + pa.D6_1],
                     [q[1] + pa.D6_2 - a, 0.0, a],
                     [0.0, q[2] + pa.D6_3 - a, a]])


#: axis of each leg's prismatic joint: leg 1 along Z, leg 2 along X, leg 3 along Y
LEG_AXIS = (2, 0, 1)


def d_inv(X, p: Params) -> np.ndarray:
    """Inverse instantaneous kinematic matrix D_inv (eq. 7): qdot = D_inv Xdot."""
    d = deltas(X, p)
    return np.array(k._dinv_rows(float(X[0]), float(X[1]), float(X[2]), d[0], d[1], d[2],
                                 _arr(p))).reshape(3, 3)


def d_matrix(X, p: Params) -> np.ndarray:
    """Forward instantaneous kinematic matrix D = D_inv^-1: Xdot = D qdot."""
    return np.linalg.inv(d_inv(X, p))


@dataclass(frozen=True)
class PassiveJoints:
    """Sines and cosines of the passive joints of eq. (10); index 0..2 is the leg."""

    s2: np.ndarray
    c2: np.ndarray
    s3: np.ndarray
    c3: np.ndarray


def passive_joints(X, p: Params) -> PassiveJoints:
    """The passive-joint sines and cosines of eq. (10), from the pose alone.

    The angles are those of eq. (10), with leg i's own bar length D4_i: the bar direction
    u_i = (X - B_i) / D4_i is u_1 = (c21 c31, -s31, s21 c31), u_2 = (s22 c32, c22 c32, s32),
    u_3 = (-s33, s23 c33, c23 c33).
    """
    x, y, z = (float(v) for v in X)
    pa = _params(p)
    l1, l2, l3 = pa.D4_1, pa.D4_2, pa.D4_3
    zp = z - pa.a
    d1, d2, d3 = deltas(X, pa)
    r1 = np.sqrt(l1 ** 2 - y ** 2)
    r2 = np.sqrt(l2 ** 2 - zp ** 2)
    r3 = np.sqrt(l3 ** 2 - x ** 2)
    return PassiveJoints(
        s3=np.array([-y / l1, zp / l2, -x / l3]),
        c3=np.array([r1 / l1, r2 / l2, r3 / l3]),
        s2=np.array([d1 / r1, d2 / r2, d3 / r3]),
        c2=np.array([x / r1, y / r2, zp / r3]),
    )


def bar_directions(pj: PassiveJoints) -> np.ndarray:
    """The bar unit vectors u_i = (X - B_i) / D4_i (rows) rebuilt from the passive joints of
    eq. (10)."""
    s2, c2, s3, c3 = pj.s2, pj.c2, pj.s3, pj.c3
    return np.array([[c2[0] * c3[0], -s3[0], s2[0] * c3[0]],
                     [s2[1] * c3[1], c2[1] * c3[1], s3[1]],
                     [-s3[2], s2[2] * c3[2], c2[2] * c3[2]]])


def leg_jacobians(X, p: Params) -> np.ndarray:
    """Leg Jacobians J_i (shape 3x3x3): Xdot = J_i (qdot_1i, qdot_2i, qdot_3i).

    Leg i is a serial chain X = B_i(q_1i) + D4_i u_i(q_2i, q_3i) with the angles of eq. (10),
    so J_i = [e_i, D4_i du_i/dq_2i, D4_i du_i/dq_3i], a function of the pose alone (the
    paper's second scheme). The inverses are :func:`leg_jacobians_inv` (eq. 11).
    """
    pa = _params(p)
    pj = passive_joints(X, pa)
    s2, c2, s3, c3 = pj.s2, pj.c2, pj.s3, pj.c3
    l1, l2, l3 = pa.D4_1, pa.D4_2, pa.D4_3
    J = np.zeros((3, 3, 3))
    # leg 1 (axis Z): u = (c2 c3, -s3, s2 c3)
    J[0, :, 0] = (0.0, 0.0, 1.0)
    J[0, :, 1] = l1 * np.array([-s2[0] * c3[0], 0.0, c2[0] * c3[0]])
    J[0, :, 2] = l1 * np.array([-c2[0] * s3[0], -c3[0], -s2[0] * s3[0]])
    # leg 2 (axis X): u = (s2 c3, c2 c3, s3)
    J[1, :, 0] = (1.0, 0.0, 0.0)
    J[1, :, 1] = l2 * np.array([c2[1] * c3[1], -s2[1] * c3[1], 0.0])
    J[1, :, 2] = l2 * np.array([-s2[1] * s3[1], -c2[1] * s3[1], c3[1]])
    # leg 3 (axis Y): u = (-s3, s2 c3, c2 c3)
    J[2, :, 0] = (0.0, 1.0, 0.0)
    J[2, :, 1] = l3 * np.array([0.0, c2[2] * c3[2], -s2[2] * c3[2]])
    J[2, :, 2] = l3 * np.array([-c3[2], -s2[2] * s3[2], -c2[2] * s3[2]])
    return J


def leg_jacobians_inv(X, p: Params) -> np.ndarray:
    """Leg inverse instantaneous kinematic matrices J_i^-1 of eq. (11) (shape 3x3x3).

    Their first rows are the rows of D_inv (eq. 7). The paper prints eq. (11) with the
    signs of some entries opposite to what eq. (10)'s angles give (for instance -1/t21
    where differentiating eq. (1) gives +Xe/Delta_1 = +1/t21); the matrices here follow
    eq. (10)'s angles and are checked against finite differences in the tests.
    """
    return np.linalg.inv(leg_jacobians(X, p))


def inverse_dynamics(X, Xd, Xdd, p: Params) -> np.ndarray:
    """Actuator forces Gamma (N) of eq. (9) for a platform motion (m, m/s, m/s^2)."""
    g1, g2, g3, st = k.inverse_dynamics(*(float(v) for v in (*X, *Xd, *Xdd)), _arr(p))
    _check(st, "inverse dynamics", X)
    return np.array([g1, g2, g3])


def forward_dynamics(X, Xd, tau, p: Params) -> np.ndarray:
    """Platform acceleration (m/s^2) under actuator forces tau (N)."""
    a0, a1, a2, st = k.forward_dynamics(*(float(v) for v in (*X, *Xd, *tau)), _arr(p))
    _check(st, "forward dynamics", X)
    return np.array([a0, a1, a2])


def mass_matrix(X, p: Params) -> np.ndarray:
    """Cartesian mass matrix M(X), kg."""
    m, st = k.mass_matrix(float(X[0]), float(X[1]), float(X[2]), _arr(p))
    _check(st, "mass matrix", X)
    return np.array(m).reshape(3, 3)


def joint_mass_matrix(X, p: Params) -> np.ndarray:
    """Joint-space mass matrix D^T M(X) D, kg (what a single-axis loop sees)."""
    D = d_matrix(X, p)
    return D.T @ mass_matrix(X, p) @ D


def kinetic_energy(X, Xd, p: Params) -> float:
    """Kinetic energy (J), written from the bodies' velocities, independently of eq. (9).

    Leg i's bars turn at u_i' = (Xdot - dB_i/dt) / D4_i, with its own bar length."""
    pa = _params(p)
    X, Xd = np.asarray(X, float), np.asarray(Xd, float)
    qd = d_inv(X, pa) @ Xd
    lengths = bar_lengths(pa)
    T = 0.5 * pa.m_platform * Xd @ Xd
    for i, axis in enumerate(LEG_AXIS):
        Bd = np.zeros(3)
        Bd[axis] = qd[i]
        vcom = pa.c_bar * Xd + (1.0 - pa.c_bar) * Bd
        ud = (Xd - Bd) / lengths[i]
        T += 0.5 * pa.m_carriage_eff * qd[i] ** 2
        T += 0.5 * pa.m_bar * vcom @ vcom + 0.5 * pa.I_bar * ud @ ud
    return float(T)


def potential_energy(X, p: Params) -> float:
    """Gravitational potential energy (J), zero at the world origin.

    The carriages weigh their mass m_carriage: the rotor's reflected inertia has none."""
    pa = _params(p)
    X = np.asarray(X, float)
    g = np.array([pa.gx, pa.gy, pa.gz])
    B = carriage_points(X, pa)
    V = -pa.m_platform * g @ X
    for i in range(3):
        com = pa.c_bar * X + (1.0 - pa.c_bar) * B[i]
        V -= pa.m_carriage * g @ B[i] + pa.m_bar * g @ com
    return float(V)


@dataclass(frozen=True)
class Workspace:
    """The usable workspace: a box around the isotropic pose, away from singularities.

    ``low``/``high`` bound each coordinate of X - (0, 0, a), m. The default cube of side
    200 mm from -73 mm to +127 mm is the Orthoglide's design workspace for D4 = 310 mm
    (notes: derived from the bar length, CHECK); with per-leg lengths D4_i and offsets D6_i
    that differ by a few mm or less the box is kept as it is, and the reachability and
    singularity check uses each leg's own D4_i (through the Delta_i).
    """

    low: float = -0.073
    high: float = 0.127
    #: tolerance on the box bounds, m (so that a corner given exactly is inside)
    TOL = 1e-12

    def problem(self, X, p: Params) -> str | None:
        """None if X is usable, else a sentence saying why not."""
        pa = _params(p)
        rel = np.asarray(X, float) - pa.isotropic_pose
        for name, v in zip("xyz", rel):
            if not (self.low - self.TOL <= v <= self.high + self.TOL):
                return (f"{name} = {v * 1e3:+.3f} mm from the isotropic pose is outside the "
                        f"workspace [{self.low * 1e3:+.0f}, {self.high * 1e3:+.0f}] mm")
        d1, d2, d3, st = k.deltas(float(X[0]), float(X[1]), float(X[2]), pa.to_array())
        if st != k.OK:
            return k.STATUS_TEXT[st]
        return None
