"""Every test value on the course's project page (Milestones 1-3)."""

import numpy as np
import pytest

from youbot_capstone import commanded_speeds, end_effector_pose
from youbot_capstone.feedback_control import feedback_control
from youbot_capstone.next_state import next_state

# Milestone 3 test inputs, from the course page.
XD = np.array([[0, 0, 1, 0.5], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]], dtype=float)
XD_NEXT = np.array([[0, 0, 1, 0.6], [0, 1, 0, 0], [-1, 0, 0, 0.3], [0, 0, 0, 1]], dtype=float)
X_PAGE = np.array([[0.170, 0, 0.985, 0.387], [0, 1, 0, 0], [-0.985, 0, 0.170, 0.570], [0, 0, 0, 1]])
# The robot configuration drawn in the page's figure: chassis at the origin, θ = (0, 0, 0.2, -1.6, 0).
CONFIG = np.array([0, 0, 0, 0, 0, 0.2, -1.6, 0, 0, 0, 0, 0], dtype=float)


def drive(u, max_speed, seconds=1.0, dt=0.01):
    config = np.zeros(12)
    controls = np.concatenate([u, [0.1, -0.2, 0.3, -0.4, 0.5]])
    for _ in range(round(seconds / dt)):
        config = next_state(config, controls, dt, max_speed)
    return config


@pytest.mark.parametrize(
    "u, expected",
    [
        ((10, 10, 10, 10), (0.0, 0.475, 0.0)),  # forward along x_b
        ((-10, 10, -10, 10), (0.0, 0.0, 0.475)),  # sideways along y_b
        ((-10, 10, 10, -10), (1.234, 0.0, 0.0)),  # spin counter-clockwise
    ],
)
def test_next_state_sample_controls(u, expected):
    config = drive(np.array(u, float), max_speed=100.0)
    np.testing.assert_allclose(config[0:3], expected, atol=5e-4)  # the page gives 3 decimals
    np.testing.assert_allclose(config[8:12], np.array(u) * 1.0, atol=1e-12)  # wheels: u · 1 s
    np.testing.assert_allclose(config[3:8], [0.1, -0.2, 0.3, -0.4, 0.5], atol=1e-12)


@pytest.mark.parametrize("u", [(10, 10, 10, 10), (-10, 10, -10, 10), (-10, 10, 10, -10)])
def test_next_state_speed_limit_halves_the_motion(u):
    free = drive(np.array(u, float), max_speed=100.0)
    limited = drive(np.array(u, float), max_speed=5.0)
    np.testing.assert_allclose(limited[0:3], free[0:3] / 2, atol=1e-12)
    np.testing.assert_allclose(limited[8:12], np.sign(u) * 5.0, atol=1e-12)


def test_next_state_per_entry_limits():
    limits = [1, 2, 3, 4, 0.1, 0.2, 0.3, 0.4, 0.5]
    out = next_state(np.zeros(12), [10] * 9, 1.0, limits)
    np.testing.assert_allclose(out[8:12], [1, 2, 3, 4])
    np.testing.assert_allclose(out[3:8], [0.1, 0.2, 0.3, 0.4, 0.5])


def test_page_configuration_gives_page_X():
    np.testing.assert_allclose(end_effector_pose(CONFIG), X_PAGE, atol=5e-4)


# The page prints X to 3 decimals ("calculated from the robot configuration given above"); its
# results are those of the exact X of that configuration.
X = end_effector_pose(CONFIG)


def test_feedforward_only():
    fb = feedback_control(X, XD, XD_NEXT, np.zeros((6, 6)), np.zeros((6, 6)), 0.01)
    np.testing.assert_allclose(fb.V, [0, 0, 0, 21.409, 0, 6.455], atol=5e-4)
    np.testing.assert_allclose(fb.Xerr, [0, 0.171, 0, 0.080, 0, 0.107], atol=5e-4)
    np.testing.assert_allclose(fb.integral, fb.Xerr * 0.01, atol=1e-15)


def test_feedforward_plus_p_and_speeds():
    fb = feedback_control(X, XD, XD_NEXT, np.eye(6), np.zeros((6, 6)), 0.01)
    np.testing.assert_allclose(fb.V, [0, 0.171, 0, 21.488, 0, 6.562], atol=5e-4)
    speeds = commanded_speeds(CONFIG, fb.V)
    np.testing.assert_allclose(speeds, [157.5, 157.5, 157.5, 157.5, 0, -654.3, 1400.9, -746.8, 0], atol=0.05)


def test_gains_as_scalar_vector_or_matrix_agree():
    a = feedback_control(X, XD, XD_NEXT, 1.0, 0.5, 0.01, np.ones(6))
    b = feedback_control(X, XD, XD_NEXT, np.ones(6), np.full(6, 0.5), 0.01, np.ones(6))
    c = feedback_control(X, XD, XD_NEXT, np.eye(6), 0.5 * np.eye(6), 0.01, np.ones(6))
    for x, y in ((a, b), (a, c)):
        np.testing.assert_allclose(x.V, y.V, atol=1e-14)
        np.testing.assert_allclose(x.integral, y.integral, atol=1e-14)


def test_integral_includes_this_step_and_is_pure():
    prior = np.array([0.1, -0.2, 0.3, 0.0, 0.05, -0.05])
    before = prior.copy()
    fb = feedback_control(X, XD, XD_NEXT, 0.0, np.eye(6), 0.01, prior)
    np.testing.assert_allclose(fb.integral, prior + fb.Xerr * 0.01, atol=1e-15)
    np.testing.assert_array_equal(prior, before)  # the input was not modified
    ff = feedback_control(X, XD, XD_NEXT, 0.0, 0.0, 0.01).V
    np.testing.assert_allclose(fb.V, ff + fb.integral, atol=1e-12)
