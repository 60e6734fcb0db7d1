"""Observations and global state of the pursuit-evasion environment (numpy only).

Every quantity is normalised: positions by the arena's half extents (x / 1.6 m, y / 1.0 m,
from the arena's centre), velocities by the robots' top speed 0.2 m/s, time by the step
limit. An agent's observation (float32, length ``4 n + 7`` for ``n`` pursuers) is, in order:

========================  ======  =====================================================
entries                   count   what
========================  ======  =====================================================
self                      6       x, y, cos(theta), sin(theta), vx, vy
pursuer: the evader       4       dx, dy (evader minus self), vx, vy (the evader's)
pursuer: other pursuers   4(n-1)  dx, dy, vx, vy per other pursuer, in index order
evader: the pursuers      4n      dx, dy, vx, vy per pursuer, in index order
time                      1       elapsed steps / step limit, in [0, 1]
========================  ======  =====================================================

Velocities are the robots' executed planar velocities over the last control step (the
displacement over 0.033 s; zero after a reset). Absolute positions are clipped to +-2
(a robot far outside the walls, possible with the filter off), relative ones to +-4 and
velocities to +-1, so every observation lies in its space. The global state (for
centralised critics) is every robot's ``x, y, cos, sin, vx, vy``, pursuers first, then
the time: ``6 (n + 1) + 1`` entries.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.envs.core import CENTRE, POSITION_SCALE

__all__ = ["OBSERVATION_LIMITS", "observation_bounds", "observations", "state", "state_bounds"]

#: Clip limits of the three kinds of entries: absolute position, relative position, velocity.
OBSERVATION_LIMITS = {"position": 2.0, "relative": 4.0, "velocity": 1.0}


def _normalised(
    poses: NDArray[np.float64], velocities: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normalised, clipped positions and velocities; any leading axes, then (rows, robots)."""
    xy = (poses[..., :2, :] - CENTRE[:, None]) / POSITION_SCALE[:, None]
    v = velocities / constants.MAX_LINEAR_SPEED
    lim = OBSERVATION_LIMITS
    p, s = lim["position"], lim["velocity"]
    return np.clip(xy, -p, p), np.clip(v, -s, s)


@lru_cache(maxsize=64)
def _others(n: int, observers: tuple[int, ...]) -> NDArray[np.intp]:
    """Return each observer's others (rows) in observation order.

    A pursuer sees the evader, then the other pursuers; the evader sees the pursuers.
    """
    rows = [[n, *(j for j in range(n) if j != i)] if i < n else list(range(n)) for i in observers]
    out = np.array(rows, dtype=np.intp).reshape(len(observers), n)
    out.flags.writeable = False
    return out


def observations(
    poses: NDArray[np.float64],
    velocities: NDArray[np.float64],
    time_fraction: float | NDArray[np.float64],
    observers: NDArray[np.intp],
) -> NDArray[np.float32]:
    """Observations of the robots ``observers`` (module notes), shape (len(observers), 4n + 7).

    Several environments at once: give ``poses`` (E, 3, n + 1), ``velocities`` (E, 2, n + 1)
    and ``time_fraction`` (E,); the result is (E, len(observers), 4n + 7), row ``e`` equal
    to the call on environment ``e`` alone (element-wise arithmetic only).

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, n + 1)
        Poses [m, m, rad], pursuers first, the evader last.
    velocities : numpy.ndarray, shape (2, n + 1)
        Executed planar velocities [m/s].
    time_fraction : float
        Elapsed steps over the step limit.
    observers : numpy.ndarray of int
        Robot indices (``n`` is the evader).
    """
    n = poses.shape[-1] - 1
    idx = np.asarray(observers, dtype=np.intp)
    others = _others(n, tuple(int(i) for i in idx))
    xy, v = _normalised(poses, velocities)
    rel_lim = OBSERVATION_LIMITS["relative"]
    lead = poses.shape[:-2]
    m = len(idx)
    out = np.empty((*lead, m, 4 * n + 7), dtype=np.float32)
    heading = poses[..., 2, idx]
    out[..., 0] = xy[..., 0, idx]
    out[..., 1] = xy[..., 1, idx]
    out[..., 2] = np.cos(heading)
    out[..., 3] = np.sin(heading)
    out[..., 4] = v[..., 0, idx]
    out[..., 5] = v[..., 1, idx]
    # (..., 2, m, n): every observer's others, relative to it; then (dx, dy, vx, vy) per other
    rel = np.clip(xy[..., :, others] - xy[..., :, idx, None], -rel_lim, rel_lim)
    vel = v[..., :, others]
    block = np.stack(
        (rel[..., 0, :, :], rel[..., 1, :, :], vel[..., 0, :, :], vel[..., 1, :, :]), axis=-1
    )
    out[..., 6 : 6 + 4 * n] = block.reshape(*lead, m, 4 * n)
    fraction = np.clip(np.asarray(time_fraction, dtype=float), 0.0, 1.0)
    out[..., -1] = fraction[..., None]
    return out


def observation_bounds(n_pursuers: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(low, high)`` of one agent's observation (the clip limits of the module notes)."""
    lim = OBSERVATION_LIMITS
    self_high = [lim["position"], lim["position"], 1.0, 1.0, 1.0, 1.0]
    other_high = [lim["relative"], lim["relative"], 1.0, 1.0] * n_pursuers
    high = np.array([*self_high, *other_high, 1.0], dtype=np.float32)
    low = -high
    low[-1] = 0.0
    return low, high


def state(
    poses: NDArray[np.float64], velocities: NDArray[np.float64], time_fraction: float
) -> NDArray[np.float32]:
    """Return the global state: every robot's ``x, y, cos, sin, vx, vy``, then the time fraction."""
    xy, v = _normalised(poses, velocities)
    rows = np.vstack((xy, np.cos(poses[2]), np.sin(poses[2]), v)).T.ravel()
    return np.append(rows, min(max(time_fraction, 0.0), 1.0)).astype(np.float32)


def state_bounds(n_robots: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(low, high)`` of the global state."""
    p = OBSERVATION_LIMITS["position"]
    high = np.array([p, p, 1.0, 1.0, 1.0, 1.0] * n_robots + [1.0], dtype=np.float32)
    low = -high
    low[-1] = 0.0
    return low, high
