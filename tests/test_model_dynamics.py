"""Dynamics of the Orthoglide model: eq. (9), the forward dynamics and the integrator.

The inverse dynamics is checked against quantities computed independently of it: the
bodies' kinetic energy and the potential energy (``kinetic_energy``/``potential_energy``
are written from the bodies' velocities and heights, not from eq. 9) through Lagrange's
equations, energy conservation and the power balance along integrated trajectories, and
the convergence order of the Runge-Kutta integrator. The checks run with the three legs
equal (the nominal geometry) and with unequal legs: a hand-made geometry and an identified
one (the nominal set perturbed at the "classical" level, 100 um and 10 %).
"""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from orthoglide import kernels as k
from orthoglide import model as m
from orthoglide.params import Params, perturbed

P = Params()
WS = m.Workspace()
CENTRE = P.isotropic_pose + 0.5 * (WS.low + WS.high)
E3 = np.eye(3)

#: a parameter set that exercises the terms the default set hides
P_ALT = P.replace(c_bar=0.3, gx=1.3, gy=-0.8, v_coulomb=0.0, m_bar=0.7, I_bar=0.012,
                  m_platform=2.1, J_rotor=0.9e-4)
P_NOFRICTION = P.replace(f_viscous=0.0, f_coulomb=0.0)
#: unequal legs (bar lengths 1 mm apart, offsets within 1 mm, a != D4) with P_ALT's dynamics
P_UNEQUAL = P_ALT.replace(D4_1=0.3105, D4_2=0.3095, D4_3=0.3102,
                          D6_1=0.0006, D6_2=-0.0004, D6_3=0.0010, a=0.3093)
#: an identified parameter set: the nominal one with the "classical" errors (100 um, 10 %)
P_IDENTIFIED = perturbed(P, 100e-6, 0.1, np.random.default_rng(2024))
#: (parameters, id) of every set the dynamics checks run with
SETS = [(P, "default"), (P_ALT, "alt"), (P_UNEQUAL, "unequal"), (P_IDENTIFIED, "identified")]
ALL_SETS = pytest.mark.parametrize("p", [s for s, _ in SETS], ids=[i for _, i in SETS])
GEOMETRIES = pytest.mark.parametrize("p", [P, P_UNEQUAL, P_IDENTIFIED],
                                     ids=["nominal", "unequal", "identified"])


def random_states(n: int, seed: int, vmax: float = 1.0, amax: float = 10.0, p: Params = P):
    """n random (X, Xd, Xdd) with X uniform in the workspace box."""
    rng = np.random.default_rng(seed)
    X = p.isotropic_pose + rng.uniform(WS.low, WS.high, size=(n, 3))
    Xd = rng.uniform(-vmax, vmax, size=(n, 3))
    Xdd = rng.uniform(-amax, amax, size=(n, 3))
    return list(zip(X, Xd, Xdd))


def friction_vector(qd: np.ndarray, p: Params) -> np.ndarray:
    pa = p.to_array()
    return np.array([k.friction(float(v), pa) for v in qd])


def energy(s: np.ndarray, p: Params) -> float:
    """T + V of a plant state (x, y, z, vx, vy, vz)."""
    return m.kinetic_energy(s[:3], s[3:], p) + m.potential_energy(s[:3], p)


def simulate(s0, tau, p: Params, h: float, steps: int, n_sub: int = 4) -> np.ndarray:
    """States (steps + 1 rows) under constant forces tau, asserting the workspace is kept."""
    pa = p.to_array()
    s = np.array(s0, dtype=float)
    out = [s.copy()]
    for _ in range(steps):
        st = k.integrate(s, float(tau[0]), float(tau[1]), float(tau[2]), h, n_sub, pa)
        assert st == k.OK, k.STATUS_TEXT[st]
        assert WS.problem(s[:3], p) is None, s
        out.append(s.copy())
    return np.array(out)


# --- inverse / forward dynamics -----------------------------------------------------------

@ALL_SETS
def test_forward_dynamics_inverts_inverse_dynamics(p):
    """forward_dynamics(X, Xd, inverse_dynamics(X, Xd, Xdd)) = Xdd (rtol 1e-9)."""
    for X, Xd, Xdd in random_states(100, seed=101, p=p):
        tau = m.inverse_dynamics(X, Xd, Xdd, p)
        assert_allclose(m.forward_dynamics(X, Xd, tau, p), Xdd, rtol=1e-9,
                        atol=1e-9 * np.abs(Xdd).max())


