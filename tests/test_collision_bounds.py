"""The capsule model's fast paths give the figures of the plain one, to the last bit."""

import numpy as np
import pytest

from youbot_capstone import collision
from youbot_capstone.collision import RADII, arm_segments, clearances, lowest_clearance, min_clearance

RNG = np.random.default_rng(20261214)
#: J1..J5 well beyond the youBot's limits, so the walks also fold the arm into the chassis
WIDE = (np.array([-2.9, -1.1, -2.6, -1.8, -2.9]), np.array([2.9, 1.5, 2.5, 1.7, 2.9]))


def _walk(n: int, step: float) -> np.ndarray:
    start = RNG.uniform(*WIDE)
    return np.round(start + np.cumsum(RNG.normal(0.0, step, (n, 5)), axis=0), 8)


def _plain_clearances(theta: np.ndarray) -> dict[str, np.ndarray]:
    """The model written the obvious way (numpy norms on (N, S, 3) points), to compare with."""
    seg = arm_segments(theta)
    s = np.linspace(0.0, 1.0, 8)
    lo, hi = collision.CHASSIS_BOX
    out = {}
    a2, b2 = seg["link2"]
    for name, (a, b) in seg.items():
        pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
        gap = 0.5 * np.linalg.norm(b - a, axis=1) / 7
        box = np.linalg.norm(np.maximum(np.maximum(lo - pts, pts - hi), 0.0), axis=-1)
        out[f"{name}-chassis"] = box.min(axis=1) - RADII[name] - gap
        if name in ("link4", "fingers"):
            radial = np.hypot(pts[..., 0] - collision.ARM_BASE_X, pts[..., 1])
            dz = np.maximum(np.maximum(collision.ARM_BASE_Z - pts[..., 2],
                                       pts[..., 2] - collision.ARM_BASE_Z - collision.J2_HEIGHT), 0.0)
            column = np.hypot(np.maximum(radial - collision.COLUMN_RADIUS, 0.0), dz)
            out[f"{name}-column"] = column.min(axis=1) - RADII[name] - gap
            ab = (b2 - a2)[:, None, :]
            t = np.clip(np.sum((pts - a2[:, None, :]) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
            link = np.linalg.norm(pts - (a2[:, None, :] + t[..., None] * ab), axis=-1)
            out[f"{name}-link2"] = link.min(axis=1) - RADII[name] - RADII["link2"] - gap
    return out


def test_clearances_are_the_plain_model():
    theta = _walk(3000, 0.05)
    fast, plain = clearances(theta), _plain_clearances(theta)
    assert sorted(fast) == sorted(plain)
    for key in plain:
        np.testing.assert_allclose(fast[key], plain[key], rtol=0, atol=1e-15, err_msg=key)


@pytest.mark.parametrize("step", [0.0005, 0.005, 0.03, 0.3])
def test_lowest_clearance_is_the_minimum_to_the_last_bit(step):
    """Random walks slow and fast through the whole joint box, with and without collisions."""
    seen_collision = seen_free = False
    for _ in range(40):
        theta = _walk(int(RNG.integers(20, 2500)), step)
        full = min_clearance(theta)
        assert lowest_clearance(theta) == full.min()  # the same float, not a close one
        seen_collision |= bool(full.min() < 0.0)
        seen_free |= bool(full.min() > 0.0)
    assert seen_collision and (seen_free or step > 0.1)  # fast walks through the whole box always collide


def test_lowest_clearance_of_a_still_arm_and_of_one_line():
    theta = np.tile([0.1, -0.4, -1.0, -0.9, 0.2], (500, 1))
    assert lowest_clearance(theta) == min_clearance(theta).min()
    assert lowest_clearance(theta[:1]) == min_clearance(theta[:1])[0]


def test_a_line_that_is_not_finite_makes_the_lowest_clearance_nan_as_before():
    theta = _walk(400, 0.001)
    theta[123, 1] = np.nan
    assert np.isnan(min_clearance(theta).min()) and np.isnan(lowest_clearance(theta))


def test_the_reach_bounds_every_point_s_motion():
    """The Lipschitz constants: no axis point moves more than Σ R_k |Δθ_k| (sampled)."""
    a = RNG.uniform(*WIDE, (20000, 5))
    b = a + RNG.normal(0.0, 0.02, a.shape)
    pa, pb = collision._axis_points(a), collision._axis_points(b)
    moved = np.sqrt(sum((cb - ca) ** 2 for ca, cb in zip(pa, pb))).max(axis=1)
    bound = np.abs(b[:, :4] - a[:, :4]) @ collision._REACH
    assert np.all(moved <= bound)
