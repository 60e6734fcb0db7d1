"""safety: the Robotarium's barrier certificates as exact, fast, fault-tolerant QP filters.

Stand-alone (imports nothing from gutopt).  Main entry points:

* :class:`SingleIntegratorBarrier` -- ``barrier(dxi, x) -> dxi`` for 2xN velocities;
* :class:`UnicycleBarrier` -- ``barrier(dxu, x) -> dxu`` for 2xN (v, omega) and 3xN poses;
* :class:`RobustUnicycleBarrier` -- rps v1's robust differential-drive certificate (wheel
  speeds, disturbance margin);
* :mod:`safety.robotarium` -- drop-ins for all 13 rps barrier factories (V2.0.0 and v1);
* :mod:`safety.transforms` -- si <-> uni maps through the projection point;
* :class:`WheelLimits` -- optional exact wheel-speed rows of :class:`UnicycleBarrier`.

Every call leaves a :class:`FilterReport` in ``barrier.last_report``.
"""

from __future__ import annotations

from safety.backends import QPStatus, available_solvers
from safety.barriers import SingleIntegratorBarrier, UnicycleBarrier
from safety.report import Fallback, FilterReport
from safety.robotarium import (
    create_si_barrier_certificate_with_boundary,
    create_single_integrator_barrier_certificate_with_boundary,
    create_uni_barrier_certificate_with_boundary,
    create_unicycle_barrier_certificate_with_boundary,
)
from safety.robust import RobustUnicycleBarrier
from safety.settings import BarrierSettings, SolverSettings, WheelLimits
from safety.transforms import projection_points, si_to_uni, uni_to_si
from safety.wheels import wheel_speeds

__all__ = [
    "BarrierSettings",
    "Fallback",
    "FilterReport",
    "QPStatus",
    "RobustUnicycleBarrier",
    "SingleIntegratorBarrier",
    "SolverSettings",
    "UnicycleBarrier",
    "WheelLimits",
    "available_solvers",
    "create_si_barrier_certificate_with_boundary",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate_with_boundary",
    "projection_points",
    "si_to_uni",
    "uni_to_si",
    "wheel_speeds",
]
