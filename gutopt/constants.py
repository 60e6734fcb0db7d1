"""Robotarium platform constants: the GRITSbot values of rps V2.0.0, in SI units.

Source: the Robotarium's Python simulator rps V2.0.0 (``rps/robotarium_abc.py``,
``rps/robotarium.py``), restated in ``docs/robotarium.md``. The stand-alone packages keep
their own copies under the same names (``mpc/constants.py``, ``safety/constants.py``; a test
checks that the three agree).

One name per quantity, across gutopt, mpc and safety (the rps drop-ins in
``safety.robotarium`` keep rps's own keyword names, as they must):

==========================  ======  =====================  ==============================
quantity                    unit    constant               argument / field name
==========================  ======  =====================  ==============================
control period              s       ``DT``                 ``dt``
linear speed limit          m/s     ``MAX_LINEAR_SPEED``   ``max_speed``
angular speed limit         rad/s   ``MAX_ANGULAR_SPEED``  ``max_angular_speed``
wheel speed limit           rad/s   ``MAX_WHEEL_SPEED``    ``max_wheel_speed``
wheel radius                m       ``WHEEL_RADIUS``       ``wheel_radius``
wheel base length           m       ``BASE_LENGTH``        ``base_length``
wheel model                 --      --                     ``wheel_limits`` (or None)
pursuers' / evader's top    m/s     --                     ``pursuer_speed`` /
speed in the game                                          ``evader_speed``
==========================  ======  =====================  ==============================

``pursuer_speed`` and ``evader_speed`` are the game's v_p and v_e (v_p = ratio * v_e), each
at most ``MAX_LINEAR_SPEED``; ``max_speed`` is the per-robot limit a tracker or a filter
enforces (in the closed loop: the robot's top speed in the game).
"""

from __future__ import annotations

#: Control period of the Robotarium [s].
DT: float = 0.033
#: Arena limits [m]: x in [ARENA_XMIN, ARENA_XMAX], y in [ARENA_YMIN, ARENA_YMAX].
ARENA_XMIN: float = -1.6
ARENA_XMAX: float = 1.6
ARENA_YMIN: float = -1.0
ARENA_YMAX: float = 1.0
#: Robot body diameter [m].
ROBOT_DIAMETER: float = 0.11
#: Wheel radius [m] and wheel base length [m] of the V2 simulator (v1's robot: 0.105 m).
WHEEL_RADIUS: float = 0.016
BASE_LENGTH: float = 0.11
#: Linear speed limit [m/s].
MAX_LINEAR_SPEED: float = 0.2
#: Wheel speed limit [rad/s]: MAX_LINEAR_SPEED / WHEEL_RADIUS = 12.5.
MAX_WHEEL_SPEED: float = MAX_LINEAR_SPEED / WHEEL_RADIUS
#: Angular speed limit [rad/s]: 2 * MAX_LINEAR_SPEED / ROBOT_DIAMETER = 3.636, the turn rate
#: of the wheels at +-MAX_WHEEL_SPEED on the spot (2 r phi_max / L with L = the diameter).
#: rps V2 and :class:`gutopt.arena.Arena` bound the wheels, not omega, so gutopt enforces it
#: through MAX_WHEEL_SPEED; it is the default turn limit of ``mpc`` and ``safety``, whose
#: copies a test compares with this one, and rps v1 clipped omega to it.
MAX_ANGULAR_SPEED: float = 2.0 * MAX_LINEAR_SPEED / ROBOT_DIAMETER
#: Collision check of the V2 simulator: centres shifted this far forward along the heading [m] ...
COLLISION_OFFSET: float = 0.025
#: ... and a pair is in collision when the shifted centres are within this distance [m].
COLLISION_DISTANCE: float = 0.135
