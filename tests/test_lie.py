"""Regressions for the logarithm at and near a half-turn (where modern_robotics 1.1.1 fails)."""

import numpy as np
import pytest

from youbot_capstone.feedback_control import feedback_control
from youbot_capstone.lie import rotation_angle, se3_exp, se3_log, so3_exp, so3_log

RNG = np.random.default_rng(7)
AXES = [a / np.linalg.norm(a) for a in RNG.normal(size=(25, 3))] + [np.eye(3)[i] for i in range(3)]


@pytest.mark.parametrize("theta", [np.pi, np.pi - 1e-7, np.pi - 1e-12, np.pi - 1e-4])
def test_log_at_half_turn(theta):
    for axis in AXES:
        R = so3_exp(axis * theta)
        w = so3_log(R)
        assert np.all(np.isfinite(w))
        np.testing.assert_allclose(np.linalg.norm(w), theta, atol=1e-9)
        np.testing.assert_allclose(so3_exp(w), R, atol=1e-12)
        if theta < np.pi - 1e-9:  # away from exactly π the axis (with its sign) is unique
            np.testing.assert_allclose(w, axis * theta, atol=1e-8)
        else:  # at π the axis is unique up to sign
            assert min(np.linalg.norm(w - axis * theta), np.linalg.norm(w + axis * theta)) < 1e-6


@pytest.mark.parametrize("theta", [np.pi, np.pi - 1e-7])
def test_se3_log_at_half_turn_round_trips(theta):
    for axis in AXES:
        V = np.concatenate([axis * theta, RNG.normal(size=3)])
        T = se3_exp(V)
        L = se3_log(T)
        np.testing.assert_allclose(se3_exp(L), T, atol=1e-10)


def test_rotation_angle_is_accurate_at_zero_and_pi():
    assert rotation_angle(np.eye(3)) == 0.0
    assert abs(rotation_angle(so3_exp([0, 0, 1e-9])) - 1e-9) < 1e-15
    assert abs(rotation_angle(so3_exp([0, np.pi - 1e-9, 0])) - (np.pi - 1e-9)) < 1e-12


def test_feedback_at_half_turn_error_is_finite_and_turns_the_right_amount():
    Xd = np.eye(4)
    for axis in AXES[:5]:
        X = se3_exp(np.concatenate([axis * np.pi, [0.1, 0.2, 0.3]]))
        fb = feedback_control(X, Xd, Xd, np.eye(6), 0.0, 0.01)
        assert np.all(np.isfinite(fb.V))
        np.testing.assert_allclose(np.linalg.norm(fb.Xerr[:3]), np.pi, atol=1e-9)
        np.testing.assert_allclose(X @ se3_exp(fb.Xerr), Xd, atol=1e-9)
