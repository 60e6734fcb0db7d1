"""The drop-in factories carry each Robotarium version's rows and defaults, solved exactly."""

from __future__ import annotations

import inspect

import numpy as np

from safety import UnicycleBarrier, projection_points, si_to_uni, uni_to_si
from safety import robotarium as rb
from tests.safety._reference import (
    ARENA,
    max_violation,
    prescale,
    random_nominal,
    random_points,
    reference_solve,
    robotarium_rows,
)


def test_signatures_match_the_robotarium():
    def defaults(f):
        return {
            k: (v.default.tolist() if isinstance(v.default, np.ndarray) else v.default)
            for k, v in inspect.signature(f).parameters.items()
        }

    assert defaults(rb.create_single_integrator_barrier_certificate_with_boundary) == {
        "barrier_gain": 100,
        "safety_radius": 0.17,
        "magnitude_limit": 0.2,
        "boundary_points": [-1.6, 1.6, -1.0, 1.0],
    }
    assert defaults(rb.create_unicycle_barrier_certificate_with_boundary) == {
        "barrier_gain": 100,
        "safety_radius": 0.12,
        "projection_distance": 0.05,
        "magnitude_limit": 0.2,
        "boundary_points": [-1.6, 1.6, -1.0, 1.0],
    }
    assert defaults(rb.create_si_barrier_certificate_with_boundary) == {
        "safety_radius": 0.15,
        "barrier_gain": 100.0,
        "magnitude_limit": 0.2,
        "boundary_points": None,
    }
    assert defaults(rb.create_uni_barrier_certificate_with_boundary) == {
        "safety_radius": 0.12,
        "barrier_gain": 150.0,
        "projection_distance": 0.03,
        "velocity_magnitude_limit": 0.2,
        "boundary_points": None,
    }


def _si_case(f, ds, gamma, box, octagon, seed):
    rng = np.random.default_rng(seed)
    for k in range(8):
        pts = random_points(rng, 8, ds, "cluster" if k % 2 else "spread", box=ARENA)
        dx = random_nominal(rng, pts, speed=0.35)
        out = f(dx, pts)
        limits = np.full(8, 0.2)
        A, b = robotarium_rows(pts, ds, gamma, box, limits if octagon else None)
        ref = reference_solve(dx if octagon else prescale(dx, limits), A, b)
        assert max_violation(A, b, out) <= 1e-6
        assert np.abs(out - ref).max() <= 1e-4


def test_v1_single_integrator_is_exact():
    f = rb.create_single_integrator_barrier_certificate_with_boundary()
    _si_case(f, 0.17, 100.0, ARENA, False, 1)


def test_v2_single_integrator_is_exact_with_its_larger_box():
    f = rb.create_si_barrier_certificate_with_boundary()
    assert f.settings.boundary == (-1.7, 1.7, -1.1, 1.1)
    _si_case(f, 0.15, 100.0, (-1.7, 1.7, -1.1, 1.1), True, 2)


def _uni_case(f, ds_points, gamma, d, octagon, max_angular_speed, seed):
    rng = np.random.default_rng(seed)
    for k in range(8):
        pts = random_points(rng, 6, ds_points, "cluster" if k % 2 else "spread")
        th = rng.uniform(-np.pi, np.pi, 6)
        poses = np.vstack([pts - d * np.vstack([np.cos(th), np.sin(th)]), th])
        dxu = np.vstack([rng.uniform(-0.2, 0.2, 6), rng.uniform(-2, 2, 6)])
        out = f(dxu, poses)
        p = projection_points(poses, d)
        dxi = uni_to_si(dxu, poses, d)
        limits = np.full(6, 0.2)
        A, b = robotarium_rows(p, ds_points, gamma, ARENA, limits if octagon else None)
        ref_si = reference_solve(dxi if octagon else prescale(dxi, limits), A, b)
        ref = si_to_uni(ref_si, poses, d, max_angular_speed)
        assert np.abs(out - ref).max() <= 1e-3  # omega = point velocity / d amplifies 1/d


def test_v1_unicycle_uses_ds_plus_d_and_clips_omega():
    f = rb.create_unicycle_barrier_certificate_with_boundary()
    assert isinstance(f, UnicycleBarrier)
    assert np.isclose(f.settings.safety_radius, 0.12 + 0.05)
    assert f.max_angular_speed == np.pi
    _uni_case(f, 0.17, 100.0, 0.05, False, np.pi, 3)


def test_v2_unicycle_uses_ds_plus_2d_and_the_octagon():
    f = rb.create_uni_barrier_certificate_with_boundary()
    assert np.isclose(f.settings.safety_radius, 0.12 + 2 * 0.03)
    assert f.settings.speed_limit == "octagon" and f.settings.barrier_gain == 150.0
    _uni_case(f, 0.18, 150.0, 0.03, True, None, 4)


def test_lone_robot_is_protected_unlike_the_robotarium():
    f = rb.create_uni_barrier_certificate_with_boundary()
    pose = np.array([[1.5], [0.0], [0.0]])
    out = f(np.array([[0.2], [0.0]]), pose)
    assert out[0, 0] < 0.2
