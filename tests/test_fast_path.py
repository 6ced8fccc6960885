"""The fast path against modern_robotics (the reference) on random inputs."""

import modern_robotics as mr
import numpy as np
import pytest

from youbot_capstone import youbot as yb
from youbot_capstone.feedback_control import commanded_speeds, feedback_control, truncated_pinv
from youbot_capstone.lie import adjoint, se3_exp, se3_log, se3_log_many, so3_exp, so3_log
from youbot_capstone.next_state import next_state

RNG = np.random.default_rng(20261214)


def random_configs(n=200):
    c = RNG.uniform(-np.pi, np.pi, size=(n, 12))
    c[:, 1:3] = RNG.uniform(-3, 3, size=(n, 2))
    return c


def mr_pose(config):
    phi, x, y = config[0:3]
    Tsb = np.array([[np.cos(phi), -np.sin(phi), 0, x], [np.sin(phi), np.cos(phi), 0, y],
                    [0, 0, 1, 0.0963], [0, 0, 0, 1]])
    return Tsb @ yb.T_b0 @ mr.FKinBody(yb.M_0e, yb.B_LIST, config[3:8])


def mr_jacobian(config):
    T0e = mr.FKinBody(yb.M_0e, yb.B_LIST, config[3:8])
    J_base = mr.Adjoint(mr.TransInv(T0e) @ mr.TransInv(yb.T_b0)) @ yb.F6
    return np.hstack((J_base, mr.JacobianBody(yb.B_LIST, config[3:8])))


def test_pose_and_jacobian_match_modern_robotics():
    for config in random_configs():
        T, J = yb.pose_and_jacobian(config)
        np.testing.assert_allclose(T, mr_pose(config), atol=1e-12)
        np.testing.assert_allclose(J, mr_jacobian(config), atol=1e-12)
        np.testing.assert_allclose(yb.end_effector_pose(config), T, atol=0)


def test_se3_log_and_exp_match_modern_robotics_away_from_half_turn():
    for _ in range(300):
        V = RNG.normal(size=6) * [1, 1, 1, 0.5, 0.5, 0.5]
        if np.linalg.norm(V[:3]) > 3.0:  # MR's logarithm is unreliable near π: compared elsewhere
            continue
        T = mr.MatrixExp6(mr.VecTose3(V))
        np.testing.assert_allclose(se3_exp(V), T, atol=1e-12)
        np.testing.assert_allclose(se3_log(T), mr.se3ToVec(mr.MatrixLog6(T)), atol=1e-9)
        np.testing.assert_allclose(adjoint(T), mr.Adjoint(T), atol=1e-12)


def test_batch_log_matches_scalar_log():
    V = RNG.normal(size=(500, 6)) * [1.2, 1.2, 1.2, 1, 1, 1]
    V[:5, :3] = 0.0  # pure translations
    V[5:10, :3] *= 1e-7  # tiny rotations
    T = np.array([se3_exp(v) for v in V])
    np.testing.assert_allclose(se3_log_many(T), np.array([se3_log(t) for t in T]), atol=1e-12)


def test_feedback_control_matches_modern_robotics():
    Kp, Ki = np.diag(RNG.uniform(0, 3, 6)), np.diag(RNG.uniform(0, 1, 6))
    for config in random_configs(50):
        X = mr_pose(config)
        Xd = X @ mr.MatrixExp6(mr.VecTose3(RNG.normal(size=6) * 0.3))
        Xd_next = Xd @ mr.MatrixExp6(mr.VecTose3(RNG.normal(size=6) * 0.01))
        integral = RNG.normal(size=6) * 0.1
        fb = feedback_control(X, Xd, Xd_next, Kp, Ki, 0.01, integral)
        Xerr = mr.se3ToVec(mr.MatrixLog6(mr.TransInv(X) @ Xd))
        Vd = mr.se3ToVec(mr.MatrixLog6(mr.TransInv(Xd) @ Xd_next)) / 0.01
        new_integral = integral + Xerr * 0.01
        V = mr.Adjoint(mr.TransInv(X) @ Xd) @ Vd + Kp @ Xerr + Ki @ new_integral
        np.testing.assert_allclose(fb.Xerr, Xerr, atol=1e-9)
        np.testing.assert_allclose(fb.V, V, atol=1e-7)


