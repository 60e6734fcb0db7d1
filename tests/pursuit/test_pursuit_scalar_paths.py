"""Scalar-arithmetic fast paths give the vectorised numpy forms' numbers to the last bit."""

import numpy as np
import pytest

from gutopt.geometry import ARENA, Box
from gutopt.pursuit.cb_scalar import cb_points_scalar
from gutopt.pursuit.tactics import (
    _AT_TARGET_RANGE,
    STATIC_SPEED,
    _cb_course,
    _los_speeds,
    constant_bearing_command,
)


def vectorised_cb_points(p, q, v, vp, box):
    """The vectorised form of ``constant_bearing_points`` (its pre-scalar body)."""
    _, _, rng, cross, along = _los_speeds(p, q, v)
    *_, px, py, ok = _cb_course(rng, cross, along, q, v, vp, box, STATIC_SPEED)
    return np.vstack((np.where(ok, px, q[0]), np.where(ok, py, q[1])))


def cases(seed, n):
    rng = np.random.default_rng(seed)
    for k in range(300):
        p = rng.uniform(-1.6, 1.6, (2, n))
        q = rng.uniform(-1.6, 1.6, (2, n))
        v = rng.normal(0.0, 0.15, (2, n))
        # edge cases: on the target, a static target, a target faster than the pursuer
        if k % 3 == 0:
            q[:, 0] = p[:, 0]
        if k % 3 == 1:
            v[:, n - 1] = 1e-4
        if k % 5 == 0:
            v[:, n - 1] *= 10.0
        yield p, q, v


@pytest.mark.parametrize("n", [1, 5, 19])
def test_cb_scalar_points_equal_the_vectorised_points_bit_for_bit(n):
    box = Box(-1.5, 1.5, -0.9, 0.9)
    fallbacks = intercepts = 0
    for p, q, v in cases(n, n):
        fast = cb_points_scalar(p, q, v, 0.126, box, STATIC_SPEED, _AT_TARGET_RANGE)
        slow = vectorised_cb_points(p, q, v, 0.126, box)
        assert fast.shape == slow.shape == (2, n) and fast.dtype == np.float64
        assert fast.tobytes() == slow.tobytes()
        on_target = (fast == q).all(axis=0)
        fallbacks += int(on_target.sum())
        intercepts += int((~on_target).sum())
    assert fallbacks and intercepts  # both branches were exercised


def test_cb_points_equal_the_full_commands_reference_points():
    for p, q, v in cases(7, 5):
        full = constant_bearing_command(p, q, v, 0.126, ARENA, STATIC_SPEED)
        fast = cb_points_scalar(p, q, v, 0.126, ARENA, STATIC_SPEED, _AT_TARGET_RANGE)
        assert fast.tobytes() == full.reference_points.tobytes()
