"""Position references tracked by the MPC: a fixed point, a moving point, a trajectory."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mpc._validation import as_finite_array

__all__ = ["Reference", "as_reference", "moving_positions"]

ReferenceKind = Literal["point", "moving", "trajectory"]


def _zeros2() -> NDArray[np.float64]:
    zeros = np.zeros(2)
    zeros.setflags(write=False)
    return zeros


def _vector2(value: ArrayLike, name: str) -> NDArray[np.float64]:
    array = as_finite_array(value, name)
    if array.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got shape {array.shape}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False, kw_only=True)
class Reference:
    """A planar position reference over the prediction horizon (world frame).

    Build one with :meth:`point`, :meth:`moving` or :meth:`trajectory`.

    Attributes
    ----------
    kind : {"point", "moving", "trajectory"}
        Which constructor made it.
    position : ndarray
        ``(2,)`` position at prediction step 0 (point, moving), or the ``(2, K)``
        positions at steps 0..K-1 (trajectory) [m].
    velocity : ndarray
        ``(2,)`` constant velocity of a moving point (zero otherwise) [m/s].
    """

    kind: ReferenceKind
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]

    @classmethod
    def point(cls, xy: ArrayLike) -> Reference:
        """Make a fixed point ``xy`` [m], the same at every prediction step."""
        return cls(kind="point", position=_vector2(xy, "xy"), velocity=_zeros2())

    @classmethod
    def moving(cls, xy: ArrayLike, velocity: ArrayLike) -> Reference:
        """Make a point at ``xy`` [m] now, moving with constant ``velocity`` [m/s].

        Prediction step k is at ``xy + k * dt * velocity``.
        """
        return cls(
            kind="moving", position=_vector2(xy, "xy"), velocity=_vector2(velocity, "velocity")
        )

    @classmethod
    def trajectory(cls, positions: ArrayLike) -> Reference:
        """Make a trajectory from a ``(2, horizon + 1)`` array, column k at step k [m]."""
        array = as_finite_array(positions, "positions")
        if array.ndim != 2 or array.shape[0] != 2 or array.shape[1] < 1:
            raise ValueError(f"positions must have shape (2, horizon + 1), got shape {array.shape}")
        array.setflags(write=False)
        return cls(kind="trajectory", position=array, velocity=_zeros2())

    def positions(self, horizon: int, dt: float) -> NDArray[np.float64]:
        """Return the positions at prediction steps 0..horizon, shape ``(2, horizon + 1)`` [m].

        Parameters
        ----------
        horizon : int
            Number of prediction steps N.
        dt : float
            Step length [s].

        Raises
        ------
        ValueError
            If a trajectory's length is not ``horizon + 1``.
        """
        if self.kind == "trajectory":
            if self.position.shape[1] != horizon + 1:
                raise ValueError(
                    f"trajectory reference must have shape (2, {horizon + 1}) for horizon "
                    f"{horizon}, got shape {self.position.shape}"
                )
            return self.position
        return moving_positions(self.position[:, None], self.velocity[:, None], horizon, dt)[
            :, :, 0
        ]


def moving_positions(
    start: NDArray[np.float64], velocity: NDArray[np.float64], horizon: int, dt: float
) -> NDArray[np.float64]:
    """Positions of M points moving at constant velocity, shape ``(2, horizon + 1, M)`` [m].

    Parameters
    ----------
    start : ndarray
        ``(2, M)`` positions at prediction step 0 [m].
    velocity : ndarray
        ``(2, M)`` velocities (zero for a fixed point) [m/s].
    horizon : int
        Number of prediction steps N.
    dt : float
        Step length [s].
    """
    steps = np.arange(horizon + 1) * dt
    return start[:, None, :] + velocity[:, None, :] * steps[None, :, None]


def as_reference(value: Reference | ArrayLike, name: str = "reference") -> Reference:
    """Return ``value`` as a :class:`Reference`; a plain length-2 array is a fixed point.

    Raises
    ------
    ValueError
        If ``value`` is neither a Reference nor a finite length-2 array.
    """
    if isinstance(value, Reference):
        return value
    array = as_finite_array(value, name)
    if array.shape != (2,):
        raise ValueError(
            f"{name} must be a Reference or a length-2 point, got an array of shape {array.shape}"
        )
    return Reference.point(array)
