"""Generic input checks shared across gutopt; each raises ``ValueError`` naming the problem."""

from __future__ import annotations

import math

__all__ = ["check_choice", "check_positive"]


def check_positive(value: float, name: str, unit: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and > 0 (>= 0 with ``allow_zero``), else raise."""
    bound = ">= 0" if allow_zero else "> 0"
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite number {bound} ({unit}), got {value!r}") from exc
    if not (math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)):
        raise ValueError(f"{name} must be finite and {bound} ({unit}), got {value}")
    return v


def check_choice(value: str, name: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming the allowed values."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value