@ALL_SETS
def test_mass_matrix_is_spd_and_gives_kinetic_energy(p):
    """M(X) is symmetric positive definite and 0.5 Xd^T M Xd is the bodies' kinetic energy."""
    for X, Xd, _ in random_states(100, seed=102, p=p):
        M = m.mass_matrix(X, p)
        assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0.0
        # the platform alone already sets a lower bound on M (the legs only add inertia)
        assert np.linalg.eigvalsh(M - p.m_platform * np.eye(3)).min() > 0.0
        assert 0.5 * Xd @ M @ Xd == pytest.approx(m.kinetic_energy(X, Xd, p), rel=1e-12)


@ALL_SETS
def test_inverse_dynamics_is_linear_in_acceleration_with_mass_matrix(p):
    """Gamma(Xdd) - Gamma(0) = D^T M Xdd at fixed (X, Xd): eq. (9) is affine in Xdd and its
    acceleration terms are those of mass_matrix (the closed form used by the forward dynamics)."""
    pa = p.to_array()
    for X, Xd, Xdd in random_states(30, seed=103, p=p):
        dG = m.inverse_dynamics(X, Xd, Xdd, p) - m.inverse_dynamics(X, Xd, np.zeros(3), p)
        expected = m.d_matrix(X, p).T @ m.mass_matrix(X, p) @ Xdd
        assert_allclose(dG, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())
        M_idm, st = k.mass_matrix_from_idm(*(float(v) for v in X), pa)
        assert st == k.OK
        assert_allclose(np.array(M_idm).reshape(3, 3), m.mass_matrix(X, p), rtol=1e-12,
                        atol=1e-12)


def _body_kinetic_energy(X, Xd, p: Params, eps: float = 1e-6) -> float:
    """Kinetic energy (J) of the bodies, each velocity a central difference of the body's
    position along the motion X + s Xd: carriages B_i(X) of eq. (1) (from the IKM and D6_i),
    parallelogram centres of mass B_i + c_bar (X - B_i), bar directions
    (X - B_i) / |X - B_i| (their measured length, not a D4 parameter)."""
    def bodies(Y):
        q = m.ikm(Y, p)
        B = np.array([[0.0, 0.0, q[0] + p.D6_1],
                      [q[1] + p.D6_2 - p.a, 0.0, p.a],
                      [0.0, q[2] + p.D6_3 - p.a, p.a]])
        r = Y - B
        return B, B + p.c_bar * r, r / np.linalg.norm(r, axis=1)[:, None]
    hi, lo = bodies(X + eps * Xd), bodies(X - eps * Xd)
    Bd, Cd, Ud = ((h - l) / (2 * eps) for h, l in zip(hi, lo))
    T = 0.5 * p.m_platform * Xd @ Xd
    for i in range(3):
        T += 0.5 * p.m_carriage_eff * Bd[i] @ Bd[i]
        T += 0.5 * p.m_bar * Cd[i] @ Cd[i] + 0.5 * p.I_bar * Ud[i] @ Ud[i]
    return float(T)


@ALL_SETS
def test_kinetic_energy_is_that_of_the_moving_bodies(p):
    """kinetic_energy (the Lagrangian's T) equals the energy of the bodies whose velocities
    are finite differences of their positions (rtol 1e-8): leg i's bars turn with its own
    length D4_i."""
    for X, Xd, _ in random_states(30, seed=107, p=p):
        assert m.kinetic_energy(X, Xd, p) == pytest.approx(_body_kinetic_energy(X, Xd, p),
                                                           rel=1e-8)


def test_kinetic_energy_check_detects_a_wrong_bar_length():
    """The body energy check is sensitive to the per-leg length: with only the bars' rotation
    carrying energy and D4_2 3 mm off, the rotational energy computed with the nominal D4
    for every leg (udot_i = (Xd - dB_i/dt) / D4) differs from the bodies' by > 1e-3."""
    p = P.replace(D4_2=P.D4_2 + 0.003, m_platform=0.0, m_carriage=0.0, J_rotor=0.0, m_bar=0.0)
    X, Xd, _ = random_states(1, seed=108, p=p)[0]
    right = _body_kinetic_energy(X, Xd, p)
    qd = m.d_inv(X, p) @ Xd
    wrong = 0.0
    for i, axis in enumerate(m.LEG_AXIS):
        w = Xd.copy()
        w[axis] -= qd[i]
        wrong += 0.5 * p.I_bar * w @ w / p.D4 ** 2
    assert m.kinetic_energy(X, Xd, p) == pytest.approx(right, rel=1e-8)
    assert abs(wrong / right - 1.0) > 1e-3


