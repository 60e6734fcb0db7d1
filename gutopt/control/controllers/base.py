"""The controller protocol and the command it hands to the tracking layer."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from gutopt.control.controllers.records import DecisionFailure, DecisionRecord
from gutopt.geometry import ARENA, Box
from gutopt.pursuit import PursuitState, TacticCommand
from gutopt.pursuit.tactics import (
    STATIC_SPEED,
    constant_bearing_command,
    pure_pursuit_command,
    tactic_points,
)

__all__ = ["TACTIC_BOX", "PursuitCommand", "PursuitController", "fast_tactic"]

#: Default box for CB intercept points [m]: the arena shrunk by 0.1 m; an intercept outside
#: it falls back to pure pursuit, so no pursuer is sent into a wall.
TACTIC_BOX = ARENA.shrink(0.1)


@dataclass(frozen=True)
class PursuitCommand:
    """One control step's references for the pursuers.

    Attributes
    ----------
    tactic : TacticCommand
        The tactic law's output: reference points, headings, predicted capture times and
        what the law did per pursuer.
    formation : str or None
        ``"circle"`` / ``"semicircle"`` for the GUT, ``None`` for the baselines.
    """

    tactic: TacticCommand
    formation: str | None = None

    @property
    def references(self) -> NDArray[np.float64]:
        """Point each pursuer's tracker steers at [m], shape (2, N): the tactic's."""
        return self.tactic.reference_points


class PursuitController(Protocol):
    """What the closed loop needs from a pursuit controller.

    Attributes
    ----------
    name : str
        The method's name in results.
    decisions : sequence of DecisionRecord
        The decisions taken since :meth:`reset`, oldest first (empty for a controller that
        takes none, such as the CB, PP and Voronoi baselines); the episode result keeps them.
    failures : sequence of DecisionFailure
        Decisions that failed since :meth:`reset`, each with its fallback (empty for the
        baselines).
    """

    name: str
    decisions: Sequence[DecisionRecord]
    failures: Sequence[DecisionFailure]

    def reset(self) -> None:
        """Forget all state (decisions, failures) before a new episode."""
        ...

    def command(self, state: PursuitState) -> PursuitCommand:
        """Return the pursuers' references for the current state."""
        ...


#: The fields of a :class:`TacticCommand` a deferred one computes when first read.
_DEFERRED = ("headings", "capture_times", "status")


class DeferredTacticCommand(TacticCommand):
    """A :class:`TacticCommand` whose headings, capture times and statuses wait until read.

    :func:`fast_tactic`'s answer: the closed loop steers at the reference points only, so the
    rest of the command (arctangents, capture times, one status per pursuer) is computed on
    first access, from copies of the inputs taken at creation: the numbers the eager command
    has (tested). Pickles, compares and prints as the eager command.
    """

    def __init__(
        self, tactic: str, reference_points: NDArray[np.float64], full: Callable[[], TacticCommand]
    ) -> None:
        object.__setattr__(self, "tactic", tactic)
        object.__setattr__(self, "reference_points", reference_points)
        object.__setattr__(self, "_full", full)

    def __getattr__(self, name: str) -> Any:
        # Only called for attributes not set yet: the deferred fields before their first use.
        full = self.__dict__.get("_full")
        if name not in _DEFERRED or full is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        command = full()
        for field_name in _DEFERRED:
            object.__setattr__(self, field_name, getattr(command, field_name))
        object.__setattr__(self, "_full", None)
        return getattr(command, name)

    def eager(self) -> TacticCommand:
        """Return the same command as a plain :class:`TacticCommand` (every field computed)."""
        return TacticCommand(**{f.name: getattr(self, f.name) for f in fields(TacticCommand)})

    def __eq__(self, other: object) -> bool:
        if isinstance(other, DeferredTacticCommand):
            other = other.eager()
        return self.eager() == other

    __hash__ = None  # type: ignore[assignment]  # (as the eager command's: arrays)

    def __repr__(self) -> str:
        return repr(self.eager())

    def __reduce__(self) -> tuple[Any, ...]:
        return (TacticCommand, tuple(getattr(self, f.name) for f in fields(TacticCommand)))


def fast_tactic(
    tactic: str,
    pursuer_positions: NDArray[np.float64],
    targets: NDArray[np.float64],
    target_velocities: NDArray[np.float64],
    pursuer_speed: float,
    box: Box,
) -> TacticCommand:
    """``tactic_command(tactic, ...)`` on a controller's validated (2, N) arrays.

    The controllers' per-step path: the same numbers as
    :func:`gutopt.pursuit.tactic_command`, without re-validating arrays taken from a
    :class:`PursuitState` or a formation plan (``targets`` and ``target_velocities`` have
    one column per pursuer). ``tactic`` is ``"cb"`` or ``"pp"``.

    The answer is a :class:`DeferredTacticCommand`: its reference points are
    :func:`~gutopt.pursuit.tactics.tactic_points`' (the same numbers as the full command's,
    tested), the other fields are computed when first read.
    """
    p, q, v = pursuer_positions.copy(), targets.copy(), target_velocities.copy()
    points = tactic_points(tactic, p, q, v, pursuer_speed, box)
    if tactic == "cb":

        def full() -> TacticCommand:
            return constant_bearing_command(p, q, v, pursuer_speed, box, STATIC_SPEED)

    else:

        def full() -> TacticCommand:
            return pure_pursuit_command(p, q, v, pursuer_speed)

    return DeferredTacticCommand(tactic, points, full)
