"""The Robotarium's robot and arena constants that the barrier certificates default to.

Source: the Robotarium's ``rps`` V2.0.0 simulator and its GRITSBot robot (the values are
stated in ``docs/safety.md``); v1 (PyPI ``robotarium-python-simulator==0.0.0``) differs only
in the base length.  ``safety`` stands alone, so it keeps its own copy; ``mpc`` and
``gutopt`` hold the same names with the same values (tested).
"""

from __future__ import annotations

__all__ = [
    "ARENA",
    "ARENA_XMAX",
    "ARENA_XMIN",
    "ARENA_YMAX",
    "ARENA_YMIN",
    "BASE_LENGTH",
    "MAX_LINEAR_SPEED",
    "MAX_WHEEL_SPEED",
    "V1_BASE_LENGTH",
    "WHEEL_RADIUS",
]

#: Arena limits [m]: x in [ARENA_XMIN, ARENA_XMAX], y in [ARENA_YMIN, ARENA_YMAX].
ARENA_XMIN: float = -1.6
ARENA_XMAX: float = 1.6
ARENA_YMIN: float = -1.0
ARENA_YMAX: float = 1.0
#: The arena as a boundary box ``(xmin, xmax, ymin, ymax)`` [m].
ARENA: tuple[float, float, float, float] = (ARENA_XMIN, ARENA_XMAX, ARENA_YMIN, ARENA_YMAX)
#: Wheel radius [m] and distance between the wheels [m] (v2).
WHEEL_RADIUS: float = 0.016
BASE_LENGTH: float = 0.11
#: Distance between the wheels of the v1 robot model [m].
V1_BASE_LENGTH: float = 0.105
#: Top linear speed [m/s].
MAX_LINEAR_SPEED: float = 0.2
#: Top wheel speed [rad/s]: MAX_LINEAR_SPEED / WHEEL_RADIUS = 12.5.
MAX_WHEEL_SPEED: float = MAX_LINEAR_SPEED / WHEEL_RADIUS
