"""Kinematics of the Orthoglide model: eqs. (1)-(8), (10), (11) against geometry.

Every check compares the model with something computed independently: the inverse of
the other kinematic model, finite differences, the bar vectors X - B_i, or a leg's serial
chain written out here from eq. (10).
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from orthoglide import model as m
from orthoglide.params import Params

P = Params()
WS = m.Workspace()
N_GRID = 11


def box_grid(n: int = N_GRID) -> list[np.ndarray]:
    """Poses on an n^3 grid spanning the whole workspace box (corners included)."""
    g = np.linspace(WS.low, WS.high, n)
    return [P.isotropic_pose + np.array(c) for c in itertools.product(g, g, g)]


def random_poses(n: int, seed: int, margin: float = 0.0) -> np.ndarray:
    """n uniform random poses in the workspace box (shrunk by margin on each side)."""
    rng = np.random.default_rng(seed)
    return P.isotropic_pose + rng.uniform(WS.low + margin, WS.high - margin, size=(n, 3))


def bar_vectors(X: np.ndarray, p: Params) -> np.ndarray:
    """The rows X - B_i, with the carriage points of eq. (1) rebuilt here from q = IKM(X)."""
    q = m.ikm(X, p)
    B = np.array([[0.0, 0.0, q[0] + p.D6],
                  [q[1] + p.D6 - p.a, 0.0, p.a],
                  [0.0, q[2] + p.D6 - p.a, p.a]])
    return X - B


# --- inverse and forward kinematic models -------------------------------------------------

def test_fkm_inverts_ikm_on_workspace_grid():
    """FKM(IKM(X)) = X to 1e-12 m everywhere in the workspace (assembly-mode choice holds)."""
    worst = 0.0
    for X in box_grid():
        worst = max(worst, np.max(np.abs(m.fkm(m.ikm(X, P), P) - X)))
    assert worst < 1e-12


def test_ikm_inverts_fkm_on_workspace_grid():
    """IKM(FKM(q)) = q to 1e-12 m for the joint positions of the whole workspace grid."""
    worst = 0.0
    for X in box_grid():
        q = m.ikm(X, P)
        worst = max(worst, np.max(np.abs(m.ikm(m.fkm(q, P), P) - q)))
    assert worst < 1e-12


def test_ikm_keeps_bar_length():
    """The IKM's carriage points are at exactly D4 from the platform for every leg (eq. 1)."""
    for X in random_poses(200, seed=11):
        assert_allclose(np.linalg.norm(bar_vectors(X, P), axis=1), P.D4, rtol=0, atol=1e-14)


def test_fkm_with_nonzero_offsets_inverts_ikm():
    """The FKM/IKM pair stays consistent with D6 != 0 and a != D4 (general eq. 1)."""
    p = P.replace(D6=0.012, a=0.30)
    for X in random_poses(100, seed=12, margin=0.01):
        X = X - P.isotropic_pose + p.isotropic_pose
        assert_allclose(m.fkm(m.ikm(X, p), p), X, rtol=0, atol=1e-12)
        assert_allclose(np.linalg.norm(bar_vectors(X, p), axis=1), p.D4, rtol=0, atol=1e-14)


def test_isotropic_pose():
    """At X = (0, 0, a) all joints are at q = 0 and D_inv is a permutation matrix."""
    X = P.isotropic_pose
    assert_allclose(m.ikm(X, P), 0.0, atol=1e-15)
    Dinv = m.d_inv(X, P)
    assert_allclose(np.sort(np.abs(Dinv), axis=None), [0] * 6 + [1] * 3, atol=1e-15)
    assert_allclose(np.abs(Dinv) @ np.abs(Dinv).T, np.eye(3), atol=1e-15)
    assert_allclose(Dinv.sum(axis=0), 1.0, atol=1e-15)
    assert_allclose(Dinv.sum(axis=1), 1.0, atol=1e-15)
    # leg 1 drives Z, leg 2 drives X, leg 3 drives Y
    assert_allclose(Dinv, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)


# --- first-order kinematics ---------------------------------------------------------------

def central_jacobian(f, x, eps=1e-6):
    """Central-difference Jacobian of f: R^3 -> R^3 at x."""
    fd = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = eps
        fd[:, j] = (f(x + e) - f(x - e)) / (2 * eps)
    return fd


