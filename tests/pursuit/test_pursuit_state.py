"""PursuitState validation."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt.geometry import Box
from gutopt.pursuit import PursuitState
from gutopt.pursuit.state import BOX_TOLERANCE

P = np.array([[-1.4, 0.0, 1.4], [-0.8, 0.8, -0.8], [0.0, 0.0, 0.0]])


def test_valid_snapshot_is_read_only_and_has_derived_quantities():
    s = PursuitState(P, [-0.5, 0.121, 0.0], [0.1, 0.0], 0.126, 0.12, time=2.0)
    assert s.n_pursuers == 3 and s.time == 2.0
    assert np.isclose(s.speed_ratio, 1.05)
    np.testing.assert_allclose(s.distances, np.hypot(*(P[:2] - [[-0.5], [0.121]])))
    with pytest.raises(ValueError):
        s.pursuers[0, 0] = 1.0  # read-only copy
    assert P[0, 0] == -1.4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pursuers": np.zeros((2, 3))}, r"pursuers must be .* shape \(3, N\), N >= 1, got shape"),
        ({"pursuers": np.zeros((3, 0))}, r"N >= 1, got shape \(3, 0\)"),
        ({"evader": [0.0, np.nan, 0.0]}, r"evader must be a finite array .*, got \[0.0, nan"),
        ({"evader_velocity": [0.1]}, "evader_velocity"),
        ({"pursuer_speed": 0.25}, "pursuer_speed"),
        ({"evader_speed": 0.0}, "evader_speed"),
        ({"time": -1.0}, "time"),
        ({"evader": [1.7, 0.0, 0.0]}, r"evader must be inside the box .*, got a position \[1.7"),
        ({"pursuers": [[2.0], [0.0], [0.0]]}, r"pursuers must be inside .*, got pursuers \[0\] at"),
        ({"box": (0, 1, 0, 1)}, r"box must be a gutopt.geometry.Box, got \(0, 1, 0, 1\)"),
    ],
)
def test_bad_snapshots_raise_naming_the_problem(kwargs, match):
    base = dict(
        pursuers=P,
        evader=[0.0, 0.0, 0.0],
        evader_velocity=[0.0, 0.0],
        pursuer_speed=0.126,
        evader_speed=0.12,
    )
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        PursuitState(**base)


def test_overshoot_up_to_the_tolerance_is_accepted_in_a_custom_box_and_beyond_it_refused():
    # BOX_TOLERANCE absorbs the overshoot of one Euler step at full speed (0.0066 m).
    box, tol = Box(0.0, 1.0, 0.0, 1.0), BOX_TOLERANCE
    speeds = {"pursuer_speed": 0.1, "evader_speed": 0.1, "box": box}
    s = PursuitState([[1.0 + tol], [0.5], [0.0]], [0.5, -tol, 0.0], [0.0, 0.0], **speeds)
    assert s.pursuers[0, 0] == 1.0 + tol and s.evader[1] == -tol and s.box is box
    np.testing.assert_allclose(s.distances, [np.hypot(0.5 + tol, 0.5 + tol)])
    with pytest.raises(ValueError, match=r"got pursuers \[0\] at \[\[1.02"):
        PursuitState([[1.0 + tol + 1e-9], [0.5], [0.0]], [0.5, 0.5, 0.0], [0.0, 0.0], **speeds)
    with pytest.raises(ValueError, match=r"evader must be inside the box \[0.0, 1.0, 0.0, 1.0\]"):
        PursuitState([[0.5], [0.5], [0.0]], [0.5, -tol - 1e-9, 0.0], [0.0, 0.0], **speeds)
