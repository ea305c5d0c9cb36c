"""The size limits of ``marc frf``, checked before anything runs: its line count, ticks
(:data:`marc.runs.limits.MAX_RUN_TICKS`, the limit of a run) and line amplitude; and
the error of an amplitude predicted to saturate the drive."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from marc.config import ScenarioError
from marc.runs.limits import MAX_RUN_TICKS

if TYPE_CHECKING:                                  # frf imports this module
    from marc.studies.frf import FrfOptions

__all__ = ["MAX_LINES", "check_grid", "check_size", "refuse_saturation"]

MAX_LINES = 10_000
"""Most lines of a measurement grid (``--points-per-decade`` over the band)."""


def check_grid(f0: float, f1: float, points_per_decade: int, Tu: float) -> float:
    """The shortest period [s] the grid's spacing asks for, checked against the limits.

    Parameters
    ----------
    f0, f1 : float
        The band [Hz] (checked: 0 < f0 < f1).
    points_per_decade : int
        Lines per decade (checked: a whole number >= 1).
    Tu : float
        Control period [s].

    Returns
    -------
    float
        1 / (f0 (10^(1/ppd) - 1)) [s], the resolution the grid needs.

    Raises
    ------
    ScenarioError
        ``points_per_decade (--points-per-decade): ...`` over :data:`MAX_LINES` lines;
        ``band_hz (--band): ...`` if that period has more than MAX_RUN_TICKS ticks of Tu.
    """
    lines = points_per_decade * math.log10(f1 / f0)
    if lines > MAX_LINES:
        raise ScenarioError(f"points_per_decade (--points-per-decade): {points_per_decade} "
                            f"makes {lines:.3g} lines over {f0:g}-{f1:g} Hz; expected at most "
                            f"{MAX_LINES} lines")
    # the resolution 1 / period is at most the smallest spacing and at most f0 itself (at
    # 3 lines a decade or fewer the spacing exceeds f0, and f0 would round to 0 Hz)
    at_least = 1.0 / (f0 * min(1.0, 10.0 ** (1.0 / points_per_decade) - 1.0))
    if not at_least / Tu <= MAX_RUN_TICKS:
        raise ScenarioError(f"band_hz (--band): f0 = {f0:g} Hz at {points_per_decade} lines "
                            f"per decade needs a period of {at_least:.3g} s, over the run "
                            f"limit of {MAX_RUN_TICKS:.3g} ticks of Tu = {Tu:g} s; raise f0 "
                            f"or lower --points-per-decade")
    return at_least


def check_size(periods: int, period: float, Tu: float, tests: int, amplitude: float,
               u_max: float) -> None:
    """Refuse a measurement over the run limit of ticks or a line amplitude beyond the
    drive's torque bound.

    Parameters
    ----------
    periods : int
        Periods averaged (one more is discarded).
    period : float
        The grid's period [s].
    Tu : float
        Control period [s].
    tests : int
        Simulations of the measurement.
    amplitude : float
        Plant-input line amplitude at f1 [N m].
    u_max : float
        The drive's torque bound [N m] (the smallest of the plants measured).

    Raises
    ------
    ScenarioError
        ``periods (--periods): ...`` or ``torque_amplitude (--amplitude): ...``.
    """
    ticks = tests * round(period / Tu) * (periods + 1)
    if ticks > MAX_RUN_TICKS:
        raise ScenarioError(f"periods (--periods): {periods} periods of {period:g} s in "
                            f"{tests} tests make {ticks:.3g} ticks, over the run limit of "
                            f"{MAX_RUN_TICKS:.3g}; lower --periods or --points-per-decade, or "
                            f"raise the band's f0")
    if not amplitude <= u_max:
        raise ScenarioError(f"torque_amplitude (--amplitude): {amplitude:g} N m is beyond the "
                            f"drive's torque bound u_max = {u_max:g} N m")


def refuse_saturation(key: str, options: FrfOptions, kind: str, theta0: float, name: str,
                      peak: float, lead: float, limit: float) -> None:
    """Raise the one-line error of a test amplitude whose predicted command ``peak`` [N m]
    exceeds the drive's ``limit`` [N m] (``key``: ``input`` or ``reference``)."""
    field, flag, amp, unit = (("torque_amplitude", "--amplitude", options.torque_amplitude,
                               "N m at the top line") if key == "input" else
                              ("reference_amplitude", "--reference-amplitude",
                               options.reference_amplitude, "rad per line"))
    raise ScenarioError(
        f"{field} ({flag}): {amp:g} {unit} saturates the drive in the {key} test of {name} on "
        f"the {kind} plant at theta0 = {math.degrees(theta0):g} deg: the command is predicted to "
        f"peak at {peak:.3g} N m, beyond the limit {limit:.3g} N m, led by the line at "
        f"{lead:g} Hz (lower the amplitude, or pass --allow-saturation)")
