"""Input checks of :mod:`gutopt` and :mod:`experiments`: one module, one message style.

Every check returns the value it accepted, normalised (a Python ``int`` or ``float``, a
float64 array), or raises :class:`InvalidValue`, a ``ValueError`` whose message names the
argument, what was expected and what was given::

    f"{name} must be {expectation}, got {value!r}"

e.g. ``evader_speed must be a number in (0, 0.2] (m/s), got 0.25``. Long values are shortened
(:mod:`reprlib`) and arrays are described by their shape where the shape is the problem.
:func:`cli_type` turns a check into an ``argparse`` type, so the command lines report bad
options in the same words.
"""

from __future__ import annotations

import argparse
import math
import numbers
import reprlib
from collections.abc import Callable
from typing import Any, NoReturn, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants

__all__ = [
    "InvalidValue",
    "all_finite",
    "as_array",
    "as_points",
    "check_choice",
    "check_distinct",
    "check_flag",
    "check_instance",
    "check_integer",
    "check_number",
    "check_positive",
    "check_probability",
    "check_speed",
    "cli_type",
]

T = TypeVar("T")

_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 80


def _shown(value: object) -> str:
    if isinstance(value, np.generic):  # np.float64(0.25) -> 0.25
        value = value.item()
    return _REPR.repr(value)


class InvalidValue(ValueError):
    """A bad argument: ``f"{name} must be {expectation}, got {value!r}"``.

    Attributes
    ----------
    name : str
        The argument.
    expectation : str
        What it must be, e.g. ``"an integer >= 1"``.
    value : object
        What was given.
    """

    def __init__(self, name: str, expectation: str, value: object, *, shown: str | None = None):
        self.name, self.expectation, self.value = name, expectation, value
        super().__init__(f"{name} must be {expectation}, got {shown or _shown(value)}")


def fail(name: str, expectation: str, value: object, *, shown: str | None = None) -> NoReturn:
    """Raise :class:`InvalidValue` (``shown`` replaces the value's repr, e.g. a shape)."""
    raise InvalidValue(name, expectation, value, shown=shown)


def _unit(unit: str | None) -> str:
    return f" ({unit})" if unit else ""


def _range(
    minimum: float | None, maximum: float | None, open_minimum: bool, open_maximum: bool = False
) -> str:
    low, high = "(" if open_minimum else "[", ")" if open_maximum else "]"
    if minimum is not None and maximum is not None:
        return f"in {low}{minimum:g}, {maximum:g}{high}"
    if minimum is not None:
        return f"{'>' if open_minimum else '>='} {minimum:g}"
    if maximum is not None:
        return f"{'<' if open_maximum else '<='} {maximum:g}"
    return ""


def check_integer(
    value: object, name: str, minimum: int | None = None, maximum: int | None = None
) -> int:
    """Return ``value`` as a Python int if it is an integer in ``[minimum, maximum]``.

    Numpy integers are accepted; booleans, floats (even ``3.0``), strings and None are not.
    """
    if not isinstance(value, bool | np.bool_) and isinstance(value, numbers.Integral):
        out = int(value)
        if (minimum is None or out >= minimum) and (maximum is None or out <= maximum):
            return out
    bounds = _range(minimum, maximum, open_minimum=False)
    fail(name, f"an integer {bounds}".rstrip(), value)


def check_number(
    value: object,
    name: str,
    unit: str | None = None,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    open_minimum: bool = False,
    open_maximum: bool = False,
) -> float:
    """Return ``value`` as a float if it is a finite real number in the given range.

    Parameters
    ----------
    value : object
        The input. Numpy scalars and 0-d numeric arrays are accepted; strings (even
        ``"1.05"``), booleans and None are not.
    name : str
        The argument, for the message.
    unit : str, optional
        Unit shown in the message, e.g. ``"m/s"``.
    minimum, maximum : float, optional
        Bounds, inclusive unless ``open_minimum`` / ``open_maximum``.
    open_minimum, open_maximum : bool
        Require ``value > minimum`` (``value < maximum``) instead of ``>=`` (``<=``).
    """
    number = value
    if isinstance(number, np.ndarray) and number.ndim == 0 and number.dtype.kind in "iuf":
        number = number.item()
    if not isinstance(number, bool | np.bool_) and isinstance(number, numbers.Real):
        out = float(number)
        if (
            math.isfinite(out)
            and (minimum is None or (out > minimum if open_minimum else out >= minimum))
            and (maximum is None or (out < maximum if open_maximum else out <= maximum))
        ):
            return out
    # The message is built on the failure path only: the checks run every control step.
    bounds = _range(minimum, maximum, open_minimum, open_maximum)
    fail(name, (f"a number {bounds}" if bounds else "a finite number") + _unit(unit), value)


def check_positive(
    value: object, name: str, unit: str | None = None, *, allow_zero: bool = False
) -> float:
    """Return ``value`` as a float if it is finite and > 0 (>= 0 with ``allow_zero``)."""
    return check_number(value, name, unit, minimum=0.0, open_minimum=not allow_zero)


