"""A validated snapshot of a pursuit-evasion situation, the input of every decision."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import as_array, check_positive, check_speed, fail
from gutopt.geometry import ARENA, Box, check_box

#: How far [m] a robot centre may lie outside ``box`` and still be accepted. It absorbs the
#: overshoot of one forward-Euler step at full speed (0.2 m/s * 0.033 s = 0.0066 m) with room.
BOX_TOLERANCE: float = 0.02


def _frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr.setflags(write=False)
    return arr


@functools.lru_cache(maxsize=16)
def _loose(box: Box) -> Box:
    """``box`` grown by :data:`BOX_TOLERANCE` on every side (boxes are frozen: cached)."""
    return Box(
        box.xmin - BOX_TOLERANCE,
        box.xmax + BOX_TOLERANCE,
        box.ymin - BOX_TOLERANCE,
        box.ymax + BOX_TOLERANCE,
    )


@dataclass(frozen=True)
class PursuitState:
    """Snapshot of the pursuers and the evader at one decision instant.

    Parameters
    ----------
    pursuers : array_like, shape (3, N)
        Pursuer poses, one column per pursuer: x [m], y [m], theta [rad]. N >= 1.
    evader : array_like, shape (3,)
        Evader pose: x [m], y [m], theta [rad].
    evader_velocity : array_like, shape (2,)
        The evader's planar velocity [m/s] as estimated by the closed loop.
    pursuer_speed : float
        The pursuers' top speed [m/s], ``speed_ratio * evader_speed``, in (0, 0.2].
    evader_speed : float
        The evader's top speed ``v_e`` [m/s], in (0, 0.2].
    box : Box, optional
        The arena [m]. Every robot centre must lie inside it (up to ``BOX_TOLERANCE``).
    time : float, optional
        Time since the start of the episode [s], >= 0. The formation radius schedule runs on it.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values, robots outside the box, or speeds out of range.

    Notes
    -----
    The arrays are stored as read-only float64 copies, so a snapshot can be cached by identity.
    """

    pursuers: NDArray[np.float64]
    evader: NDArray[np.float64]
    evader_velocity: NDArray[np.float64]
    pursuer_speed: float
    evader_speed: float
    box: Box = field(default=ARENA)
    time: float = 0.0

    def __post_init__(self) -> None:
        pursuers = as_array(self.pursuers, "pursuers", (3, None), nonempty=True)
        evader = as_array(self.evader, "evader", (3,))
        velocity = as_array(self.evader_velocity, "evader_velocity", (2,))
        check_box(self.box)
        time = check_positive(self.time, "time", "s", allow_zero=True)
        loose = _loose(self.box)
        inside = f"inside the box {self.box.as_array().tolist()} (to {BOX_TOLERANCE} m)"
        outside = np.flatnonzero(~loose.contains(pursuers[:2]))
        if outside.size:
            where = pursuers[:2, outside].T.tolist()
            fail("pursuers", inside, self.pursuers, shown=f"pursuers {outside.tolist()} at {where}")
        if not bool(loose.contains(evader[:2])):
            fail("evader", inside, self.evader, shown=f"a position {evader[:2].tolist()}")
        object.__setattr__(self, "pursuers", _frozen(pursuers))
        object.__setattr__(self, "evader", _frozen(evader))
        object.__setattr__(self, "evader_velocity", _frozen(velocity))
        object.__setattr__(self, "pursuer_speed", check_speed(self.pursuer_speed, "pursuer_speed"))
        object.__setattr__(self, "evader_speed", check_speed(self.evader_speed, "evader_speed"))
        object.__setattr__(self, "time", time)

    @classmethod
    def of_poses(
        cls,
        poses: NDArray[np.float64],
        evader_velocity: NDArray[np.float64],
        *,
        pursuer_speed: float,
        evader_speed: float,
        box: Box = ARENA,
        time: float = 0.0,
    ) -> PursuitState:
        """Snapshot a closed loop's own arrays without re-validating them.

        The closed loop's fast path: ``poses`` (3, N + 1), pursuers first and the evader
        last, and ``evader_velocity`` (2,) must be finite float64 arrays the caller will not
        modify (the snapshot keeps read-only views of them); the speeds must be valid floats
        [m/s], ``time`` >= 0 [s]. The one check a running loop can fail, every robot inside
        ``box`` (to :data:`BOX_TOLERANCE`), is made; where it fails, the validating
        constructor runs and raises its error. Anything else: use the constructor.

        Returns
        -------
        PursuitState
            Equal to ``PursuitState(poses[:, :-1], poses[:, -1], evader_velocity, ...)``.
        """
        loose = _loose(box)
        x, y = poses[0].tolist(), poses[1].tolist()  # finite: Python's min/max are numpy's
        if not (
            min(x) >= loose.xmin
            and max(x) <= loose.xmax
            and min(y) >= loose.ymin
            and max(y) <= loose.ymax
        ):
            return cls(
                poses[:, :-1],
                poses[:, -1],
                evader_velocity,
                pursuer_speed=pursuer_speed,
                evader_speed=evader_speed,
                box=box,
                time=time,
            )
        return cls._trusted(
            _frozen(poses[:, :-1]),
            _frozen(poses[:, -1]),
            _frozen(evader_velocity),
            pursuer_speed,
            evader_speed,
            box,
            time,
        )

    @classmethod
    def _trusted(
        cls,
        pursuers: NDArray[np.float64],
        evader: NDArray[np.float64],
        evader_velocity: NDArray[np.float64],
        pursuer_speed: float,
        evader_speed: float,
        box: Box,
        time: float,
    ) -> PursuitState:
        """Store fields the caller has validated, exactly as the constructor would store them.

        The fast paths' common tail (:meth:`of_poses`, and the group snapshots of
        :meth:`gutopt.multi.MultiState.group_state`): read-only finite float64 arrays of the
        constructor's shapes, robots inside the box (checked by the caller), valid speeds
        [m/s] and ``time`` >= 0 [s] as floats. Nothing is checked here.
        """
        state = object.__new__(cls)
        setattr_ = object.__setattr__
        setattr_(state, "pursuers", pursuers)
        setattr_(state, "evader", evader)
        setattr_(state, "evader_velocity", evader_velocity)
        setattr_(state, "pursuer_speed", pursuer_speed)
        setattr_(state, "evader_speed", evader_speed)
        setattr_(state, "box", box)
        setattr_(state, "time", time)
        return state

    @property
    def n_pursuers(self) -> int:
        """Number of pursuers N."""
        return int(self.pursuers.shape[1])

    @property
    def pursuer_positions(self) -> NDArray[np.float64]:
        """Pursuer positions [m], shape (2, N)."""
        return self.pursuers[:2]

    @property
    def evader_position(self) -> NDArray[np.float64]:
        """Evader position [m], shape (2,)."""
        return self.evader[:2]

    @property
    def speed_ratio(self) -> float:
        """``pursuer_speed / evader_speed`` [dimensionless]."""
        return self.pursuer_speed / self.evader_speed

    @property
    def distances(self) -> NDArray[np.float64]:
        """Pursuer-to-evader distances [m], shape (N,)."""
        return np.hypot(*(self.pursuer_positions - self.evader_position[:, None]))
