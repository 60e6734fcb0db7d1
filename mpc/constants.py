"""The Robotarium's robot constants that the MPC settings default to.

Source: the Robotarium's ``rps`` V2.0.0 simulator and its GRITSBot robot (the values are
stated in ``docs/mpc.md``).  ``mpc`` stands alone, so it keeps its own copy; ``safety`` and
``gutopt`` hold the same names with the same values (tested).
"""

from __future__ import annotations

__all__ = [
    "BASE_LENGTH",
    "DT",
    "MAX_ANGULAR_SPEED",
    "MAX_LINEAR_SPEED",
    "MAX_WHEEL_SPEED",
    "ROBOT_DIAMETER",
    "WHEEL_RADIUS",
]

#: Control period [s].
DT: float = 0.033
#: Robot body diameter [m].
ROBOT_DIAMETER: float = 0.11
#: Wheel radius [m] and distance between the wheels [m].
WHEEL_RADIUS: float = 0.016
BASE_LENGTH: float = 0.11
#: Top linear speed [m/s].
MAX_LINEAR_SPEED: float = 0.2
#: Top wheel speed [rad/s]: MAX_LINEAR_SPEED / WHEEL_RADIUS = 12.5.
MAX_WHEEL_SPEED: float = MAX_LINEAR_SPEED / WHEEL_RADIUS
#: Top angular speed [rad/s]: 2 MAX_LINEAR_SPEED / ROBOT_DIAMETER = 3.636..., where the
#: wheel polytope's vertex lies (both wheels at MAX_WHEEL_SPEED in opposite directions).
MAX_ANGULAR_SPEED: float = 2.0 * MAX_LINEAR_SPEED / ROBOT_DIAMETER
