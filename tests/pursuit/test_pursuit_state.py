"""PursuitState validation."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt.geometry import Box
from gutopt.pursuit import PursuitState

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
        ({"pursuers": np.zeros((2, 3))}, "pursuers must have shape"),
        ({"pursuers": np.zeros((3, 0))}, "at least one"),
        ({"evader": [0.0, np.nan, 0.0]}, "evader must be finite"),
        ({"evader_velocity": [0.1]}, "evader_velocity"),
        ({"pursuer_speed": 0.25}, "pursuer_speed"),
        ({"evader_speed": 0.0}, "evader_speed"),
        ({"time": -1.0}, "time"),
        ({"evader": [1.7, 0.0, 0.0]}, "evader at"),
        ({"pursuers": [[2.0], [0.0], [0.0]]}, r"pursuers \[0\] lie outside"),
        ({"box": (0, 1, 0, 1)}, "Box"),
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


def test_small_overshoot_is_tolerated_in_a_custom_box():
    box = Box(0.0, 1.0, 0.0, 1.0)
    PursuitState([[1.01], [0.5], [0.0]], [0.5, 0.5, 0.0], [0.0, 0.0], 0.1, 0.1, box=box)
