"""mpc: per-robot model-predictive position tracking with CasADi, compiled once.

Stand-alone (imports nothing from gutopt).  Main entry points:

* :class:`UnicycleMPC` and :class:`SingleIntegratorMPC` -- ``solve(state, reference)``
  for one robot, ``solve_many(states, references, ids)`` for a batch in one mapped call,
  ``solve_batch(states, positions, ...)`` for the same with arrays in and out;
* :class:`Reference` -- a fixed point, a point moving at constant velocity, or an explicit
  trajectory over the horizon;
* :class:`MPCSettings`, :class:`WheelLimits` and :class:`CostWeights` -- horizon, limits,
  wheels, weights and solver (``MPCSettings.real_time(...)``: one line-searched
  Gauss-Newton step per call);
* :class:`MPCSolution` and :class:`SolveStatus` -- the typed result of a solve;
  :class:`BatchSolution` -- a batch's plans as arrays (``solve_batch``, the closed loop's
  fast path);
* :mod:`mpc.terminal` -- the DARE terminal costs;
* :mod:`mpc.codegen` -- optional compiled solvers (:class:`mpc.codegen.BuildReport`);
* :mod:`mpc.workspace` -- zero-copy evaluation of CasADi functions on NumPy arrays;
* :mod:`mpc.constants` -- the Robotarium robot's constants the defaults come from.
"""

from __future__ import annotations

from mpc.controller import SingleIntegratorMPC, TrackingMPC, UnicycleMPC
from mpc.reference import Reference, as_reference
from mpc.settings import CostWeights, MPCSettings, WheelLimits
from mpc.solution import STATUS_ORDER, BatchSolution, MPCSolution, SolveStatus
from mpc.terminal import (
    single_integrator_terminal_cost,
    unicycle_linearization,
    unicycle_terminal_cost,
)

__all__ = [
    "STATUS_ORDER",
    "BatchSolution",
    "CostWeights",
    "MPCSettings",
    "MPCSolution",
    "Reference",
    "SingleIntegratorMPC",
    "SolveStatus",
    "TrackingMPC",
    "UnicycleMPC",
    "WheelLimits",
    "as_reference",
    "single_integrator_terminal_cost",
    "unicycle_linearization",
    "unicycle_terminal_cost",
]
