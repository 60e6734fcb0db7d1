"""Drop-in replacements for the Robotarium's barrier certificate factories.

Same names, signatures and defaults as ``rps.utilities.barrier_certificates`` (v1, PyPI) and
``barrier_certificates2`` (v2); each returns a callable ``f(dx, x)`` (the barrier object,
which also carries ``last_report``).  Switch an rps script with one import::

    from safety.robotarium import create_uni_barrier_certificate_with_boundary

Differences from the Robotarium, all deliberate: the QP is solved exactly (not to cvxopt's
1e-2), a lone robot still gets its boundary rows, a failed solve falls back to the relaxed
QP before braking, and the input array is never modified.  Obstacles (v2's optional third
argument) are not supported.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from safety._validation import as_box
from safety.barriers import SingleIntegratorBarrier, UnicycleBarrier

__all__ = [
    "create_si_barrier_certificate_with_boundary",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate_with_boundary",
]

_V1_BOX = np.array([-1.6, 1.6, -1.0, 1.0])
_V2_SI_BOX = (-1.7, 1.7, -1.1, 1.1)
_V2_UNI_BOX = (-1.6, 1.6, -1.0, 1.0)


def _box(points: ArrayLike | None, default: tuple[float, ...]) -> tuple[float, ...]:
    return as_box(default if points is None else points, "boundary_points")


def create_single_integrator_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    boundary_points: ArrayLike = _V1_BOX,
) -> SingleIntegratorBarrier:
    """Robotarium v1 single-integrator certificate with boundary (nominal prescaled).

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
        boundary=_box(boundary_points, tuple(_V1_BOX)),  # type: ignore[arg-type]
        magnitude_limit=magnitude_limit,
        speed_limit="prescale",
    )


def create_unicycle_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
    boundary_points: ArrayLike = _V1_BOX,
) -> UnicycleBarrier:
    """Robotarium v1 unicycle certificate with boundary.

    Projection points are kept ``safety_radius + projection_distance`` apart (v1's
    effective radius), the projected nominal is prescaled, and ``omega`` is clipped to
    +-pi as v1's si-to-uni map does.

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
        ``[xmin, xmax, ymin, ymax]`` [m].

    Returns
    -------
    UnicycleBarrier
        Callable ``f(dxu, x) -> dxu`` with 2xN commands and 3xN poses.
    """
    return UnicycleBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        boundary=_box(boundary_points, tuple(_V1_BOX)),
        magnitude_limit=magnitude_limit,
        speed_limit="prescale",
        point_safety_radius=safety_radius + projection_distance,
        angular_limit=float(np.pi),
    )


def create_si_barrier_certificate_with_boundary(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = 0.2,
    boundary_points: ArrayLike | None = None,
) -> SingleIntegratorBarrier:
    """Robotarium v2 single-integrator certificate with boundary (octagon speed rows).

    Parameters
    ----------
    safety_radius : float, optional
        ``Ds`` [m].
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    magnitude_limit : float, optional
        Octagon speed limit [m/s].
    boundary_points : array_like or None, optional
        ``[xmin, xmax, ymin, ymax]`` [m]; None means v2's ``[-1.7, 1.7, -1.1, 1.1]``.

    Returns
    -------
    SingleIntegratorBarrier
        Callable ``f(dxi, x) -> dxi`` with 2xN arrays.
    """
    return SingleIntegratorBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        boundary=_box(boundary_points, _V2_SI_BOX),  # type: ignore[arg-type]
        magnitude_limit=magnitude_limit,
        speed_limit="octagon",
    )


def create_uni_barrier_certificate_with_boundary(
    safety_radius: float = 0.12,
    barrier_gain: float = 150.0,
    projection_distance: float = 0.03,
    velocity_magnitude_limit: float = 0.2,
    boundary_points: ArrayLike | None = None,
) -> UnicycleBarrier:
    """Robotarium v2 unicycle certificate with boundary.

    Projection points are kept ``safety_radius + 2 projection_distance`` apart, inside the
    box with margin half of that, and their velocities inside the octagon.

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
        Callable ``f(dxu, x) -> dxu`` with 2xN commands and 3xN poses.
    """
    return UnicycleBarrier(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        boundary=_box(boundary_points, _V2_UNI_BOX),
        magnitude_limit=velocity_magnitude_limit,
        speed_limit="octagon",
    )