# --- inverse dynamics against Lagrange's equations ----------------------------------------

def _mass_from_energy(X, p: Params) -> np.ndarray:
    """M(X) by polarization of the quadratic kinetic energy.

    M_ij = T(e_i + e_j) - T(e_i) - T(e_j).
    """
    T = lambda v: m.kinetic_energy(X, v, p)  # noqa: E731
    return np.array([[T(E3[i] + E3[j]) - T(E3[i]) - T(E3[j]) for j in range(3)]
                     for i in range(3)])


def lagrange_forces(X, Xd, Xdd, p: Params, eps: float = 1e-6) -> np.ndarray:
    """Actuator forces from Lagrange's equations on T and V, by finite differences.

    Q = d/dt(dT/dXd) - dT/dX + dV/dX = M Xdd + (dM/dt) Xd - dT/dX + dV/dX, with M from
    polarization of T, dM/dt = dM/dX . Xd by a central difference along Xd; then
    Gamma = D^T Q + friction(D_inv Xd).
    """
    M = _mass_from_energy(X, p)
    Mdot = (_mass_from_energy(X + eps * Xd, p) - _mass_from_energy(X - eps * Xd, p)) / (2 * eps)
    dT = np.array([(m.kinetic_energy(X + eps * E3[j], Xd, p)
                    - m.kinetic_energy(X - eps * E3[j], Xd, p)) / (2 * eps) for j in range(3)])
    dV = np.array([(m.potential_energy(X + eps * E3[j], p)
                    - m.potential_energy(X - eps * E3[j], p)) / (2 * eps) for j in range(3)])
    Q = M @ Xdd + Mdot @ Xd - dT + dV
    return m.d_matrix(X, p).T @ Q + friction_vector(m.d_inv(X, p) @ Xd, p)


@pytest.mark.parametrize("p", [s for s, _ in SETS]
                         + [P.replace(c_bar=0.8, I_bar=0.0, gz=-3.0, gx=-9.0)],
                         ids=[i for _, i in SETS] + ["cbar0.8"])
def test_inverse_dynamics_matches_lagrange(p):
    """eq. (9) equals the generalized forces of Lagrange's equations on T and V.

    Observed: worst |difference| 1.1e-8 N on forces up to ~390 N (FD error, eps = 1e-6).
    """
    for X, Xd, Xdd in random_states(8, seed=104, p=p):
        G = m.inverse_dynamics(X, Xd, Xdd, p)
        assert np.abs(G).max() > 10.0
        assert_allclose(G, lagrange_forces(X, Xd, Xdd, p), rtol=0, atol=1e-6)


def test_lagrange_check_detects_a_wrong_inertia():
    """The Lagrange comparison is sensitive: a 1 % change of one leg mass shows up clearly."""
    X, Xd, Xdd = random_states(1, seed=105)[0]
    G = m.inverse_dynamics(X, Xd, Xdd, P)
    L = lagrange_forces(X, Xd, Xdd, P.replace(m_bar=1.01 * P.m_bar))
    assert np.abs(G - L).max() > 1e-3


def test_static_forces_are_the_gradient_of_the_potential_energy():
    """At rest, Gamma = D^T dV/dX: the actuators hold the weight given by potential_energy."""
    for p, _ in SETS:
        for X, _, _ in random_states(20, seed=106, p=p):
            dV = np.array([(m.potential_energy(X + 1e-6 * E3[j], p)
                            - m.potential_energy(X - 1e-6 * E3[j], p)) / 2e-6 for j in range(3)])
            G = m.inverse_dynamics(X, np.zeros(3), np.zeros(3), p)
            assert_allclose(G, m.d_matrix(X, p).T @ dV, rtol=0, atol=1e-6)


