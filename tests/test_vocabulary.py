"""One robot vocabulary: the three packages' constants agree, with rps V2.0.0 and with physics."""

from __future__ import annotations

import dataclasses
import importlib
import math

import pytest

from gutopt import constants
from gutopt.geometry import ARENA
from tests._rps import load_rps, v2_copy

#: Constants only a stand-alone package needs (not a quantity gutopt has under another name).
PACKAGE_ONLY = {"safety": {"V1_BASE_LENGTH", "ARENA"}, "mpc": set()}


def _public_constants(module) -> dict[str, float]:
    return {k: v for k, v in vars(module).items() if k.isupper() and not k.startswith("_")}


@pytest.mark.parametrize("package", ["mpc", "safety"])
def test_stand_alone_packages_keep_the_same_constants_under_the_same_names(package):
    theirs = _public_constants(importlib.import_module(f"{package}.constants"))
    ours = _public_constants(constants)
    # Every constant of mpc/safety is gutopt's, under the same name, with the same value.
    assert set(theirs) - set(ours) == PACKAGE_ONLY[package]
    for name in set(theirs) & set(ours):
        assert theirs[name] == ours[name], (package, name)
    if "ARENA" in theirs:  # gutopt's is the Box gutopt.geometry.ARENA
        box = ARENA
        assert theirs["ARENA"] == (box.xmin, box.xmax, box.ymin, box.ymax)
    # ... and each holds the robot limits it applies.
    assert {"MAX_LINEAR_SPEED", "MAX_WHEEL_SPEED", "WHEEL_RADIUS", "BASE_LENGTH"} <= set(theirs)


def test_wheel_models_of_mpc_and_safety_have_the_same_fields_and_defaults():
    import mpc
    import safety

    ours, theirs = mpc.WheelLimits(), safety.WheelLimits()
    names = [f.name for f in dataclasses.fields(theirs)]
    assert [f.name for f in dataclasses.fields(ours)] == names
    assert dataclasses.asdict(ours) == dataclasses.asdict(theirs)


def test_constants_are_the_robots_physics():
    r, base = constants.WHEEL_RADIUS, constants.BASE_LENGTH
    assert math.isclose(constants.MAX_WHEEL_SPEED, 12.5)
    assert math.isclose(constants.MAX_WHEEL_SPEED * r, constants.MAX_LINEAR_SPEED)
    # Both wheels at +-phi_max turn the robot on the spot at the angular speed limit.
    assert math.isclose(2 * r * constants.MAX_WHEEL_SPEED / base, constants.MAX_ANGULAR_SPEED)
    assert math.isclose(constants.MAX_ANGULAR_SPEED, 2 * 0.2 / 0.11)


def test_constants_are_rps_v2s(tmp_path):
    rps = load_rps(v2_copy(tmp_path), "robotarium_abc")["robotarium_abc"].ARobotarium
    assert rps.TIME_STEP == constants.DT
    assert rps.MAX_LINEAR_VELOCITY == constants.MAX_LINEAR_SPEED
    assert rps.MAX_WHEEL_VELOCITY == constants.MAX_WHEEL_SPEED
    assert rps.MAX_ANGULAR_VELOCITY == pytest.approx(constants.MAX_ANGULAR_SPEED, rel=1e-15)
    assert rps.WHEEL_RADIUS == constants.WHEEL_RADIUS
    assert rps.BASE_LENGTH == constants.BASE_LENGTH
    assert rps.ROBOT_DIAMETER == constants.ROBOT_DIAMETER
    assert rps.COLLISION_DIAMETER == constants.COLLISION_DISTANCE
    assert rps.COLLISION_OFFSET == constants.COLLISION_OFFSET
    arena = (constants.ARENA_XMIN, constants.ARENA_XMAX, constants.ARENA_YMIN, constants.ARENA_YMAX)
    assert tuple(rps.BOUNDARIES) == arena
