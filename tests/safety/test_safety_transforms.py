"""si <-> uni maps through the projection point."""

from __future__ import annotations

import numpy as np
import pytest

from safety import projection_points, si_to_uni, uni_to_si


@pytest.fixture
def poses():
    rng = np.random.default_rng(2)
    return np.vstack([rng.uniform(-1, 1, (2, 9)), rng.uniform(-np.pi, np.pi, 9)])


def test_round_trip_is_identity(poses):
    rng = np.random.default_rng(3)
    dxu = rng.normal(size=(2, 9))
    assert np.allclose(si_to_uni(uni_to_si(dxu, poses, 0.03), poses, 0.03), dxu)
    dxi = rng.normal(size=(2, 9))
    assert np.allclose(uni_to_si(si_to_uni(dxi, poses, 0.05), poses, 0.05), dxi)


def test_uni_to_si_is_the_projection_point_velocity(poses):
    # finite difference of p(x, y, th) along the unicycle vector field
    rng = np.random.default_rng(4)
    dxu = rng.normal(size=(2, 9))
    h, d = 1e-7, 0.04
    th = poses[2]
    xdot = np.vstack([dxu[0] * np.cos(th), dxu[0] * np.sin(th), dxu[1]])
    fd = (projection_points(poses + h * xdot, d) - projection_points(poses - h * xdot, d)) / (2 * h)
    assert np.allclose(uni_to_si(dxu, poses, d), fd, atol=1e-6)


def test_linear_speed_is_bounded_by_the_point_speed(poses):
    rng = np.random.default_rng(5)
    dxi = rng.normal(size=(2, 9))
    v = si_to_uni(dxi, poses, 0.03)[0]
    assert np.all(np.abs(v) <= np.linalg.norm(dxi, axis=0) + 1e-12)


def test_projection_point_geometry():
    poses = np.array([[1.0, 0.0], [2.0, 0.0], [0.0, np.pi / 2]])
    assert np.allclose(projection_points(poses, 0.1), [[1.1, 0.0], [2.0, 0.1]])


def test_max_angular_speed_clips_omega():
    poses = np.zeros((3, 1))
    out = si_to_uni(np.array([[0.0], [0.2]]), poses, 0.03, max_angular_speed=np.pi)
    assert np.isclose(out[1, 0], np.pi) and np.isclose(out[0, 0], 0.0)
    assert np.isclose(si_to_uni(np.array([[0.0], [0.2]]), poses, 0.03)[1, 0], 0.2 / 0.03)


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: si_to_uni(np.zeros((2, 2)), np.zeros((3, 3)), 0.03),
            "dxi and poses must have one column per robot",
        ),
        (lambda: si_to_uni(np.zeros((2, 2)), np.zeros((3, 2)), 0.0), "projection_distance"),
        (lambda: uni_to_si(np.zeros((2, 2)), np.zeros((2, 2)), 0.03), "poses must be a 3xN"),
        (lambda: projection_points(np.full((3, 1), np.nan), 0.03), "poses must be finite"),
        (lambda: si_to_uni(np.zeros((2, 1)), np.zeros((3, 1)), 0.03, -1.0), "max_angular_speed"),
    ],
)
def test_invalid_arguments(call, message):
    with pytest.raises(ValueError, match=message):
        call()