def test_vertical_axis_holds_the_weight_of_the_physical_masses():
    """At the isotropic pose (D = permutation) actuator 1 holds the weight that moves with z.

    Moving q1 by dz moves the platform, carriage 1 and parallelogram 1 by dz and the
    centres of mass of parallelograms 2 and 3 by c_bar*dz; the motor rotor spins but does
    not rise, so its reflected inertia must not appear in the weight:
    Gamma_1 = -gz (m_platform + m_carriage + m_bar (1 + 2 c_bar)) = 53.96 N.
    """
    p = P.replace(f_coulomb=0.0, f_viscous=0.0)
    G = m.inverse_dynamics(p.isotropic_pose, np.zeros(3), np.zeros(3), p)
    weight = -p.gz * (p.m_platform + p.m_carriage + p.m_bar * (1.0 + 2.0 * p.c_bar))
    assert G[0] == pytest.approx(weight, rel=1e-9)
    assert_allclose(G[1:], 0.0, atol=1e-9)


# --- friction law -------------------------------------------------------------------------

def test_friction_is_odd_dissipative_and_saturates():
    """friction(qd) is odd, opposes motion (qd * f >= 0) and tends to f_v qd + f_c sign(qd)."""
    pa = P.to_array()
    for qd in np.linspace(-0.5, 0.5, 101):
        f = k.friction(qd, pa)
        assert f == pytest.approx(-k.friction(-qd, pa), abs=1e-12)
        assert qd * f >= 0.0
    for qd in (0.05, 0.3):
        assert k.friction(qd, pa) == pytest.approx(P.f_viscous * qd + P.f_coulomb, rel=1e-12)
    ps = P.replace(v_coulomb=0.0).to_array()
    assert k.friction(1e-9, ps) == pytest.approx(P.f_coulomb + P.f_viscous * 1e-9)
    assert k.friction(0.0, ps) == 0.0


# --- energy balance -----------------------------------------------------------------------

@GEOMETRIES
def test_kinetic_energy_conserved_without_gravity_friction_or_inputs(p):
    """Free motion (no gravity, friction or force): T is constant along the trajectory.

    Observed drift over 0.2 s (h = 1 ms, n_sub = 4, |Xd| = 0.36 m/s): ~1.4e-15 relative.
    """
    p = p.replace(f_viscous=0.0, f_coulomb=0.0, gx=0.0, gy=0.0, gz=0.0)
    centre = p.isotropic_pose + 0.5 * (WS.low + WS.high)
    traj = simulate(np.r_[centre, 0.2, -0.15, 0.25], np.zeros(3), p, h=1e-3, steps=200)
    T = np.array([m.kinetic_energy(s[:3], s[3:], p) for s in traj])
    assert T[0] > 0.5
    assert np.abs(T / T[0] - 1.0).max() < 1e-12
    # the motion is not trivial: the platform moved and its velocity changed direction
    assert np.linalg.norm(traj[-1, :3] - traj[0, :3]) > 0.03
    assert np.abs(traj[-1, 3:] - traj[0, 3:]).max() > 1e-3


@GEOMETRIES
def test_total_energy_conserved_under_gravity(p):
    """Falling from rest without friction or force: T + V is constant while T grows.

    Observed over 0.15 s: |Delta(T+V)| ~ 2e-14 J while T reaches ~1.8 J (the rotors'
    reflected inertia slows the fall but has no weight).
    """
    p = p.replace(f_viscous=0.0, f_coulomb=0.0)
    traj = simulate(np.r_[p.isotropic_pose + np.array([0.02, -0.03, 0.10]), 0.0, 0.0, 0.0],
                    np.zeros(3), p, h=1e-3, steps=150)
    E = np.array([energy(s, p) for s in traj])
    T_end = m.kinetic_energy(traj[-1, :3], traj[-1, 3:], p)
    assert T_end > 1.0
    assert np.abs(E - E[0]).max() < 1e-9 * T_end


@pytest.mark.parametrize("gravity", [False, True], ids=["coasting", "falling"])
def test_viscous_friction_dissipates_energy(gravity):
    """With viscous friction and no input, T + V decreases monotonically, at the rate
    dE/dt = -f_v |qdot|^2 (finite differences along the trajectory)."""
    p = P_NOFRICTION.replace(f_viscous=P.f_viscous, gz=P.gz if gravity else 0.0)
    if gravity:
        s0 = np.r_[P.isotropic_pose + np.array([0.02, -0.03, 0.10]), 0.0, 0.0, 0.0]
    else:
        s0 = np.r_[CENTRE, 0.2, -0.15, 0.25]
    h = 1e-3
    traj = simulate(s0, np.zeros(3), p, h=h, steps=150)
    E = np.array([energy(s, p) for s in traj])
    assert np.all(np.diff(E) < 0.0)
    qd = np.array([m.d_inv(s[:3], p) @ s[3:] for s in traj])
    dEdt = (E[2:] - E[:-2]) / (2 * h)
    loss = -p.f_viscous * np.sum(qd[1:-1] ** 2, axis=1)
    assert_allclose(dEdt, loss, rtol=0, atol=1e-4 * np.abs(loss).max())


