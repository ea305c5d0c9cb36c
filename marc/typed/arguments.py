"""Checks of function arguments with one-line errors that name the argument, its value with
its unit, and what was expected: ``NAME: VALUE UNIT must be positive``."""

from __future__ import annotations

import math

__all__ = ["quantity", "require", "finite", "positive", "nonnegative", "whole_multiple"]


def quantity(value: object, unit: str) -> str:
    """``value`` with its ``unit`` (if any), for a message."""
    return f"{value!r} {unit}" if unit else repr(value)


def require(name: str, value: object, ok: bool, expected: str) -> None:
    """Raise ValueError ``NAME = VALUE: expected EXPECTED`` unless ``ok``."""
    if not ok:
        raise ValueError(f"{name} = {value!r}: expected {expected}")


def finite(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as a float if it is a finite number.

    Parameters
    ----------
    name : str
        The argument, first in the message.
    value : float
        Its value.
    unit : str, optional
        Its unit, for the message.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        ``NAME: VALUE UNIT must be a finite number`` (or ``must be a number``).
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {value!r} must be a number") from None
    if not math.isfinite(number):
        raise ValueError(f"{name}: {quantity(number, unit)} must be a finite number")
    return number


def positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as a float if it is finite and > 0 (else ValueError
    ``NAME: VALUE UNIT must be positive``)."""
    number = finite(name, value, unit)
    if number <= 0.0:
        raise ValueError(f"{name}: {quantity(number, unit)} must be positive")
    return number


def nonnegative(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as a float if it is finite and >= 0 (else ValueError
    ``NAME: VALUE UNIT must be >= 0``)."""
    number = finite(name, value, unit)
    if number < 0.0:
        raise ValueError(f"{name}: {quantity(number, unit)} must be >= 0")
    return number


def whole_multiple(name: str, duration: float, Tu: float) -> int:
    """The whole number of periods ``Tu`` [s] in ``duration`` [s] (argument ``name``), or
    ValueError."""
    positive("Tu", Tu, "s")
    positive(name, duration, "s")
    n = round(duration / Tu)
    require(name, duration, n >= 1 and math.isclose(n * Tu, duration, rel_tol=1e-9),
             f"a whole multiple of Tu = {Tu!r} s")
    return n
