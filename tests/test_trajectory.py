"""Structure of the eight-segment reference (Milestone 2)."""

import math

import numpy as np
import pytest

from youbot_capstone.grasps import choose_symmetric, grasp_transforms
from youbot_capstone.lie import rotation_angle, se3_inv
from youbot_capstone.trajectory_generator import plan_segments, rows_to_transforms, segment_steps, trajectory_generator
from youbot_capstone.youbot import GRIPPER_LINES, cube_pose

TSE0 = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]], dtype=float)
TSC0 = cube_pose([1.0, 0.0, 0.0])
TSC1 = cube_pose([0.0, -1.0, -math.pi / 2])
GRASP, STANDOFF = grasp_transforms(math.radians(165), 0.10)


def generate(k=1, **kw):
    return trajectory_generator(TSE0, TSC0, TSC1, GRASP, STANDOFF, k, **kw)


def test_first_and_last_rows():
    rows = generate()
    T = rows_to_transforms(rows)
    np.testing.assert_allclose(T[0], TSE0, atol=1e-15)
    np.testing.assert_allclose(T[-1], TSC1 @ STANDOFF, atol=1e-12)
    assert rows[0, 12] == 0 and rows[-1, 12] == 0


@pytest.mark.parametrize("k", [1, 2, 3])
def test_gripper_holds_are_63k_identical_rows(k):
    rows = generate(k)
    changes = np.flatnonzero(np.diff(rows[:, 12])) + 1
    assert list(rows[changes, 12]) == [1, 0]  # close once, open once
    for c in changes:
        hold = rows[c : c + GRIPPER_LINES * k]
        assert np.all(hold == hold[0])  # pose and gripper identical
        np.testing.assert_array_equal(rows[c - 1, :12], hold[0, :12])  # the pose before the change too
        assert not np.array_equal(rows[c + GRIPPER_LINES * k, :12], hold[0, :12])  # then it moves


def test_k2_doubles_the_rows():
    n1, n2 = len(generate(1)), len(generate(2))
    assert n2 - 1 == 2 * (n1 - 1)


def test_rows_are_rigid_transforms():
    T = rows_to_transforms(generate())
    R = T[:, :3, :3]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_segments_pass_through_the_grasp_and_place_poses():
    segments = plan_segments(TSE0, TSC0, TSC1, GRASP, STANDOFF)
    assert len(segments) == 8
    np.testing.assert_allclose(segments[1].end, TSC0 @ GRASP, atol=1e-15)
    np.testing.assert_allclose(segments[5].end, TSC1 @ GRASP, atol=1e-15)
    for a, b in zip(segments, segments[1:]):
        np.testing.assert_array_equal(a.end, b.start)
    # standoff segments are straight vertical moves
    for i in (1, 3, 5, 7):
        d = segments[i].end[:3, 3] - segments[i].start[:3, 3]
        np.testing.assert_allclose(d[:2], 0.0, atol=1e-12)
        np.testing.assert_allclose(abs(d[2]), 0.10, atol=1e-12)


@pytest.mark.parametrize("method, scaling", [("cartesian", 5), ("cartesian", 3), ("screw", 5)])
def test_durations_respect_the_stated_speeds(method, scaling):
    v_max, w_max = 0.2, 0.4
    rows = generate(1, max_linear_speed=v_max, max_angular_speed=w_max, method=method, time_scaling=scaling)
    T = rows_to_transforms(rows)
    dt = 0.01
    rel = np.einsum("nij,njk->nik", np.array([se3_inv(t) for t in T[:-1]]), T[1:])
    w = np.array([rotation_angle(r[:3, :3]) for r in rel]) / dt
    if method == "cartesian":
        v = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1) / dt
    else:  # body-frame speed of the origin
        v = np.linalg.norm(rel[:, :3, 3], axis=1) / dt
    assert v.max() <= v_max * 1.001
    assert w.max() <= w_max * 1.001
    assert v.max() >= 0.95 * v_max or w.max() >= 0.95 * w_max  # the limits are what set the time


def test_segment_steps_example():
    T1 = np.eye(4)
    T1[0, 3] = 0.3
    assert segment_steps(np.eye(4), T1, 0.25, 0.5) == 225  # 0.3 m at 0.25 m/s peak, quintic: 1.875 · 1.2 s
    assert segment_steps(np.eye(4), T1, 0.25, 0.5, time_scaling=3) == 180  # cubic: 1.5 · 1.2 s
    T1[0, 3] = 0.01
    assert segment_steps(np.eye(4), T1) == 100  # never shorter than 1 s


def test_symmetric_grasp_choice_is_least_rotation():
    for theta in np.linspace(-math.pi, math.pi, 17):
        Tsc = cube_pose([1.0, 0.0, theta])
        chosen, j = choose_symmetric(TSE0, Tsc, GRASP)
        angles = []
        for jj in range(4):
            Rz = np.eye(4)
            c, s = math.cos(jj * math.pi / 2), math.sin(jj * math.pi / 2)
            Rz[:2, :2] = [[c, -s], [s, c]]
            angles.append(rotation_angle(TSE0[:3, :3].T @ (Tsc @ Rz @ GRASP)[:3, :3]))
        assert rotation_angle(TSE0[:3, :3].T @ (chosen @ GRASP)[:3, :3]) <= min(angles) + 1e-12
        # the chosen frame is the same physical cube
        np.testing.assert_allclose(chosen[:3, 3], Tsc[:3, 3])


def test_bad_k_is_refused():
    with pytest.raises(ValueError, match="k must be a positive integer"):
        generate(0)
    with pytest.raises(ValueError, match="k must be a positive integer"):
        generate(1.5)