@GEOMETRIES
def test_power_balance_under_constant_forces(p):
    """Without friction, d(T + V)/dt = Gamma . qdot along a trajectory under constant forces."""
    p = p.replace(f_viscous=0.0, f_coulomb=0.0)
    X0 = p.isotropic_pose + np.array([-0.02, -0.01, 0.0])
    hold = m.inverse_dynamics(X0, np.zeros(3), np.zeros(3), p)
    tau = hold + np.array([60.0, -30.0, 20.0])
    h = 5e-4
    traj = simulate(np.r_[X0, 0.3, -0.3, 0.2], tau, p, h=h, steps=200)
    E = np.array([energy(s, p) for s in traj])
    qd = np.array([m.d_inv(s[:3], p) @ s[3:] for s in traj])
    power = qd[1:-1] @ tau
    dEdt = (E[2:] - E[:-2]) / (2 * h)
    assert np.abs(power).max() > 10.0
    assert_allclose(dEdt, power, rtol=0, atol=1e-5 * np.abs(power).max())


# --- Runge-Kutta integrator ---------------------------------------------------------------

def _open_loop_end(p: Params, n_sub: int, X0, V0, extra, steps: int = 40,
                   h: float = 1.0 / 400.0) -> np.ndarray:
    """End state after steps * h s under constant forces: static hold at X0 plus extra."""
    hold = m.inverse_dynamics(X0, np.zeros(3), np.zeros(3), p.replace(f_coulomb=0.0, f_viscous=0.0))
    return simulate(np.r_[X0, V0], hold + np.asarray(extra, float), p, h=h, steps=steps,
                    n_sub=n_sub)[-1]


def test_runge_kutta_is_fourth_order():
    """Halving the sub-step divides the error by about 16 (n_sub = 1, 2, 4, 8 vs 256).

    Uses a smooth Coulomb law (v_coulomb = 50 mm/s); with the default 1 mm/s the tanh is
    stiff near qdot = 0 and the coarse steps are not in the asymptotic range.
    Observed position errors (m): 5.8e-11, 3.5e-12, 2.1e-13, 1.3e-14; ratios 16.5, 16.3, 16.2.
    """
    p = P.replace(v_coulomb=0.05)
    X0 = P.isotropic_pose + np.array([-0.02, -0.01, 0.0])
    args = (X0, np.array([0.3, -0.3, 0.2]), [60.0, -30.0, 20.0])
    ref = _open_loop_end(p, 256, *args)
    assert np.linalg.norm(ref[:3] - X0) > 0.02
    err = np.array([np.abs(_open_loop_end(p, n, *args)[:3] - ref[:3]).max() for n in (1, 2, 4, 8)])
    ratios = err[:-1] / err[1:]
    assert np.all((ratios > 12.0) & (ratios < 22.0)), (err, ratios)


@pytest.mark.parametrize("V0,extra", [
    ([0.0, 0.0, 0.0], [60.0, -50.0, 45.0]),
    ([0.25, 0.2, 0.3], [30.0, -20.0, 25.0]),
    ([0.3, -0.3, 0.2], [60.0, -30.0, 20.0]),
], ids=["from-rest", "reversing", "fast"])
def test_default_step_is_accurate(V0, extra):
    """With the default parameters, n_sub = 4 at h = 1/400 s stays within 1e-6 m of a
    n_sub = 256 reference after 0.1 s of motion under forces of a few tens of N.

    Observed errors at n_sub = 4 (m): from-rest 3.3e-7 (break-away through the stiff
    smooth Coulomb law, v_coulomb = 1 mm/s), reversing 2.0e-9, fast 8.7e-10.
    """
    X0 = P.isotropic_pose + np.array([-0.02, -0.01, 0.0])
    ref = _open_loop_end(P, 256, X0, np.array(V0), extra)
    assert np.linalg.norm(ref[:3] - X0) > 5e-3
    end = _open_loop_end(P, 4, X0, np.array(V0), extra)
    assert np.abs(end[:3] - ref[:3]).max() < 1e-6
