"""Checks of function arguments with one-line errors: ``name = value: expected ...``."""

from __future__ import annotations

import math

__all__ = ["require", "positive", "nonnegative", "whole_multiple"]


def require(name: str, value: object, ok: bool, expected: str) -> None:
    """Raise ValueError naming ``name``, its ``value`` and what was ``expected`` unless ``ok``."""
    if not ok:
        raise ValueError(f"{name} = {value!r}: expected {expected}")


def positive(name: str, value: float) -> None:
    """Require a finite ``value`` > 0 for the argument ``name``."""
    require(name, value, math.isfinite(value) and value > 0.0, "a finite number > 0")


def nonnegative(name: str, value: float) -> None:
    """Require a finite ``value`` >= 0 for the argument ``name``."""
    require(name, value, math.isfinite(value) and value >= 0.0, "a finite number >= 0")


def whole_multiple(name: str, duration: float, Tu: float) -> int:
    """The whole number of periods ``Tu`` in ``duration`` (argument ``name``), or raise."""
    positive("Tu", Tu)
    positive(name, duration)
    n = round(duration / Tu)
    require(name, duration, n >= 1 and math.isclose(n * Tu, duration, rel_tol=1e-9),
             f"a whole multiple of Tu = {Tu!r} s")
    return n
