"""Drop-in replacements for every barrier-certificate factory of the Robotarium's ``rps``.

Same names, keyword names, keyword order and defaults as

* rps V2.0.0 (``rps.utilities.barrier_certificates``, what users download today):
  :func:`create_si_barrier_certificate`, :func:`create_si_barrier_certificate_with_boundary`,
  :func:`create_uni_barrier_certificate`, :func:`create_uni_barrier_certificate_with_boundary`;
* the older PyPI ``robotarium-python-simulator==0.0.0`` (``barrier_certificates``):
  :func:`create_single_integrator_barrier_certificate` (``_with_boundary``, ``2``),
  :func:`create_unicycle_barrier_certificate` (``_with_boundary``, ``2``),
  :func:`create_unicycle_differential_drive_barrier_certificate` (``_with_boundary``), and
  ``barrier_certificates2``'s :func:`create_robust_barriers`.

Each returns a callable ``f(dx, x)`` (``f(dxu, x, obstacles)`` where rps has obstacles) with
rps's 2xN / 3xN conventions: a barrier object of this package that solves the QP rps builds
exactly, on a persistent OSQP workspace, and reports every call in ``f.last_report``.  Switch
a script with one import::

    from safety.robotarium import create_uni_barrier_certificate_with_boundary

Where rps misbehaves, these do the right thing; every difference is listed in one table in
``docs/safety.md`` ("Differences from rps").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from safety._validation import as_box, check_integer
from safety.barriers import SingleIntegratorBarrier, UnicycleBarrier
from safety.constants import (
    ARENA,
    MAX_LINEAR_SPEED,
    MAX_WHEEL_SPEED,
    V1_BASE_LENGTH,
    WHEEL_RADIUS,
)
from safety.robust import RobustUnicycleBarrier
from safety.settings import SolverSettings, WheelLimits

__all__ = [
    "create_robust_barriers",
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate2",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate2",
    "create_unicycle_barrier_certificate_with_boundary",
    "create_unicycle_differential_drive_barrier_certificate",
    "create_unicycle_differential_drive_barrier_certificate_with_boundary",
]

_V1_BOX = np.array(ARENA)
_V2_SI_BOX = (-1.7, 1.7, -1.1, 1.1)  # the arena grown by 0.1 m
_V2_UNI_BOX = ARENA
_V1_ANGULAR_LIMIT = float(np.pi)  # v1's si-to-uni map clips omega to +-pi
#: The drop-ins reuse the previous call's active set (KKT-certified; safety.active_set).
DROPIN_SOLVER_SETTINGS = SolverSettings(active_set=True)


def _box(points: ArrayLike | None, default: ArrayLike) -> tuple[float, float, float, float]:
    return as_box(default if points is None else points, "boundary_points")


# --- rps V2.0.0 -------------------------------------------------------------------------


def create_si_barrier_certificate(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = MAX_LINEAR_SPEED,
) -> SingleIntegratorBarrier:
    """Build rps V2's single-integrator certificate: pair rows and the octagon speed rows.

    Parameters
    ----------
    safety_radius : float, optional
        ``Ds`` [m] between robot centres.
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    magnitude_limit : float, optional
        Speed limit [m/s] (octagon with faces at ``magnitude_limit cos(pi/8)``).

    Returns
    -------
    SingleIntegratorBarrier
        Callable ``f(dxi, x) -> dxi`` with 2xN velocities [m/s] and 2xN (or 3xN) positions.
    """
    return SingleIntegratorBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        boundary=None,
        max_speed=magnitude_limit,
        speed_limit="octagon",
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_si_barrier_certificate_with_boundary(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = MAX_LINEAR_SPEED,
    boundary_points: ArrayLike | None = None,
) -> SingleIntegratorBarrier:
    """Build rps V2's single-integrator certificate with boundary (pair, boundary and octagon rows).

    Parameters
    ----------
    safety_radius : float, optional
        ``Ds`` [m]; the boundary margin is ``Ds / 2``.
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)]; the boundary gain is ``0.4 gamma``.
    magnitude_limit : float, optional
        Octagon speed limit [m/s].
    boundary_points : array_like or None, optional
        ``[xmin, xmax, ymin, ymax]`` [m]; None means V2's ``[-1.7, 1.7, -1.1, 1.1]``.

    Returns
    -------
    SingleIntegratorBarrier
        Callable ``f(dxi, x) -> dxi`` with 2xN arrays.
    """
    return SingleIntegratorBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        boundary=_box(boundary_points, _V2_SI_BOX),
        max_speed=magnitude_limit,
        speed_limit="octagon",
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_uni_barrier_certificate(
    barrier_gain: float = 100.0,
    safety_radius: float = 0.15,
    projection_distance: float = 0.05,
    velocity_magnitude_limit: float = MAX_LINEAR_SPEED,
) -> UnicycleBarrier:
    """Build rps V2's unicycle certificate (no boundary), through projection points.

    Projection points are kept ``safety_radius + 2 projection_distance`` apart and their
    velocities inside the octagon of ``velocity_magnitude_limit``.  (Note rps's keyword
    order: ``barrier_gain`` first here, ``safety_radius`` first in ``..._with_boundary``.)

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m] between robot centres.
    projection_distance : float, optional
        ``d`` [m].
    velocity_magnitude_limit : float, optional
        Octagon limit of the projection point velocity [m/s].

    Returns
    -------
    UnicycleBarrier
        Callable ``f(dxu, x) -> dxu`` with 2xN commands and 3xN poses.
    """
    return UnicycleBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        boundary=None,
        max_speed=velocity_magnitude_limit,
        speed_limit="octagon",
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_uni_barrier_certificate_with_boundary(
    safety_radius: float = 0.12,
    barrier_gain: float = 150.0,
    projection_distance: float = 0.03,
    velocity_magnitude_limit: float = MAX_LINEAR_SPEED,
    boundary_points: ArrayLike | None = None,
) -> UnicycleBarrier:
    """Build rps V2's unicycle certificate with boundary and optional static obstacle points.

    Projection points are kept ``safety_radius + 2 projection_distance`` apart (and from
    obstacle points), inside the box with margin half of that, their velocities inside the
    octagon.  Call as ``f(dxu, x)`` or ``f(dxu, x, obstacles)`` with 2xM obstacle points.

    Parameters
    ----------
    safety_radius : float, optional
        ``Ds`` [m] between robot centres.
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    projection_distance : float, optional
        ``d`` [m].
    velocity_magnitude_limit : float, optional
        Octagon limit of the projection point velocity [m/s].
    boundary_points : array_like or None, optional
        ``[xmin, xmax, ymin, ymax]`` [m]; None means the arena ``[-1.6, 1.6, -1, 1]``.

    Returns
    -------
    UnicycleBarrier
        Callable ``f(dxu, x, obstacles=None) -> dxu``.
    """
    return UnicycleBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        boundary=_box(boundary_points, _V2_UNI_BOX),
        max_speed=velocity_magnitude_limit,
        speed_limit="octagon",
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


# --- robotarium-python-simulator 0.0.0 (v1) ---------------------------------------------


def create_single_integrator_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = MAX_LINEAR_SPEED,
) -> SingleIntegratorBarrier:
    """v1 single-integrator certificate: pair rows; nominal prescaled to ``magnitude_limit``.

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m].
    magnitude_limit : float, optional
        Nominal speeds are scaled to at most this [m/s] before the QP (on a copy).

    Returns
    -------
    SingleIntegratorBarrier
        Callable ``f(dxi, x) -> dxi`` with 2xN arrays.
    """
    return SingleIntegratorBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        boundary=None,
        max_speed=magnitude_limit,
        speed_limit="prescale",
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_single_integrator_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = MAX_LINEAR_SPEED,
    boundary_points: ArrayLike = _V1_BOX,
) -> SingleIntegratorBarrier:
    """v1 single-integrator certificate with boundary (nominal prescaled).

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m].
    magnitude_limit : float, optional
        Nominal speeds are scaled to at most this [m/s] before the QP.
    boundary_points : array_like, optional
        ``[xmin, xmax, ymin, ymax]`` [m].

    Returns
    -------
    SingleIntegratorBarrier
        Callable ``f(dxi, x) -> dxi`` with 2xN arrays.
    """
    return SingleIntegratorBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        boundary=_box(boundary_points, _V1_BOX),
        max_speed=magnitude_limit,
        speed_limit="prescale",
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_single_integrator_barrier_certificate2(
    barrier_gain: float = 100,
    unsafe_barrier_gain: float = 1e6,
    safety_radius: float = 0.17,
    magnitude_limit: float = MAX_LINEAR_SPEED,
) -> SingleIntegratorBarrier:
    """v1 single-integrator certificate with a second gain inside the unsafe set.

    Pairs closer than ``safety_radius`` (``h < 0``) get ``unsafe_barrier_gain h^3`` as right
    side, which drives them apart fast; the nominal is prescaled.

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)] for ``h >= 0``.
    unsafe_barrier_gain : float, optional
        Gain [1/(m^4 s)] for ``h < 0``.
    safety_radius : float, optional
        ``Ds`` [m].
    magnitude_limit : float, optional
        Prescaling limit [m/s].

    Returns
    -------
    SingleIntegratorBarrier
        Callable ``f(dxi, x) -> dxi`` with 2xN arrays.
    """
    return SingleIntegratorBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        boundary=None,
        max_speed=magnitude_limit,
        speed_limit="prescale",
        unsafe_barrier_gain=unsafe_barrier_gain,
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def _v1_unicycle(
    barrier_gain: float,
    safety_radius: float,
    projection_distance: float,
    magnitude_limit: float,
    boundary: tuple[float, float, float, float] | None,
    unsafe_barrier_gain: float | None = None,
) -> UnicycleBarrier:
    """v1 unicycle certificates: points ``Ds + d`` apart, prescaled, omega clipped to pi."""
    return UnicycleBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        boundary=boundary,
        max_speed=magnitude_limit,
        speed_limit="prescale",
        point_safety_radius=safety_radius + projection_distance,
        max_angular_speed=_V1_ANGULAR_LIMIT,
        unsafe_barrier_gain=unsafe_barrier_gain,
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_unicycle_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = MAX_LINEAR_SPEED,
) -> UnicycleBarrier:
    """v1 unicycle certificate (no boundary).

    Projection points are kept ``safety_radius + projection_distance`` apart (v1's
    effective radius), the projected nominal is prescaled to ``magnitude_limit`` (which v1
    ignored, always using 0.2 m/s), and ``omega`` is clipped to +-pi as v1's map does.

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m].
    projection_distance : float, optional
        ``d`` [m].
    magnitude_limit : float, optional
        Prescaling limit of the projection point velocity [m/s].

    Returns
    -------
    UnicycleBarrier
        Callable ``f(dxu, x) -> dxu`` with 2xN commands and 3xN poses.
    """
    return _v1_unicycle(barrier_gain, safety_radius, projection_distance, magnitude_limit, None)


def create_unicycle_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = MAX_LINEAR_SPEED,
    boundary_points: ArrayLike = _V1_BOX,
) -> UnicycleBarrier:
    """v1 unicycle certificate with boundary (see :func:`create_unicycle_barrier_certificate`).

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m].
    projection_distance : float, optional
        ``d`` [m].
    magnitude_limit : float, optional
        Prescaling limit of the projection point velocity [m/s].
    boundary_points : array_like, optional
        ``[xmin, xmax, ymin, ymax]`` [m] for the projection points (margin
        ``(Ds + d) / 2``).

    Returns
    -------
    UnicycleBarrier
        Callable ``f(dxu, x) -> dxu`` with 2xN commands and 3xN poses.
    """
    return _v1_unicycle(
        barrier_gain,
        safety_radius,
        projection_distance,
        magnitude_limit,
        _box(boundary_points, _V1_BOX),
    )


def create_unicycle_barrier_certificate2(
    barrier_gain: float = 500,
    unsafe_barrier_gain: float = 1e6,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = MAX_LINEAR_SPEED,
) -> UnicycleBarrier:
    """v1 unicycle certificate with a second gain inside the unsafe set.

    Parameters
    ----------
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)] for ``h >= 0``.
    unsafe_barrier_gain : float, optional
        Gain [1/(m^4 s)] for projection points closer than ``safety_radius + d``.
    safety_radius : float, optional
        ``Ds`` [m].
    projection_distance : float, optional
        ``d`` [m].
    magnitude_limit : float, optional
        Prescaling limit of the projection point velocity [m/s] (honoured, see above).

    Returns
    -------
    UnicycleBarrier
        Callable ``f(dxu, x) -> dxu`` with 2xN commands and 3xN poses.
    """
    return _v1_unicycle(
        barrier_gain,
        safety_radius,
        projection_distance,
        magnitude_limit,
        None,
        unsafe_barrier_gain=unsafe_barrier_gain,
    )


def _robust(
    max_num_obstacles: int,
    max_num_robots: int,
    disturbance: float,
    wheel_vel_limit: float,
    base_length: float,
    wheel_radius: float,
    projection_distance: float,
    barrier_gain: float,
    safety_radius: float,
    boundary: tuple[float, float, float, float] | None,
) -> RobustUnicycleBarrier:
    check_integer(max_num_obstacles, "max_num_obstacles", minimum=0)
    check_integer(max_num_robots, "max_num_robots", minimum=0)
    return RobustUnicycleBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        disturbance=disturbance,
        wheel_limits=WheelLimits(
            wheel_radius=wheel_radius, base_length=base_length, max_wheel_speed=wheel_vel_limit
        ),
        boundary=boundary,
        solver_settings=DROPIN_SOLVER_SETTINGS,
    )


def create_unicycle_differential_drive_barrier_certificate(
    max_num_obstacle_points: int = 100,
    max_num_robots: int = 30,
    disturbance: float = 5,
    wheel_vel_limit: float = MAX_WHEEL_SPEED,
    base_length: float = V1_BASE_LENGTH,
    wheel_radius: float = WHEEL_RADIUS,
    projection_distance: float = 0.05,
    barrier_gain: float = 150,
    safety_radius: float = 0.17,
) -> RobustUnicycleBarrier:
    """v1 robust differential-drive certificate (wheel-speed rows, disturbance margin).

    See :mod:`safety.robust` for the QP.  ``max_num_*`` only sized rps's preallocated
    arrays; any count works here (the values are validated and otherwise unused).

    Parameters
    ----------
    max_num_obstacle_points, max_num_robots : int, optional
        Accepted for compatibility.
    disturbance : float, optional
        Wheel-speed disturbance bound [rad/s].
    wheel_vel_limit : float, optional
        ``phi_max`` [rad/s].
    base_length, wheel_radius : float, optional
        ``L`` and ``r`` [m].
    projection_distance : float, optional
        ``d`` [m].
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m] between projection points.

    Returns
    -------
    RobustUnicycleBarrier
        Callable ``f(dxu, x, obstacles=None) -> dxu``.
    """
    return _robust(
        max_num_obstacle_points,
        max_num_robots,
        disturbance,
        wheel_vel_limit,
        base_length,
        wheel_radius,
        projection_distance,
        barrier_gain,
        safety_radius,
        None,
    )


def create_unicycle_differential_drive_barrier_certificate_with_boundary(
    max_num_obstacle_points: int = 100,
    max_num_robots: int = 30,
    disturbance: float = 5,
    wheel_vel_limit: float = MAX_WHEEL_SPEED,
    base_length: float = V1_BASE_LENGTH,
    wheel_radius: float = WHEEL_RADIUS,
    projection_distance: float = 0.05,
    barrier_gain: float = 150,
    safety_radius: float = 0.17,
    boundary_points: ArrayLike = _V1_BOX,
) -> RobustUnicycleBarrier:
    """v1 robust differential-drive certificate with boundary rows on the projection points.

    Parameters
    ----------
    max_num_obstacle_points, max_num_robots : int, optional
        Accepted for compatibility.
    disturbance : float, optional
        Wheel-speed disturbance bound [rad/s] (pair and obstacle rows).
    wheel_vel_limit : float, optional
        ``phi_max`` [rad/s].
    base_length, wheel_radius : float, optional
        ``L`` and ``r`` [m].
    projection_distance : float, optional
        ``d`` [m].
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)]; boundary gain ``0.4 gamma``.
    safety_radius : float, optional
        ``Ds`` [m]; boundary margin ``Ds / 2``.
    boundary_points : array_like, optional
        ``[xmin, xmax, ymin, ymax]`` [m].

    Returns
    -------
    RobustUnicycleBarrier
        Callable ``f(dxu, x, obstacles=None) -> dxu``.
    """
    return _robust(
        max_num_obstacle_points,
        max_num_robots,
        disturbance,
        wheel_vel_limit,
        base_length,
        wheel_radius,
        projection_distance,
        barrier_gain,
        safety_radius,
        _box(boundary_points, _V1_BOX),
    )


def create_robust_barriers(
    max_num_obstacles: int = 100,
    max_num_robots: int = 30,
    d: float = 5,
    wheel_vel_limit: float = MAX_WHEEL_SPEED,
    base_length: float = V1_BASE_LENGTH,
    wheel_radius: float = WHEEL_RADIUS,
    projection_distance: float = 0.05,
    gamma: float = 150,
    safety_radius: float = 0.12,
) -> RobustUnicycleBarrier:
    """v1 ``barrier_certificates2.create_robust_barriers`` (robust, no boundary).

    Parameters
    ----------
    max_num_obstacles, max_num_robots : int, optional
        Accepted for compatibility.
    d : float, optional
        Wheel-speed disturbance bound [rad/s].
    wheel_vel_limit : float, optional
        ``phi_max`` [rad/s].
    base_length, wheel_radius : float, optional
        ``L`` and ``r`` [m].
    projection_distance : float, optional
        Projection distance [m].
    gamma : float, optional
        Barrier gain [1/(m^4 s)].
    safety_radius : float, optional
        ``Ds`` [m] between projection points.

    Returns
    -------
    RobustUnicycleBarrier
        Callable ``f(dxu, x, obstacles=None) -> dxu``.
    """
    return _robust(
        max_num_obstacles,
        max_num_robots,
        d,
        wheel_vel_limit,
        base_length,
        wheel_radius,
        projection_distance,
        gamma,
        safety_radius,
        None,
    )
