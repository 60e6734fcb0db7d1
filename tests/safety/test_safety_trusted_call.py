"""``UnicycleBarrier.trusted_call``: the validating call's answers bit for bit, no checks.

Two barriers built alike are driven along the same closed-loop-like walk (robots drifting,
nominals now inside and now far outside the rows, so every shortcut path and OSQP answer):
one through ``__call__``, the other through ``trusted_call``; every answer, the report's
path and the fallback flag agree to the last bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from safety import SolverSettings, UnicycleBarrier, WheelLimits

LIMITS = np.array([0.126, 0.126, 0.126, 0.126, 0.126, 0.12])  # 5 pursuers, the evader [m/s]


def _barrier(active_set):
    settings = SolverSettings(active_set=active_set)
    return UnicycleBarrier(max_speed=LIMITS, wheel_limits=WheelLimits(), solver_settings=settings)


def _walk(seed, steps=300):
    rng = np.random.default_rng(seed)
    poses = np.vstack(
        (rng.uniform(-1.2, 1.2, 6), rng.uniform(-0.7, 0.7, 6), rng.uniform(-np.pi, np.pi, 6))
    )
    for k in range(steps):
        scale = 0.02 if k % 3 == 0 else 0.3  # nominals feasible, and far beyond the rows
        dxu = np.vstack((rng.normal(0.0, scale, 6), rng.normal(0.0, 10 * scale, 6)))
        if k % 50 == 7:  # two robots almost on each other: pair rows bind
            poses[:2, 1] = poses[:2, 0] + 0.13
        yield dxu, poses.copy()
        poses[:2] += rng.normal(0.0, 0.01, (2, 6))
        poses[:2] = np.clip(poses[:2], [[-1.5], [-0.9]], [[1.5], [0.9]])
        poses[2] += rng.normal(0.0, 0.2, 6)


@pytest.mark.parametrize("active_set", [True, False])
def test_trusted_call_equals_the_validating_call_bit_for_bit(active_set):
    slow, fast = _barrier(active_set), _barrier(active_set)
    paths = set()
    for dxu, poses in _walk(3):
        a = slow(dxu, poses)
        b = fast.trusted_call(dxu, poses)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
        assert slow.last_fallback_used == fast.last_fallback_used
        paths.add(slow.last_report.shortcut)
        assert fast.last_report.shortcut == slow.last_report.shortcut
    if active_set:  # the nominal, the previous active set and a new guess were all taken
        assert {"nominal", "active set"} <= paths and len(paths) >= 3


def test_trusted_call_leaves_a_subclass_call_to_the_subclass():
    class Scaled(UnicycleBarrier):
        def __call__(self, dxu, x, obstacles=None):
            return 0.5 * super().__call__(dxu, x, obstacles)

    plain = _barrier(True)
    scaled = Scaled(
        max_speed=LIMITS,
        wheel_limits=WheelLimits(),
        solver_settings=SolverSettings(active_set=True),
    )
    dxu, poses = next(_walk(4))
    assert scaled.trusted_call(dxu, poses).tobytes() == (0.5 * plain(dxu, poses)).tobytes()


def test_trusted_call_with_the_callers_headings_equals_the_call():
    slow, fast = _barrier(True), _barrier(True)
    for dxu, poses in _walk(5, steps=120):
        heading = np.vstack((np.cos(poses[2]), np.sin(poses[2])))
        before = heading.copy()
        a = slow(dxu, poses)
        b = fast.trusted_call(dxu, poses, heading)
        assert a.tobytes() == b.tobytes()
        assert heading.tobytes() == before.tobytes()  # read, not written