def test_d_inv_matches_finite_differences_of_ikm():
    """D_inv (eq. 7) is the Jacobian dq/dX of the IKM (central differences, rtol 1e-7)."""
    for X in random_poses(100, seed=21):
        fd = central_jacobian(lambda x: m.ikm(x, P), X)
        Dinv = m.d_inv(X, P)
        assert_allclose(Dinv, fd, rtol=1e-7, atol=1e-7 * np.abs(Dinv).max())


def test_d_matrix_matches_finite_differences_of_fkm():
    """D is the Jacobian dX/dq of the FKM (central differences of eqs. 2-6)."""
    for X in random_poses(50, seed=22):
        fd = central_jacobian(lambda q: m.fkm(q, P), m.ikm(X, P))
        D = m.d_matrix(X, P)
        assert_allclose(D, fd, rtol=1e-7, atol=1e-7 * np.abs(D).max())


def test_d_matrix_inverts_d_inv():
    """D @ D_inv = I at random poses of the workspace."""
    for X in random_poses(100, seed=23):
        assert_allclose(m.d_matrix(X, P) @ m.d_inv(X, P), np.eye(3), rtol=0, atol=1e-12)


def test_d_inv_rows_are_bar_directions_over_deltas():
    """Row i of D_inv is (X - B_i) / Delta_i, Delta_i the bar's component on leg i's axis."""
    for X in random_poses(100, seed=24):
        r = bar_vectors(X, P)
        axial = np.array([r[0, 2], r[1, 0], r[2, 1]])   # legs slide along Z, X, Y
        assert_allclose(m.deltas(X, P), axial, rtol=1e-13)
        assert_allclose(m.d_inv(X, P), r / axial[:, None], rtol=1e-12)


# --- passive joints (eq. 10) --------------------------------------------------------------

def test_passive_joints_rebuild_bar_directions():
    """eq. (10): the bar directions from the passive joints are (X - B_i) / D4, s^2 + c^2 = 1."""
    for X in random_poses(200, seed=31):
        pj = m.passive_joints(X, P)
        assert_allclose(pj.s2 ** 2 + pj.c2 ** 2, 1.0, rtol=0, atol=1e-14)
        assert_allclose(pj.s3 ** 2 + pj.c3 ** 2, 1.0, rtol=0, atol=1e-14)
        assert_allclose(m.bar_directions(pj), bar_vectors(X, P) / P.D4, rtol=0, atol=1e-14)
        assert_allclose(m.carriage_points(X, P), X - bar_vectors(X, P), rtol=0, atol=1e-15)


# --- leg Jacobians (eq. 11) ---------------------------------------------------------------

def _leg_angles(X: np.ndarray, p: Params) -> np.ndarray:
    """Joint coordinates (q_1i, q_2i, q_3i) of each leg (rows): actuated q and eq. (10) angles."""
    pj = m.passive_joints(X, p)
    q = m.ikm(X, p)
    return np.array([[q[i], math.atan2(pj.s2[i], pj.c2[i]), math.atan2(pj.s3[i], pj.c3[i])]
                     for i in range(3)])


def _leg_fkm(i: int, q1: float, q2: float, q3: float, p: Params) -> np.ndarray:
    """Serial forward kinematics of leg i: X = B_i(q1) + D4 u_i(q2, q3), u_i from eq. (10)."""
    s2, c2, s3, c3 = math.sin(q2), math.cos(q2), math.sin(q3), math.cos(q3)
    if i == 0:
        B, u = (0.0, 0.0, q1 + p.D6), (c2 * c3, -s3, s2 * c3)
    elif i == 1:
        B, u = (q1 + p.D6 - p.a, 0.0, p.a), (s2 * c3, c2 * c3, s3)
    else:
        B, u = (0.0, q1 + p.D6 - p.a, p.a), (-s3, s2 * c3, c2 * c3)
    return np.array(B) + p.D4 * np.array(u)


def test_leg_serial_chain_reaches_the_platform():
    """Each leg's chain with the eq. (10) angles ends at the platform pose X."""
    for X in random_poses(50, seed=41):
        ang = _leg_angles(X, P)
        for i in range(3):
            assert_allclose(_leg_fkm(i, *ang[i], P), X, rtol=0, atol=1e-14)


