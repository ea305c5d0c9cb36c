"""Rates: the periods of the multirate loop as integer tick counts of the base tick Tu.

Symbols
-------
Tu    : control (torque hold) period, the base tick [s]
Ty    : encoder sampling period [s];  Tr : reference / PTC frame period [s]
T_rls : estimator period [s];  ny, nr, n_rls : Ty, Tr, T_rls in ticks of Tu

Every period is an integer multiple of the one below it (Tu <= Ty <= Tr <= T_rls). A period
given in seconds becomes a tick count here and only here: :func:`ticks` raises unless the
ratio is a positive integer to :data:`TOLERANCE`, and :func:`first_tick_at` places an event
(a fault, a load change) on the tick grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from marc.typed import InputError

__all__ = ["TOLERANCE", "ticks", "first_tick_at", "Rates"]

TOLERANCE = 1e-9
"""Relative tolerance of an integer ratio of two periods (roundoff of decimal periods)."""


def ticks(period: float, base: float, name: str, base_name: str) -> int:
    """``period / base`` as a positive integer, or an error naming both.

    Parameters
    ----------
    period : float
        The longer period [s].
    base : float
        The period it is a multiple of [s].
    name : str
        Dotted key of ``period``, for the message (``timing.Tr``).
    base_name : str
        Dotted key of ``base`` (``timing.Ty``).

    Returns
    -------
    int
        The ratio.

    Raises
    ------
    marc.typed.InputError
        ``timing.Tr: 0.0007 s is not an integer multiple of timing.Ty = 0.0004 s``.
    """
    ratio = period / base
    n = round(ratio) if math.isfinite(ratio) else 0
    if n < 1 or abs(ratio - n) > TOLERANCE * ratio:
        raise InputError(f"{name}: {period:g} s is not an integer multiple of {base_name} = "
                         f"{base:g} s")
    return n


def first_tick_at(time: float, Tu: float) -> int:
    """The first tick k whose time k Tu is at or after ``time`` (to :data:`TOLERANCE`).

    Parameters
    ----------
    time : float
        Instant of an event [s], nonnegative.
    Tu : float
        Base tick [s].

    Returns
    -------
    int
    """
    return math.ceil(time / Tu * (1.0 - TOLERANCE))


@dataclass(frozen=True)
class Rates:
    """The periods of a run as tick counts of Tu.

    Attributes
    ----------
    Tu : float
        Base tick [s].
    ny, nr, n_rls : int
        Ty, Tr and T_rls in ticks of Tu.
    """

    Tu: float
    ny: int
    nr: int
    n_rls: int

    @classmethod
    def from_periods(cls, Tu: float, Ty: float, Tr: float, T_rls: float,
                     where: str = "timing") -> "Rates":
        """Tick counts of periods given in seconds, each a multiple of the one below.

        Parameters
        ----------
        Tu, Ty, Tr, T_rls : float
            The periods [s].
        where : str
            Dotted path of the section holding them, for the message.

        Returns
        -------
        Rates

        Raises
        ------
        marc.typed.InputError
            If Ty is not a multiple of Tu, Tr of Ty or T_rls of Tr.
        """
        ny = ticks(Ty, Tu, f"{where}.Ty", f"{where}.Tu")
        nr = ny * ticks(Tr, Ty, f"{where}.Tr", f"{where}.Ty")
        n_rls = nr * ticks(T_rls, Tr, f"{where}.T_rls", f"{where}.Tr")
        return cls(Tu=Tu, ny=ny, nr=nr, n_rls=n_rls)

    def count(self, name: str) -> int:
        """Ticks of Tu in the period ``name`` (``Tu``, ``Ty``, ``Tr`` or ``T_rls``).

        Parameters
        ----------
        name : str
            The period.

        Returns
        -------
        int
        """
        return {"Tu": 1, "Ty": self.ny, "Tr": self.nr, "T_rls": self.n_rls}[name]
