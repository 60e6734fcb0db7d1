"""A snapshot of a multi-evader situation: what every multi-evader controller decides on."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import as_array, check_positive, check_speed, fail
from gutopt.geometry import ARENA, Box, check_box
from gutopt.pursuit import PursuitState
from gutopt.pursuit.state import BOX_TOLERANCE, _loose

__all__ = ["MultiState"]


def _frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MultiState:
    """Pursuers, evaders and which evaders are captured, at one control step.

    Parameters
    ----------
    pursuers : array_like, shape (3, P)
        Pursuer poses (x [m], y [m], theta [rad]), P >= 1.
    evaders : array_like, shape (3, E)
        Evader poses, E >= 1 (captured ones included, where they stopped).
    evader_velocities : array_like, shape (2, E)
        Estimated evader velocities [m/s].
    captured : array_like of bool, shape (E,)
        Which evaders are captured (they stand still and are obstacles).
    pursuer_speed, evader_speed : float
        Top speeds [m/s], in (0, 0.2].
    box : Box
        The arena [m].
    time : float
        Episode time [s], >= 0.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values, a robot outside the box (beyond the
        single-evader snapshot's tolerance), or speeds out of range.
    """

    pursuers: NDArray[np.float64]
    evaders: NDArray[np.float64]
    evader_velocities: NDArray[np.float64]
    captured: NDArray[np.bool_]
    pursuer_speed: float
    evader_speed: float
    box: Box = field(default=ARENA)
    time: float = 0.0

    def __post_init__(self) -> None:
        p = as_array(self.pursuers, "pursuers", (3, None), nonempty=True)
        e = as_array(self.evaders, "evaders", (3, None), nonempty=True)
        v = as_array(self.evader_velocities, "evader_velocities", (2, e.shape[1]))
        c = np.asarray(self.captured)
        if c.shape != (e.shape[1],) or c.dtype != bool:
            fail("captured", f"a bool array of shape ({e.shape[1]},)", self.captured)
        check_box(self.box)
        b, tol = self.box, BOX_TOLERANCE  # the single-evader snapshot's tolerance
        loose = Box(b.xmin - tol, b.xmax + tol, b.ymin - tol, b.ymax + tol)
        for name, arr, raw in (("pursuers", p, self.pursuers), ("evaders", e, self.evaders)):
            outside = np.flatnonzero(~loose.contains(arr[:2]))
            if outside.size:
                where = arr[:2, outside].T.tolist()
                fail(
                    name,
                    f"inside the box (to {tol} m)",
                    raw,
                    shown=f"robots {outside.tolist()} at {where}",
                )
        object.__setattr__(self, "pursuers", _frozen(p))
        object.__setattr__(self, "evaders", _frozen(e))
        object.__setattr__(self, "evader_velocities", _frozen(v))
        object.__setattr__(self, "captured", _frozen(c.copy()))
        object.__setattr__(self, "pursuer_speed", check_speed(self.pursuer_speed, "pursuer_speed"))
        object.__setattr__(self, "evader_speed", check_speed(self.evader_speed, "evader_speed"))
        object.__setattr__(self, "time", check_positive(self.time, "time", "s", allow_zero=True))

    @classmethod
    def of_poses(
        cls,
        poses: NDArray[np.float64],
        evader_velocities: NDArray[np.float64],
        captured: NDArray[np.bool_],
        *,
        pursuer_speed: float,
        evader_speed: float,
        box: Box = ARENA,
        time: float = 0.0,
    ) -> MultiState:
        """Snapshot a closed loop's own arrays without re-validating them.

        The multi-evader loop's fast path (the twin of
        :meth:`gutopt.pursuit.PursuitState.of_poses`): ``poses`` (3, P + E), pursuers first,
        must be a finite float64 array with P = ``poses.shape[1] - captured.size`` >= 1,
        ``evader_velocities`` a finite float64 (2, E) array, ``captured`` a bool (E,) array,
        the speeds valid floats [m/s] and ``time`` >= 0 [s] a float. The one check a running
        loop can fail, every robot inside ``box`` (to the single-evader snapshot's
        tolerance), is made; where it fails, the validating constructor runs and raises its
        error. The stored arrays are read-only copies, as the constructor's.

        Returns
        -------
        MultiState
            Equal to ``MultiState(poses[:, :P], poses[:, P:], evader_velocities, captured,
            ...)`` (tested bit for bit).
        """
        p = poses.shape[1] - captured.size
        loose = _loose(box)
        x, y = poses[0], poses[1]
        if not (
            (x.min() >= loose.xmin)
            & (x.max() <= loose.xmax)
            & (y.min() >= loose.ymin)
            & (y.max() <= loose.ymax)
        ):
            return cls(
                poses[:, :p],
                poses[:, p:],
                evader_velocities,
                captured,
                pursuer_speed=pursuer_speed,
                evader_speed=evader_speed,
                box=box,
                time=time,
            )
        state = object.__new__(cls)
        setattr_ = object.__setattr__
        setattr_(state, "pursuers", _frozen(poses[:, :p].copy()))
        setattr_(state, "evaders", _frozen(poses[:, p:].copy()))
        setattr_(state, "evader_velocities", _frozen(evader_velocities.copy()))
        setattr_(state, "captured", _frozen(captured.copy()))
        setattr_(state, "pursuer_speed", pursuer_speed)
        setattr_(state, "evader_speed", evader_speed)
        setattr_(state, "box", box)
        setattr_(state, "time", time)
        return state

    @property
    def n_pursuers(self) -> int:
        """P."""
        return int(self.pursuers.shape[1])

    @property
    def n_evaders(self) -> int:
        """E (captured ones included)."""
        return int(self.evaders.shape[1])

    @property
    def active(self) -> NDArray[np.intp]:
        """Indices of the evaders still free, ascending."""
        return np.flatnonzero(~self.captured)

    @property
    def pursuer_positions(self) -> NDArray[np.float64]:
        """Pursuer positions [m], shape (2, P)."""
        return self.pursuers[:2]

    @property
    def evader_positions(self) -> NDArray[np.float64]:
        """Evader positions [m], shape (2, E)."""
        return self.evaders[:2]

    def distances(self) -> NDArray[np.float64]:
        """Pursuer-to-evader distances [m], shape (P, E)."""
        d = self.pursuer_positions[:, :, None] - self.evader_positions[:, None, :]
        return np.hypot(d[0], d[1])

    def group_state(self, pursuers: NDArray[np.intp], evader: int, time: float) -> PursuitState:
        """Return the single-evader :class:`~gutopt.pursuit.PursuitState` of one group.

        Parameters
        ----------
        pursuers : numpy.ndarray of int
            The group's pursuer indices (non-empty).
        evader : int
            Its evader.
        time : float
            The group's own clock [s] (time since it was formed: the formation radius
            schedule and the decision period run on it).
        """
        pursuer_poses = self.pursuers[:, pursuers]  # a fancy-indexed copy: writeable
        pursuer_poses.setflags(write=False)
        # Values this snapshot validated (the box test of every robot included): stored as
        # PursuitState(...) would store them, without re-checking (tested equal).
        return PursuitState._trusted(
            pursuer_poses,
            self.evaders[:, evader],  # read-only views of validated arrays
            self.evader_velocities[:, evader],
            self.pursuer_speed,
            self.evader_speed,
            self.box,
            float(time),
        )
