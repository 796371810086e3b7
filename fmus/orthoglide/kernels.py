"""Compiled hot kernels of the Orthoglide model (numba, cached on disk).

Everything that runs thousands of times per simulated second lives here, written on
scalars and tuples so that no array is allocated inside a step: the geometry of the legs,
the inverse dynamic model (eq. 9), the forward dynamics, and the plant's fixed-step
integrator loop. The FMUs, the in-process mode and the tests all call these functions.

Frames and conventions (those of eq. 1, with one bar length D4_i and one joint offset
D6_i per leg; with the three equal they are the paper's D4 and D6):
  X = (x, y, z) is the platform pose, z' = z - a.
  Leg 1 slides along Z, leg 2 along X, leg 3 along Y. The carriage points are
  B1 = (0, 0, q1 + D6_1), B2 = (q2 + D6_2 - a, 0, a), B3 = (0, q3 + D6_3 - a, a).
  The bar vectors r_i = X - B_i are r1 = (x, y, D1), r2 = (D2, y, z'), r3 = (x, D3, z'),
  with the Delta_i of eq. (8) on the leg's own axis, and |r_i| = D4_i.
  Row i of D_inv (eq. 7) is r_i / Delta_i.
  Thresholds use the nominal length D4 = (D4_1 + D4_2 + D4_3) / 3.

Parameters come as the flat array of :meth:`orthoglide.params.Params.to_array`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import numba_cache  # noqa: F401  (installs the content-addressed numba cache)
from .params import INDEX
from .status import OK, SINGULAR, STATUS_TEXT, UNREACHABLE  # noqa: F401  (re-exported)

_D41 = INDEX["D4_1"]
_D42 = INDEX["D4_2"]
_D43 = INDEX["D4_3"]
_D61 = INDEX["D6_1"]
_D62 = INDEX["D6_2"]
_D63 = INDEX["D6_3"]
_A = INDEX["a"]
_MP = INDEX["m_platform"]
_MC = INDEX["m_carriage"]
_JR = INDEX["J_rotor"]
_LEAD = INDEX["lead"]
_MB = INDEX["m_bar"]
_IB = INDEX["I_bar"]
_CB = INDEX["c_bar"]
_FV = INDEX["f_viscous"]
_FC = INDEX["f_coulomb"]
_VC = INDEX["v_coulomb"]
_GX = INDEX["gx"]
_GY = INDEX["gy"]
_GZ = INDEX["gz"]

#: Delta_i / D4 below this is treated as a singularity (bar perpendicular to its axis);
#: D4 is the nominal (mean) bar length
SINGULAR_RATIO = 1e-3

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _d4_nominal(p):
    """The nominal bar length D4 = (D4_1 + D4_2 + D4_3) / 3, m (Params.D4)."""
    return (p[_D41] + p[_D42] + p[_D43]) / 3.0


@njit(cache=True)
def deltas(x, y, z, p):
    """Delta_1..3 of eq. (8), m, and a status (OK, UNREACHABLE or SINGULAR).

    Delta_1 = sqrt(D4_1^2 - x^2 - y^2), Delta_2 = sqrt(D4_2^2 - y^2 - z'^2),
    Delta_3 = sqrt(D4_3^2 - x^2 - z'^2).
    """
    l1 = p[_D41]
    l2 = p[_D42]
    l3 = p[_D43]
    zp = z - p[_A]
    s1 = l1 * l1 - x * x - y * y
    s2 = l2 * l2 - y * y - zp * zp
    s3 = l3 * l3 - x * x - zp * zp
    if s1 <= 0.0 or s2 <= 0.0 or s3 <= 0.0:
        return 0.0, 0.0, 0.0, UNREACHABLE
    d1 = math.sqrt(s1)
    d2 = math.sqrt(s2)
    d3 = math.sqrt(s3)
    lim = SINGULAR_RATIO * _d4_nominal(p)
    if d1 < lim or d2 < lim or d3 < lim:
        return d1, d2, d3, SINGULAR
    return d1, d2, d3, OK


@njit(cache=True)
def ikm(x, y, z, p):
    """Inverse kinematics, eq. (1): actuated joint positions (m) and a status.

    q1 = z - Delta_1 - D6_1, q2 = x + a - Delta_2 - D6_2, q3 = y + a - Delta_3 - D6_3.
    """
    d1, d2, d3, st = deltas(x, y, z, p)
    a = p[_A]
    return z - d1 - p[_D61], x + a - d2 - p[_D62], y + a - d3 - p[_D63], st


@njit(cache=True)
def fkm(q1, q2, q3, p):
    """Forward kinematics, eqs. (2)-(6) with one D4_i and D6_i per leg: pose (m), status.

    In the frame of origin (0, 0, a), with z' = z - a, the carriages are at
    P_1 e_z, P_2 e_x, P_3 e_y where (eq. 2, per leg)

        P_i = q_i + D6_i - a,                                                  (2')

    and with c = (c_1, c_2, c_3) = (z', x, y) the coordinate along leg i's axis and
    S = x^2 + y^2 + z'^2, sphere i |X - B_i|^2 = D4_i^2 reads S - 2 P_i c_i + P_i^2 = D4_i^2,
    linear in c_i once S is known:

        c_i = u_i + v_i S,   u_i = P_i / 2 - D4_i^2 / (2 P_i),   v_i = 1 / (2 P_i).   (4'-6')

    Putting them into S = c_1^2 + c_2^2 + c_3^2 gives the quadratic (eq. 3')

        A S^2 + B S + C = 0,  A = sum v_i^2,  B = 2 sum u_i v_i - 1,  C = sum u_i^2.   (3')

    With D4_i = D4 and D6_i = D6 this is the paper's eq. (3) in t = S - D4^2 (its
    A t^2 + B t + C = 0 with A = sum 1/(4 P_i^2), B = 1/2, C = sum P_i^2/4 - D4^2), and
    eqs. (4)-(6) are c_i = P_i/2 + t/(2 P_i); eq. (6) as printed gives z' = z - a, so a is
    added back. Since S = t + D4^2 is increasing in t, the paper's minus root of eq. (3)
    is the smaller root of eq. (3'): S = (-B - sqrt(B^2 - 4AC)) / (2A) (A > 0), computed
    here as 2C / (-B + sqrt(B^2 - 4AC)) when B < 0 (the same root without cancellation;
    B = 1/2 - sum D4_i^2 / (2 P_i^2) is about -1 near the isotropic pose). It is the
    working assembly mode: at the isotropic pose it gives S = 0 (X at the centre), the
    other root the mirrored mode X' = -(2/3) D4 (1, 1, 1); the roots merge only at a
    parallel singularity, so the choice holds over the whole workspace (the tests check
    FKM(IKM(X)) = X over it, with equal and with unequal legs). The result is accepted
    only if every bar is ahead of its carriage, Delta_i = c_i - P_i > 0 (the root of
    eq. 1); that check does not tell the two roots apart by itself (the mirrored mode has
    Delta_i = D4/3 > 0 at the isotropic joint positions), the root choice does.
    """
    a = p[_A]
    l1 = p[_D41]
    l2 = p[_D42]
    l3 = p[_D43]
    p1 = q1 + p[_D61] - a
    p2 = q2 + p[_D62] - a
    p3 = q3 + p[_D63] - a
    eps = SINGULAR_RATIO * _d4_nominal(p)
    if abs(p1) < eps or abs(p2) < eps or abs(p3) < eps:
        return 0.0, 0.0, 0.0, SINGULAR
    v1 = 0.5 / p1
    v2 = 0.5 / p2
    v3 = 0.5 / p3
    u1 = 0.5 * p1 - l1 * l1 * v1
    u2 = 0.5 * p2 - l2 * l2 * v2
    u3 = 0.5 * p3 - l3 * l3 * v3
    A = v1 * v1 + v2 * v2 + v3 * v3
    B = 2.0 * (u1 * v1 + u2 * v2 + u3 * v3) - 1.0
    C = u1 * u1 + u2 * u2 + u3 * u3
    disc = B * B - 4.0 * A * C
    if disc <= 0.0:
        return 0.0, 0.0, 0.0, UNREACHABLE
    if B < 0.0:
        S = 2.0 * C / (-B + math.sqrt(disc))
    else:
        S = (-B - math.sqrt(disc)) / (2.0 * A)
    zp = u1 + v1 * S
    x = u2 + v2 * S
    y = u3 + v3 * S
    z = a + zp
    # the working mode has every bar ahead of its carriage: Delta_i = (X - B_i) . e_i > 0
    if zp - p1 <= 0.0 or x - p2 <= 0.0 or y - p3 <= 0.0:
        return x, y, z, UNREACHABLE
    return x, y, z, OK


@njit(cache=True)
def _solve3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):
    """Solve a 3x3 linear system by Cramer's rule; returns (x0, x1, x2, det)."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / det
    x0 = (b0 * c00 + b1 * (a02 * a21 - a01 * a22) + b2 * (a01 * a12 - a02 * a11)) * inv
    x1 = (b0 * c01 + b1 * (a00 * a22 - a02 * a20) + b2 * (a02 * a10 - a00 * a12)) * inv
    x2 = (b0 * c02 + b1 * (a01 * a20 - a00 * a21) + b2 * (a00 * a11 - a01 * a10)) * inv
    return x0, x1, x2, det


@njit(cache=True)
def _leg_force(k, r0, r1, r2, dl, d4, vx, vy, vz, ax, ay, az, gx, gy, gz, vel, p, mc):
    """Platform force of one leg (the term J_pi^T J_i^-T H_i of eq. 9), N, and qdot_i.

    k is the leg's axis (0 = X, 1 = Y, 2 = Z); (r0, r1, r2) = X - B_i; dl = Delta_i;
    d4 = D4_i, the leg's bar length.
    The leg's bodies are the carriage (inertia mc along the axis: its mass plus the motor
    rotor's reflected inertia, of which only the mass m_carriage has weight), and the
    parallelogram (mass m_bar, centre of mass at B_i + c_bar (X - B_i), inertia I_bar
    perpendicular to the bars; its bars stay parallel to u_i = r_i / D4_i, so its rotational
    kinetic energy is I_bar |du_i/dt|^2 / 2). With qddot_i = d_i . Xdd + |w_i|^2 / Delta_i
    (w_i = Xdot - dB_i/dt, from differentiating |r_i|^2 = D4_i^2 twice), the closed form of
    J_i^-T H_i is d_i s_i + c F_bar + F_rot / D4_i, with s_i the leg's force along its axis.
    vel = 0 drops the velocity (centripetal) terms, as needed to extract the mass matrix.
    """
    mb = p[_MB]
    ib = p[_IB]
    cb = p[_CB]
    inv = 1.0 / dl
    d0 = r0 * inv
    d1 = r1 * inv
    d2 = r2 * inv
    qd = d0 * vx + d1 * vy + d2 * vz
    # relative velocity w = Xdot - e_k qdot
    w0 = vx
    w1 = vy
    w2 = vz
    if k == 0:
        w0 -= qd
    elif k == 1:
        w1 -= qd
    else:
        w2 -= qd
    qdd = d0 * ax + d1 * ay + d2 * az
    if vel:
        qdd += (w0 * w0 + w1 * w1 + w2 * w2) * inv
    # carriage acceleration e_k qdd
    b0 = qdd if k == 0 else 0.0
    b1 = qdd if k == 1 else 0.0
    b2 = qdd if k == 2 else 0.0
    # parallelogram: translation of its centre of mass and rotation of its bars
    fb0 = mb * (cb * ax + (1.0 - cb) * b0 - gx)
    fb1 = mb * (cb * ay + (1.0 - cb) * b1 - gy)
    fb2 = mb * (cb * az + (1.0 - cb) * b2 - gz)
    kr = ib / (d4 * d4)      # F_rot / D4_i = I_bar u_dd / D4_i, u_dd = (Xdd - Bdd) / D4_i
    fr0 = kr * (ax - b0)
    fr1 = kr * (ay - b1)
    fr2 = kr * (az - b2)
    gk = gx if k == 0 else (gy if k == 1 else gz)
    fbk = fb0 if k == 0 else (fb1 if k == 1 else fb2)
    frk = fr0 if k == 0 else (fr1 if k == 1 else fr2)
    # the carriage accelerates mc (with the rotor's reflected inertia) but weighs m_carriage
    s = mc * qdd - p[_MC] * gk + (1.0 - cb) * fbk - frk
    return (d0 * s + cb * fb0 + fr0, d1 * s + cb * fb1 + fr1, d2 * s + cb * fb2 + fr2, qd)


@njit(cache=True)
def _platform_force(x, y, z, vx, vy, vz, ax, ay, az, grav, vel, p):
    """F_P + sum_i J_i^-T H_i of eq. (9) (N), the joint rates qdot (m/s) and a status."""
    d1, d2, d3, st = deltas(x, y, z, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    zp = z - p[_A]
    g = 1.0 if grav else 0.0
    gx = g * p[_GX]
    gy = g * p[_GY]
    gz = g * p[_GZ]
    mc = p[_MC] + p[_JR] * (_TWO_PI / p[_LEAD]) ** 2
    mp = p[_MP]
    f10, f11, f12, qd1 = _leg_force(2, x, y, d1, d1, p[_D41], vx, vy, vz, ax, ay, az,
                                    gx, gy, gz, vel, p, mc)
    f20, f21, f22, qd2 = _leg_force(0, d2, y, zp, d2, p[_D42], vx, vy, vz, ax, ay, az,
                                    gx, gy, gz, vel, p, mc)
    f30, f31, f32, qd3 = _leg_force(1, x, d3, zp, d3, p[_D43], vx, vy, vz, ax, ay, az,
                                    gx, gy, gz, vel, p, mc)
    return (mp * (ax - gx) + f10 + f20 + f30,
            mp * (ay - gy) + f11 + f21 + f31,
            mp * (az - gz) + f12 + f22 + f32,
            qd1, qd2, qd3, st)


@njit(cache=True)
def friction(qd, p):
    """Actuated-joint friction force, N: viscous plus (smoothed) Coulomb."""
    vc = p[_VC]
    if vc > 0.0:
        c = math.tanh(qd / vc)
    else:
        c = 1.0 if qd > 0.0 else (-1.0 if qd < 0.0 else 0.0)
    return p[_FV] * qd + p[_FC] * c


@njit(cache=True)
def _dinv_rows(x, y, z, d1, d2, d3, p):
    """The nine entries of D_inv (eq. 7), row by row."""
    zp = z - p[_A]
    return (x / d1, y / d1, 1.0,
            1.0, y / d2, zp / d2,
            x / d3, 1.0, zp / d3)


@njit(cache=True)
def rigid_inverse_dynamics(x, y, z, vx, vy, vz, ax, ay, az, p):
    """The rigid-body part of eq. (9): Gamma = D^T (F_P + sum_i J_i^-T H_i), N, without
    friction; returns the forces, the joint rates qdot (m/s) and a status.

    D^T f is computed by solving D_inv^T Gamma = f, never by forming D.
    """
    f0, f1, f2, qd1, qd2, qd3, st = _platform_force(x, y, z, vx, vy, vz, ax, ay, az,
                                                    True, True, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    d1, d2, d3, st = deltas(x, y, z, p)
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    g1, g2, g3, det = _solve3(m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8], f0, f1, f2)
    if det == 0.0:
        return 0.0, 0.0, 0.0, qd1, qd2, qd3, SINGULAR
    return g1, g2, g3, qd1, qd2, qd3, st


@njit(cache=True)
def inverse_dynamics(x, y, z, vx, vy, vz, ax, ay, az, p):
    """Actuator forces Gamma (N) for a platform motion, eq. (9), and a status:
    the rigid-body forces plus the joint friction at qdot = D_inv Xdot."""
    g1, g2, g3, qd1, qd2, qd3, st = rigid_inverse_dynamics(x, y, z, vx, vy, vz, ax, ay, az, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, st
    return g1 + friction(qd1, p), g2 + friction(qd2, p), g3 + friction(qd3, p), st


@njit(cache=True)
def mass_matrix(x, y, z, p):
    """The Cartesian mass matrix M(X) (kg) as 9 entries row by row, and a status.

    The closed form of the acceleration terms of :func:`_leg_force`: with d_i the rows of
    D_inv, e_i the leg axes, c = c_bar and k_i = I_bar / D4_i^2,
    M = (m_P + sum_i (c^2 m_bar + k_i)) I
        + sum_i [(m_c + (1 - c)^2 m_bar + k_i) d_i d_i^T
                 + (c (1 - c) m_bar - k_i)(e_i d_i^T + d_i e_i^T)].
    (The tests check it against the inverse dynamics and against the kinetic energy.)
    """
    d1, d2, d3, st = deltas(x, y, z, p)
    if st == UNREACHABLE:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), st
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    mb = p[_MB]
    cb = p[_CB]
    ib = p[_IB]
    k1 = ib / (p[_D41] * p[_D41])
    k2 = ib / (p[_D42] * p[_D42])
    k3 = ib / (p[_D43] * p[_D43])
    mc = p[_MC] + p[_JR] * (_TWO_PI / p[_LEAD]) ** 2
    diag = p[_MP] + 3.0 * cb * cb * mb + (k1 + k2 + k3)
    w0 = mc + (1.0 - cb) ** 2 * mb
    e0 = cb * (1.0 - cb) * mb
    wa = w0 + k1          # leg 1 (axis Z)
    wb = w0 + k2          # leg 2 (axis X)
    wc = w0 + k3          # leg 3 (axis Y)
    ea = e0 - k1
    eb = e0 - k2
    ec = e0 - k3
    # rows of D_inv: leg 1 (axis Z), leg 2 (axis X), leg 3 (axis Y)
    a0, a1, a2 = m[0], m[1], m[2]
    b0, b1, b2 = m[3], m[4], m[5]
    c0, c1, c2 = m[6], m[7], m[8]
    # sum_i w_i d_i d_i^T
    m00 = diag + wa * a0 * a0 + wb * b0 * b0 + wc * c0 * c0
    m11 = diag + wa * a1 * a1 + wb * b1 * b1 + wc * c1 * c1
    m22 = diag + wa * a2 * a2 + wb * b2 * b2 + wc * c2 * c2
    m01 = wa * a0 * a1 + wb * b0 * b1 + wc * c0 * c1
    m02 = wa * a0 * a2 + wb * b0 * b2 + wc * c0 * c2
    m12 = wa * a1 * a2 + wb * b1 * b2 + wc * c1 * c2
    # sum_i (c (1 - c) m_bar - k_i)(e_i d_i^T + d_i e_i^T): leg 1 adds to row/column Z,
    # leg 2 X, leg 3 Y
    m00 += eb * 2.0 * b0
    m01 += eb * b1
    m02 += eb * b2
    m11 += ec * 2.0 * c1
    m01 += ec * c0
    m12 += ec * c2
    m22 += ea * 2.0 * a2
    m02 += ea * a0
    m12 += ea * a1
    return (m00, m01, m02, m01, m11, m12, m02, m12, m22), st


@njit(cache=True)
def mass_matrix_from_idm(x, y, z, p):
    """M(X) extracted column by column from the inverse dynamics' own terms (for tests)."""
    c00, c10, c20, _, _, _, st = _platform_force(x, y, z, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
                                                 False, False, p)
    c01, c11, c21, _, _, _, st = _platform_force(x, y, z, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
                                                 False, False, p)
    c02, c12, c22, _, _, _, st = _platform_force(x, y, z, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
                                                 False, False, p)
    return (c00, c01, c02, c10, c11, c12, c20, c21, c22), st


@njit(cache=True)
def forward_dynamics(x, y, z, vx, vy, vz, t1, t2, t3, p):
    """Platform acceleration (m/s^2) under actuator forces (N), and a status.

    Solves M(X) Xdd = D_inv^T (Gamma - friction(qdot)) - b(X, Xdot), with
    b = F_P + sum_i J_i^-T H_i at zero acceleration (gravity and centripetal terms).
    """
    b0, b1, b2, qd1, qd2, qd3, st = _platform_force(x, y, z, vx, vy, vz, 0.0, 0.0, 0.0,
                                                    True, True, p)
    if st != OK:
        return 0.0, 0.0, 0.0, st
    d1, d2, d3, st = deltas(x, y, z, p)
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    u1 = t1 - friction(qd1, p)
    u2 = t2 - friction(qd2, p)
    u3 = t3 - friction(qd3, p)
    # D_inv^T u
    q0 = m[0] * u1 + m[3] * u2 + m[6] * u3 - b0
    q1 = m[1] * u1 + m[4] * u2 + m[7] * u3 - b1
    q2 = m[2] * u1 + m[5] * u2 + m[8] * u3 - b2
    mm, st = mass_matrix(x, y, z, p)
    a0, a1, a2, det = _solve3(mm[0], mm[1], mm[2], mm[3], mm[4], mm[5], mm[6], mm[7], mm[8],
                              q0, q1, q2)
    if det <= 0.0:
        return 0.0, 0.0, 0.0, SINGULAR
    return a0, a1, a2, OK


@njit(cache=True)
def integrate(state, t1, t2, t3, h, n_sub, p):
    """Advance the plant state (x, y, z, vx, vy, vz) by h seconds under constant forces.

    Classical fourth-order Runge-Kutta with n_sub equal sub-steps. ``state`` is updated in
    place; on a non-OK status it holds the last valid sub-step and the status is returned.
    """
    dt = h / n_sub
    x, y, z, vx, vy, vz = state[0], state[1], state[2], state[3], state[4], state[5]
    for _ in range(n_sub):
        k1a0, k1a1, k1a2, st = forward_dynamics(x, y, z, vx, vy, vz, t1, t2, t3, p)
        if st != OK:
            return st
        h2 = 0.5 * dt
        k2a0, k2a1, k2a2, st = forward_dynamics(
            x + h2 * vx, y + h2 * vy, z + h2 * vz,
            vx + h2 * k1a0, vy + h2 * k1a1, vz + h2 * k1a2, t1, t2, t3, p)
        if st != OK:
            return st
        k2v0 = vx + h2 * k1a0
        k2v1 = vy + h2 * k1a1
        k2v2 = vz + h2 * k1a2
        k3a0, k3a1, k3a2, st = forward_dynamics(
            x + h2 * k2v0, y + h2 * k2v1, z + h2 * k2v2,
            vx + h2 * k2a0, vy + h2 * k2a1, vz + h2 * k2a2, t1, t2, t3, p)
        if st != OK:
            return st
        k3v0 = vx + h2 * k2a0
        k3v1 = vy + h2 * k2a1
        k3v2 = vz + h2 * k2a2
        k4v0 = vx + dt * k3a0
        k4v1 = vy + dt * k3a1
        k4v2 = vz + dt * k3a2
        k4a0, k4a1, k4a2, st = forward_dynamics(
            x + dt * k3v0, y + dt * k3v1, z + dt * k3v2,
            k4v0, k4v1, k4v2, t1, t2, t3, p)
        if st != OK:
            return st
        s6 = dt / 6.0
        x += s6 * (vx + 2.0 * k2v0 + 2.0 * k3v0 + k4v0)
        y += s6 * (vy + 2.0 * k2v1 + 2.0 * k3v1 + k4v1)
        z += s6 * (vz + 2.0 * k2v2 + 2.0 * k3v2 + k4v2)
        vx += s6 * (k1a0 + 2.0 * k2a0 + 2.0 * k3a0 + k4a0)
        vy += s6 * (k1a1 + 2.0 * k2a1 + 2.0 * k3a1 + k4a1)
        vz += s6 * (k1a2 + 2.0 * k2a2 + 2.0 * k3a2 + k4a2)
        state[0] = x
        state[1] = y
        state[2] = z
        state[3] = vx
        state[4] = vy
        state[5] = vz
    return OK


@njit(cache=True)
def joint_state(state, p, out):
    """Joint positions (eq. 1) and rates (D_inv Xdot) of a plant state into out[0:6]."""
    x, y, z, vx, vy, vz = state[0], state[1], state[2], state[3], state[4], state[5]
    q1, q2, q3, st = ikm(x, y, z, p)
    if st == UNREACHABLE:
        return st
    d1, d2, d3, _ = deltas(x, y, z, p)
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    out[0] = q1
    out[1] = q2
    out[2] = q3
    out[3] = m[0] * vx + m[1] * vy + m[2] * vz
    out[4] = m[3] * vx + m[4] * vy + m[5] * vz
    out[5] = m[6] * vx + m[7] * vy + m[8] * vz
    return st


@njit(cache=True)
def _saturate(f1, f2, f3, st, i0, i1, i2, integral, f_max):
    """Clip forces to +/- f_max; store the advanced integral only if none saturates."""
    if abs(f1) > f_max or abs(f2) > f_max or abs(f3) > f_max:
        return (min(max(f1, -f_max), f_max), min(max(f2, -f_max), f_max),
                min(max(f3, -f_max), f_max), st)
    integral[0] = i0
    integral[1] = i1
    integral[2] = i2
    return f1, f2, f3, st


@njit(cache=True)
def ctc_law(e0, e1, e2, ev0, ev1, ev2, a0, a1, a2, x, y, z, vx, vy, vz, fq1, fq2, fq3,
            integral, h, kp, ki, kd, f_max, p):
    """One sample of Cartesian computed torque control: forces (N) and a status.

    w = a_ref + Kd ev + Kp e + Ki I with I advanced by h e (I is ``integral``, updated in
    place, and left unchanged on a sample where a force saturates), then
    Gamma = IDM(X, Xdot, w) + friction(fq) with the controller's parameters p, clipped to
    +/- f_max. The friction is evaluated at the joint velocities fq given (m/s): the
    estimated ones, or the reference's.
    """
    i0 = integral[0] + h * e0
    i1 = integral[1] + h * e1
    i2 = integral[2] + h * e2
    f1, f2, f3, _, _, _, st = rigid_inverse_dynamics(x, y, z, vx, vy, vz,
                                                     a0 + kd * ev0 + kp * e0 + ki * i0,
                                                     a1 + kd * ev1 + kp * e1 + ki * i1,
                                                     a2 + kd * ev2 + kp * e2 + ki * i2, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, st
    return _saturate(f1 + friction(fq1, p), f2 + friction(fq2, p), f3 + friction(fq3, p), st,
                     i0, i1, i2, integral, f_max)


@njit(cache=True)
def kappa(x, y, z, vx, vy, vz, p):
    """Velocity terms of the joint accelerations: qdd = D_inv Xdd + kappa, m/s^2.

    kappa_i = |Xdot - e_i qdot_i|^2 / Delta_i (from differentiating |X - B_i|^2 = D4_i^2
    twice); returns (kappa_1..3, status).
    """
    d1, d2, d3, st = deltas(x, y, z, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, st
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    qd1 = m[0] * vx + m[1] * vy + m[2] * vz
    qd2 = m[3] * vx + m[4] * vy + m[5] * vz
    qd3 = m[6] * vx + m[7] * vy + m[8] * vz
    k1 = (vx * vx + vy * vy + (vz - qd1) ** 2) / d1     # leg 1 slides along Z
    k2 = ((vx - qd2) ** 2 + vy * vy + vz * vz) / d2     # leg 2 along X
    k3 = (vx * vx + (vy - qd3) ** 2 + vz * vz) / d3     # leg 3 along Y
    return k1, k2, k3, st


@njit(cache=True)
def joint_reference(x, y, z, vx, vy, vz, ax, ay, az, p):
    """Joint positions, rates and accelerations of a Cartesian reference motion.

    q = IKM(X) (eq. 1), qdot = D_inv Xdot (eq. 7), qdd = D_inv Xdd + kappa; returns the nine
    values and a status.
    """
    q1, q2, q3, st = ikm(x, y, z, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    d1, d2, d3, _ = deltas(x, y, z, p)
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    k1, k2, k3, _ = kappa(x, y, z, vx, vy, vz, p)
    return (q1, q2, q3,
            m[0] * vx + m[1] * vy + m[2] * vz,
            m[3] * vx + m[4] * vy + m[5] * vz,
            m[6] * vx + m[7] * vy + m[8] * vz,
            m[0] * ax + m[1] * ay + m[2] * az + k1,
            m[3] * ax + m[4] * ay + m[5] * az + k2,
            m[6] * ax + m[7] * ay + m[8] * az + k3, st)


@njit(cache=True)
def pose_from_joints(q1, q2, q3, qd1, qd2, qd3, p):
    """Pose (FKM, eqs. 2-6) and velocity (D qdot, by solving D_inv Xdot = qdot) from the
    joints; returns (x, y, z, vx, vy, vz, status)."""
    x, y, z, st = fkm(q1, q2, q3, p)
    if st != OK:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    d1, d2, d3, st = deltas(x, y, z, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    vx, vy, vz, det = _solve3(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8],
                              qd1, qd2, qd3)
    if det == 0.0:
        return x, y, z, 0.0, 0.0, 0.0, SINGULAR
    return x, y, z, vx, vy, vz, st


@njit(cache=True)
def joint_ctc_law(e0, e1, e2, ev0, ev1, ev2, a0, a1, a2, x, y, z, vx, vy, vz, fq1, fq2, fq3,
                  integral, h, kp, ki, kd, f_max, p):
    """One sample of joint-space computed torque control: forces (N) and a status.

    The errors e (m), ev (m/s) and the reference accelerations a (m/s^2) are joint-space;
    (x..vz) is the pose and velocity estimated from the joints. The joint control signal
    w_q = a + Kd ev + Kp e + Ki I is turned into the Cartesian acceleration that produces it,
    Xdd = D (w_q - kappa(X, Xdot)), and Gamma = IDM(X, Xdot, Xdd) + friction(fq); I and fq
    as in :func:`ctc_law`.
    """
    i0 = integral[0] + h * e0
    i1 = integral[1] + h * e1
    i2 = integral[2] + h * e2
    k1, k2, k3, st = kappa(x, y, z, vx, vy, vz, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, st
    d1, d2, d3, _ = deltas(x, y, z, p)
    m = _dinv_rows(x, y, z, d1, d2, d3, p)
    b0 = a0 + kd * ev0 + kp * e0 + ki * i0 - k1
    b1 = a1 + kd * ev1 + kp * e1 + ki * i1 - k2
    b2 = a2 + kd * ev2 + kp * e2 + ki * i2 - k3
    xdd0, xdd1, xdd2, det = _solve3(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8],
                                    b0, b1, b2)
    if det == 0.0:
        return 0.0, 0.0, 0.0, SINGULAR
    f1, f2, f3, _, _, _, st = rigid_inverse_dynamics(x, y, z, vx, vy, vz, xdd0, xdd1, xdd2, p)
    if st == UNREACHABLE:
        return 0.0, 0.0, 0.0, st
    return _saturate(f1 + friction(fq1, p), f2 + friction(fq2, p), f3 + friction(fq3, p), st,
                     i0, i1, i2, integral, f_max)


@njit(cache=True)
def single_axis_law(e0, e1, e2, ev0, ev1, ev2, a0, a1, a2, m0, m1, m2, integral, h,
                    kp, ki, kd, f_max):
    """One sample of single-axis PID control with acceleration feed-forward: forces (N).

    Each joint i on its own: Gamma_i = m_i (a_i + Kd ev_i + Kp e_i + Ki I_i), with m_i a
    constant axis mass (no model of the coupling, of gravity or of friction); I as in
    :func:`ctc_law`.
    """
    i0 = integral[0] + h * e0
    i1 = integral[1] + h * e1
    i2 = integral[2] + h * e2
    f1 = m0 * (a0 + kd * ev0 + kp * e0 + ki * i0)
    f2 = m1 * (a1 + kd * ev1 + kp * e1 + ki * i1)
    f3 = m2 * (a2 + kd * ev2 + kp * e2 + ki * i2)
    return _saturate(f1, f2, f3, OK, i0, i1, i2, integral, f_max)


@njit(cache=True)
def plant_step(state, joints, t1, t2, t3, h, n_sub, p):
    """:func:`integrate` then :func:`joint_state` in one call (the plant FMU's step)."""
    st = integrate(state, t1, t2, t3, h, n_sub, p)
    if st != OK:
        return st
    return joint_state(state, p, joints)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel once."""
    p = np.zeros(len(INDEX))
    p[_D41] = p[_D42] = p[_D43] = p[_A] = 0.31
    p[_MP] = p[_MC] = p[_MB] = p[_LEAD] = 1.0
    s = np.array([0.0, 0.0, 0.31, 0.0, 0.0, 0.0])
    integrate(s, 0.0, 0.0, 0.0, 1e-3, 1, p)
    inverse_dynamics(0.0, 0.0, 0.31, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p)
    fkm(0.0, 0.0, 0.0, p)
    joint_state(s, p, np.zeros(6))
    plant_step(s, np.zeros(6), 0.0, 0.0, 0.0, 1e-3, 1, p)
    z6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    ctc_law(*z6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.31, *z6, np.zeros(3), 0.0, 1.0, 1.0, 1.0, 1.0, p)
    joint_ctc_law(*z6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.31, *z6, np.zeros(3), 0.0, 1.0, 1.0, 1.0, 1.0,
                  p)
    single_axis_law(*z6, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, np.zeros(3), 0.0, 1.0, 1.0, 1.0, 1.0)
    joint_reference(0.0, 0.0, 0.31, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p)
    pose_from_joints(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p)
    deltas(0.0, 0.0, 0.31, p)
    ikm(0.0, 0.0, 0.31, p)
    forward_dynamics(0.0, 0.0, 0.31, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p)
    mass_matrix(0.0, 0.0, 0.31, p)
    _dinv_rows(0.0, 0.0, 0.31, 0.3, 0.3, 0.3, p)
