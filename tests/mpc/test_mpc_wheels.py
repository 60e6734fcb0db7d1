"""The MPC's wheel model: the same as the safety filter's, and optional."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import safety
from mpc import MPCSettings, UnicycleMPC, WheelLimits
from mpc.models import UnicycleModel
from tests.mpc._mpc_plant import BASE_LENGTH, MAX_WHEEL_SPEED, WHEEL_RADIUS, wheel_speeds


def test_wheel_limits_have_the_fields_defaults_and_reach_of_the_safety_filters():
    ours, theirs = dataclasses.fields(WheelLimits), dataclasses.fields(safety.WheelLimits)
    assert [(f.name, f.default) for f in ours] == [(f.name, f.default) for f in theirs]
    # ... and those defaults are the Robotarium's robot (the test plant's numbers)
    assert (WheelLimits().wheel_radius, WheelLimits().base_length) == (WHEEL_RADIUS, BASE_LENGTH)
    assert WheelLimits().max_wheel_speed == MAX_WHEEL_SPEED
    custom = {"wheel_radius": 0.02, "base_length": 0.105, "max_wheel_speed": 10.0}
    for wheels in ({}, custom):
        a, b = WheelLimits(**wheels), safety.WheelLimits(**wheels)
        assert a.max_linear_speed == b.max_linear_speed
        assert a.max_angular_speed == b.max_angular_speed


def test_wheel_rows_bound_the_plan_and_none_removes_them():
    goal = [0.0, 0.6]  # to the left: the plan turns while it drives
    state = np.zeros(3)
    limited = UnicycleMPC(MPCSettings(horizon=10)).solve(state, goal)
    free = UnicycleMPC(MPCSettings(horizon=10, wheel_limits=None)).solve(state, goal)
    assert UnicycleModel(MPCSettings(wheel_limits=None)).constraint_matrix().shape == (0, 2)
    worst = [np.abs(wheel_speeds(u)).max() for u in (*limited.inputs.T, *free.inputs.T)]
    assert max(worst[:10]) <= MAX_WHEEL_SPEED  # every planned input is executable
    assert max(worst[10:]) > MAX_WHEEL_SPEED + 1.0  # without the rows the plan asks for more
    assert np.abs(free.inputs[0]).max() <= 0.2 + 1e-9  # the box alone still holds


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"wheel_radius": 0.0}, r"WheelLimits\.wheel_radius must be a finite number > 0"),
        ({"base_length": float("nan")}, r"WheelLimits\.base_length"),
        ({"max_wheel_speed": "12.5"}, r"WheelLimits\.max_wheel_speed"),
    ],
)
def test_bad_wheel_fields_name_themselves(kwargs, message):
    with pytest.raises(ValueError, match=message):
        WheelLimits(**kwargs)


def test_wheel_limits_must_be_a_wheel_model_or_none():
    with pytest.raises(ValueError, match=r"MPCSettings\.wheel_limits must be a WheelLimits"):
        MPCSettings(wheel_limits=True)
    with pytest.raises(ValueError, match=r"MPCSettings\.wheel_limits must be a WheelLimits"):
        MPCSettings(wheel_limits=safety.WheelLimits())  # the other package's twin
