"""Input checks shared by the pursuit modules: each raises ``ValueError`` naming the problem."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants
from gutopt._validation import check_choice, check_positive
from gutopt.geometry import Box

__all__ = [
    "as_array",
    "as_points",
    "check_choice",
    "check_positive",
    "check_speed",
    "shrunk",
]


def as_array(value: ArrayLike, name: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """Convert ``value`` to a finite float array of the given shape, or raise ``ValueError``.

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        Argument name used in error messages.
    shape : tuple of int or None
        Expected shape; ``None`` accepts any length along that axis.

    Returns
    -------
    numpy.ndarray
        A float64 copy of ``value``.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape, strict=True)
    ):
        wanted = "x".join("N" if s is None else str(s) for s in shape)
        raise ValueError(f"{name} must have shape ({wanted}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def as_points(value: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """Convert ``value`` of shape (2,) or (2, n) to a finite (2, n) float array, or raise."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if arr.shape == (2,):
        arr = np.repeat(arr[:, None], n, axis=1)
    return as_array(arr, name, (2, n))


def check_speed(value: float, name: str) -> float:
    """Return ``value`` as float if it is a speed in (0, MAX_LINEAR_SPEED] m/s, else raise."""
    v = check_positive(value, name, "m/s")
    if not (math.isfinite(v) and 0.0 < v <= constants.MAX_LINEAR_SPEED):
        raise ValueError(
            f"{name} must be a speed in (0, {constants.MAX_LINEAR_SPEED}] m/s, got {value}"
        )
    return v


@functools.lru_cache(maxsize=64)
def shrunk(box: Box, margin: float) -> Box:
    """Return ``box.shrink(margin)`` (``box`` itself for margin 0), cached: boxes are frozen."""
    return box.shrink(margin) if margin > 0.0 else box