def check_probability(value: object, name: str) -> float:
    """Return ``value`` as a float if it lies strictly between 0 and 1 (a level, a confidence)."""
    return check_number(value, name, minimum=0.0, maximum=1.0, open_minimum=True, open_maximum=True)


def check_speed(value: object, name: str) -> float:
    """Return ``value`` as a float if it is a speed in (0, MAX_LINEAR_SPEED] m/s."""
    return check_number(
        value, name, "m/s", minimum=0.0, maximum=constants.MAX_LINEAR_SPEED, open_minimum=True
    )


def check_choice(value: object, name: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices`` (a string)."""
    if not isinstance(value, str) or value not in choices:
        fail(name, f"one of {choices}", value)
    return value


def check_distinct(value: object, name: str) -> tuple[Any, ...]:
    """Return a list, tuple or single value as a non-empty tuple without repeated values."""
    items = tuple(value) if isinstance(value, list | tuple) else (value,)
    if not items or len(set(items)) != len(items):
        fail(name, "a non-empty sequence that does not repeat a value", value)
    return items


def check_flag(value: object, name: str) -> bool:
    """Return ``value`` as a Python bool if it is ``True`` or ``False`` (numpy bools too)."""
    if not isinstance(value, bool | np.bool_):
        fail(name, "True or False", value)
    return bool(value)


def check_instance(value: object, name: str, kind: type[T], what: str | None = None) -> T:
    """Return ``value`` if it is an instance of ``kind`` (``what`` names it in the message)."""
    if not isinstance(value, kind):
        article = "an" if kind.__name__[0] in "AEIOU" else "a"
        fail(name, what or f"{article} {kind.__name__}", value)
    return value


#: Up to this many entries :func:`all_finite` checks in Python (below, faster than numpy).
_SMALL = 64


def all_finite(array: NDArray[np.float64]) -> bool:
    """Whether every entry of a float array is finite (no NaN, no inf).

    ``bool(numpy.isfinite(array).all())``; on small arrays (the closed loop's, a few dozen
    entries) a Python pass over the values, which costs a fraction of numpy's reduction.
    """
    if array.size <= _SMALL:
        return all(map(math.isfinite, array.ravel().tolist()))
    return bool(np.isfinite(array).all())


def as_array(
    value: ArrayLike, name: str, shape: tuple[int | None, ...], *, nonempty: bool = False
) -> NDArray[np.float64]:
    """Convert ``value`` to a finite float array of the given shape.

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        The argument, for the message.
    shape : tuple of int or None
        Expected shape; ``None`` accepts any length along that axis.
    nonempty : bool
        Require a length >= 1 along the ``None`` axes.

    Returns
    -------
    numpy.ndarray
        A float64 copy of ``value``.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        fail(name, _shape_expectation(shape, nonempty), value)
    if arr.ndim != len(shape) or any(
        (got != want) if want is not None else (nonempty and got < 1)
        for got, want in zip(arr.shape, shape, strict=True)
    ):
        fail(name, _shape_expectation(shape, nonempty), value, shown=f"shape {arr.shape}")
    if not all_finite(arr):
        fail(name, _shape_expectation(shape, nonempty), value, shown=_shown(arr.tolist()))
    return arr


def _shape_expectation(shape: tuple[int | None, ...], nonempty: bool) -> str:
    wanted = "(" + ", ".join("N" if s is None else str(s) for s in shape)
    expectation = f"a finite array of shape {wanted}{',' if len(shape) == 1 else ''})"
    return expectation + (", N >= 1" if nonempty else "")


def as_points(value: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """Convert ``value`` of shape (2,) or (2, n) to a finite (2, n) float array."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        fail(name, f"a finite array of shape (2,) or (2, {n})", value)
    if arr.shape == (2,):
        arr = np.repeat(arr[:, None], n, axis=1)
    return as_array(arr, name, (2, n))


def cli_type(
    convert: Callable[[str], Any], check: Callable[..., T], **options: Any
) -> Callable[[str], T]:
    """Make an ``argparse`` type: ``check(convert(text), name, **options)``, errors reworded.

    argparse names the option itself (``argument --ratio: must be a number > 0, got '0'``),
    so the message keeps the check's expectation and shows the text as typed.

    Parameters
    ----------
    convert : callable
        ``int`` or ``float``: text to value (a text it cannot convert is refused in the
        check's words).
    check : callable
        One of the checks above.
    **options
        Further arguments of ``check`` (``minimum=1``, ``unit="m"``, ...).
    """

    def parse(text: str) -> T:
        try:
            value = convert(text)
        except ValueError:
            value = text  # not a number: refused below in the check's words
        try:
            return check(value, "value", **options)
        except InvalidValue as exc:
            raise argparse.ArgumentTypeError(f"must be {exc.expectation}, got {text!r}") from None

    parse.__name__ = getattr(check, "__name__", "value")
    return parse
