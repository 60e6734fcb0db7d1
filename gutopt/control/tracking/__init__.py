"""The tracking stage of the loop: reference points in, unicycle commands ``(v, omega)`` out.

- :class:`MPCTracker`: one CasADi MPC per pursuer, solved in one batched call (the default;
  imported on first use, since it needs CasADi);
- :class:`ProportionalTracker`: the Robotarium's plain go-to-point law through a projection
  point (numpy only: ablations and the hardware).

Both follow :class:`Tracker`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gutopt.control.tracking.base import DEFAULT_HORIZON, Tracker
from gutopt.control.tracking.proportional import ProportionalTracker

if TYPE_CHECKING:
    from gutopt.control.tracking.mpc_tracker import MPCTracker


def __getattr__(name: str) -> object:
    # MPCTracker needs CasADi: imported on first use, so that the proportional tracker runs
    # where only numpy and scipy exist (the Robotarium).
    if name == "MPCTracker":
        from gutopt.control.tracking.mpc_tracker import MPCTracker

        return MPCTracker
    raise AttributeError(f"module 'gutopt.control.tracking' has no attribute {name!r}")


__all__ = ["DEFAULT_HORIZON", "MPCTracker", "ProportionalTracker", "Tracker"]
