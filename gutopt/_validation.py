"""Generic input checks shared across gutopt; each raises ``ValueError`` naming the problem."""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["check_choice", "check_integer", "check_positive"]


def check_positive(value: float, name: str, unit: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and > 0 (>= 0 with ``allow_zero``), else raise.

    Real numbers only: numpy scalars (and 0-d numeric arrays) are accepted; strings (even
    ``"1.05"``), booleans and None are not.
    """
    bound = ">= 0" if allow_zero else "> 0"
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number {bound} ({unit}), got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)):
        raise ValueError(f"{name} must be finite and {bound} ({unit}), got {value}")
    return v


def check_integer(value: int, name: str, minimum: int | None = None) -> int:
    """Return ``value`` as a Python int (numpy integers accepted) if ``>= minimum``, else raise.

    Booleans, floats (even ``3.0``), strings and None are refused.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {out}")
    return out


def check_choice(value: str, name: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices`` (a string), else raise naming them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value