def test_commanded_speeds_match_numpy_pinv():
    for config in random_configs(50):
        V = RNG.normal(size=6)
        J = mr_jacobian(config)
        sv = np.linalg.svd(J, compute_uv=False)
        if sv.min() < 2e-3:  # an absolute vs relative cut-off would differ right at the tolerance
            continue
        expected = np.linalg.pinv(J, rcond=1e-3 / sv.max()) @ V
        np.testing.assert_allclose(commanded_speeds(config, V), expected, rtol=1e-8, atol=1e-8)


def test_truncated_pinv_drops_small_singular_values():
    U, _ = np.linalg.qr(RNG.normal(size=(6, 6)))
    W, _ = np.linalg.qr(RNG.normal(size=(9, 9)))
    s = np.array([2.0, 1.0, 0.5, 0.1, 5e-4, 1e-9])
    J = U @ np.hstack((np.diag(s), np.zeros((6, 3)))) @ W.T
    expected = W[:, :4] @ np.diag(1 / s[:4]) @ U[:, :4].T
    np.testing.assert_allclose(truncated_pinv(J, 1e-3), expected, atol=1e-9)


def test_weighted_pseudoinverse_minimises_the_weighted_norm():
    config = random_configs(1)[0]
    J, V = mr_jacobian(config), RNG.normal(size=6)
    w = np.array([1.0] * 4 + [100.0] * 5)
    q = commanded_speeds(config, V, weights=w)
    np.testing.assert_allclose(J @ q, V, atol=1e-9)  # still exact
    Winv = np.diag(1 / w)
    expected = Winv @ J.T @ np.linalg.solve(J @ Winv @ J.T, V)
    np.testing.assert_allclose(q, expected, rtol=1e-8, atol=1e-10)


def test_null_motion_does_not_change_the_twist():
    config = random_configs(1)[0]
    V = RNG.normal(size=6)
    J = mr_jacobian(config)
    n = np.concatenate([np.zeros(4), RNG.normal(size=5)])
    q = commanded_speeds(config, V, null_motion=n)
    np.testing.assert_allclose(J @ q, V, atol=1e-9)
    assert np.linalg.norm(q - commanded_speeds(config, V)) > 1e-3


def test_next_state_odometry_matches_the_book_formula():
    for config in random_configs(100):
        u = RNG.uniform(-20, 20, size=9)
        out = next_state(config, u, 0.01, 25.0)
        Vb = yb.F @ (u[:4] * 0.01)
        # exact integral of a constant planar body twist, via MR's matrix exponential
        T = yb.chassis_pose(config[:3]) @ mr.MatrixExp6(mr.VecTose3([0, 0, Vb[0], Vb[1], Vb[2], 0]))
        np.testing.assert_allclose(out[1:3], T[:2, 3], atol=1e-12)
        assert abs(np.angle(np.exp(1j * (out[0] - np.arctan2(T[1, 0], T[0, 0]))))) < 1e-12


@pytest.mark.parametrize("theta", [0.0, 1e-9, 1e-5, 0.3, 2.0])
def test_so3_roundtrip(theta):
    axis = RNG.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = so3_exp(axis * theta)
    np.testing.assert_allclose(so3_log(R), axis * theta, atol=1e-12)


def test_vectorised_pose_and_odometry_match_the_scalar_ones():
    from youbot_capstone.next_state import odometry, odometry_many

    C = random_configs(100)
    np.testing.assert_allclose(yb.end_effector_poses(C), np.array([yb.end_effector_pose(c) for c in C]), atol=1e-14)
    d = RNG.normal(size=(100, 4))
    d[:10] = [1.0, 1.0, 1.0, 1.0]  # straight lines
    np.testing.assert_allclose(odometry_many(C[:, :3], d), np.array([odometry(c[:3], e) for c, e in zip(C, d)]),
                               atol=1e-14)
