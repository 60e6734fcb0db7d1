"""Robotarium platform constants (GRITS robots, v2 simulator semantics).

All values are SI: metres, seconds, radians. They are the numbers the public
Robotarium simulator uses; see the README's "Robotarium fidelity" section.
"""

from __future__ import annotations

import math

#: Control period of the Robotarium (s).
DT: float = 0.033
#: Arena limits (m): x in [ARENA_XMIN, ARENA_XMAX], y in [ARENA_YMIN, ARENA_YMAX].
ARENA_XMIN: float = -1.6
ARENA_XMAX: float = 1.6
ARENA_YMIN: float = -1.0
ARENA_YMAX: float = 1.0
#: Robot body diameter (m).
ROBOT_DIAMETER: float = 0.11
#: Wheel radius (m) and wheel base length (m) of the v2 simulator.
WHEEL_RADIUS: float = 0.016
BASE_LENGTH: float = 0.11
#: Maximum linear speed (m/s).
MAX_LINEAR_SPEED: float = 0.2
#: Maximum wheel angular speed (rad/s): MAX_LINEAR_SPEED / WHEEL_RADIUS.
MAX_WHEEL_SPEED: float = MAX_LINEAR_SPEED / WHEEL_RADIUS
#: Maximum angular speed (rad/s): 2 * MAX_LINEAR_SPEED / ROBOT_DIAMETER.
MAX_ANGULAR_SPEED: float = 2.0 * MAX_LINEAR_SPEED / ROBOT_DIAMETER
#: Collision check of the v2 simulator: centres shifted this far forward along the heading (m) ...
COLLISION_OFFSET: float = 0.025
#: ... and a pair is in collision when the shifted centres are within this distance (m).
COLLISION_DISTANCE: float = 0.135

assert math.isclose(MAX_WHEEL_SPEED, 12.5)
