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
    xy = (poses[:2] - CENTRE[:, None]) / POSITION_SCALE[:, None]
    v = velocities / constants.MAX_LINEAR_SPEED
    lim = OBSERVATION_LIMITS
    p, s = lim["position"], lim["velocity"]
    return np.clip(xy, -p, p), np.clip(v, -s, s)


def observations(
    poses: NDArray[np.float64],
    velocities: NDArray[np.float64],
    time_fraction: float,
    observers: NDArray[np.intp],
) -> NDArray[np.float32]:
    """Observations of the robots ``observers`` (module notes), shape (len(observers), 4n + 7).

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
    n_robots = poses.shape[1]
    n = n_robots - 1
    xy, v = _normalised(poses, velocities)
    rel_lim = OBSERVATION_LIMITS["relative"]
    out = np.empty((len(observers), 4 * n + 7), dtype=np.float32)
    heading = poses[2]
    for row, i in enumerate(observers):
        # The others in observation order: for a pursuer the evader first, then the other
        # pursuers; for the evader, the pursuers.
        others = np.r_[n, np.delete(np.arange(n), i)] if i < n else np.arange(n)
        rel = np.clip(xy[:, others] - xy[:, i : i + 1], -rel_lim, rel_lim)
        block = np.vstack((rel, v[:, others])).T.ravel()
        out[row, :6] = (xy[0, i], xy[1, i], np.cos(heading[i]), np.sin(heading[i]), *v[:, i])
        out[row, 6 : 6 + block.size] = block
        out[row, -1] = min(max(time_fraction, 0.0), 1.0)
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
