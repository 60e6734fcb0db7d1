"""Test helpers: the Robotarium v2 simulator step (rps V2.0.0, docs/mpc.md), written here."""

from __future__ import annotations

import numpy as np

DT = 0.033
WHEEL_RADIUS = 0.016
BASE_LENGTH = 0.11
MAX_WHEEL_SPEED = 12.5


def robotarium_step(x: np.ndarray, u: np.ndarray, dt: float = DT) -> np.ndarray:
    """Threshold through the wheels, forward Euler with the old heading, wrap the heading."""
    v, w = float(u[0]), float(u[1])
    phi_l = np.clip(
        (2 * v - BASE_LENGTH * w) / (2 * WHEEL_RADIUS), -MAX_WHEEL_SPEED, MAX_WHEEL_SPEED
    )
    phi_r = np.clip(
        (2 * v + BASE_LENGTH * w) / (2 * WHEEL_RADIUS), -MAX_WHEEL_SPEED, MAX_WHEEL_SPEED
    )
    v = WHEEL_RADIUS * (phi_l + phi_r) / 2
    w = WHEEL_RADIUS * (phi_r - phi_l) / BASE_LENGTH
    out = np.array([x[0] + dt * v * np.cos(x[2]), x[1] + dt * v * np.sin(x[2]), x[2] + dt * w])
    out[2] = np.arctan2(np.sin(out[2]), np.cos(out[2]))
    return out


def wheel_speeds(u: np.ndarray) -> np.ndarray:
    """Unthresholded wheel speeds (phi_l, phi_r) in rad/s of a (v, omega) command."""
    v, w = float(u[0]), float(u[1])
    return np.array(
        [
            (2 * v - BASE_LENGTH * w) / (2 * WHEEL_RADIUS),
            (2 * v + BASE_LENGTH * w) / (2 * WHEEL_RADIUS),
        ]
    )