def test_leg_jacobians_match_finite_differences():
    """J_i = dX/d(q_1i, q_2i, q_3i) of the leg's serial chain (central differences)."""
    eps = 1e-6
    for X in random_poses(50, seed=42):
        J = m.leg_jacobians(X, P)
        ang = _leg_angles(X, P)
        for i in range(3):
            fd = np.empty((3, 3))
            for j in range(3):
                e = np.zeros(3)
                e[j] = eps
                fd[:, j] = (_leg_fkm(i, *(ang[i] + e), P)
                            - _leg_fkm(i, *(ang[i] - e), P)) / (2 * eps)
            assert_allclose(J[i], fd, rtol=0, atol=1e-9)


def test_leg_jacobian_inverse_first_rows_are_d_inv():
    """The first row of J_i^-1 (eq. 11) is row i of D_inv (eq. 7): both give qdot_i."""
    for X in random_poses(100, seed=43):
        Ji = m.leg_jacobians_inv(X, P)
        assert_allclose(Ji @ m.leg_jacobians(X, P), np.broadcast_to(np.eye(3), (3, 3, 3)),
                        rtol=0, atol=1e-12)
        assert_allclose(Ji[:, 0, :], m.d_inv(X, P), rtol=1e-12, atol=1e-12)


# --- workspace ----------------------------------------------------------------------------

def test_workspace_corners_and_centre_are_usable():
    """The 8 corners and the centre of the box are reachable and non-singular.

    The corners are taken 1 nm inside the box: Workspace.problem has no tolerance, and
    (0.31 - 0.073) - 0.31 rounds to 1 ulp below -0.073, so the exact low-z corner built as
    isotropic_pose + low is rejected by rounding alone.
    """
    c = 0.5 * (WS.low + WS.high)
    inset = 1e-9
    corners = itertools.product((WS.low + inset, WS.high - inset), repeat=3)
    rels = [np.array(v) for v in corners] + [np.full(3, c)]
    for rel in rels:
        X = P.isotropic_pose + rel
        assert WS.problem(X, P) is None, rel
        m.ikm(X, P)
        # well away from the leg singularity Delta_i = 0 and the parallel singularity det = 0
        assert np.min(m.deltas(X, P)) > 0.5 * P.D4
        assert abs(np.linalg.det(m.d_inv(X, P))) > 0.1


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("side", ["low", "high"])
def test_workspace_rejects_poses_outside_the_box(axis, side):
    """A pose 1 mm outside any face of the box gets a reason naming the coordinate."""
    rel = np.full(3, 0.5 * (WS.low + WS.high))
    rel[axis] = WS.low - 1e-3 if side == "low" else WS.high + 1e-3
    reason = WS.problem(P.isotropic_pose + rel, P)
    assert isinstance(reason, str)
    assert "outside" in reason and f"{'xyz'[axis]} =" in reason


def test_unreachable_pose_raises():
    """A pose farther than D4 from a leg's axis raises ModelError (IKM and workspace check)."""
    X = np.array([P.D4 + 0.01, 0.0, P.a])     # |x| > D4: no Delta_1 or Delta_3
    with pytest.raises(m.ModelError, match="unreachable"):
        m.ikm(X, P)
    with pytest.raises(m.ModelError):
        m.d_inv(X, P)
    big = m.Workspace(low=-1.0, high=1.0)     # a box that does not reject it first
    assert "unreachable" in big.problem(X, P)


def test_unreachable_joint_positions_raise():
    """Joint positions whose spheres do not meet raise ModelError in the FKM."""
    for q in ([-0.2, -0.2, -0.2], [1.0, 1.0, 1.0], [-0.3, 0.0, 0.0]):
        with pytest.raises(m.ModelError, match="unreachable"):
            m.fkm(np.array(q), P)


# --- velocity transmission ----------------------------------------------------------------

def test_velocity_transmission_factors_bounded():
    """The singular values of D (Xdot = D qdot) stay in a finite range away from 0 on the box.

    Measured on the 11^3 grid: min 0.4987, max 2.0106 (both at the +127 mm corner of
    all three axes, the one nearest the parallel singularity), i.e. slightly outside
    the design range [1/2, 2]; asserted only to lie in [0.45, 2.2] and to be exactly 1
    at the isotropic pose.
    """
    svs = np.array([np.linalg.svd(m.d_matrix(X, P), compute_uv=False) for X in box_grid()])
    assert svs.min() > 0.45
    assert svs.max() < 2.2
    assert_allclose(np.linalg.svd(m.d_matrix(P.isotropic_pose, P), compute_uv=False), 1.0,
                    atol=1e-15)
