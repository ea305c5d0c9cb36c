"""A reference read from a CSV file of t, theta and optionally its derivatives, interpolated
by a cubic spline (see :mod:`marc.sim.references` for the interface)."""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from marc.config.reference import MAX_ANGLE_DEG, MAX_TIME
from marc.sim.inputs import Limit, check_samples, read_columns
from marc.sim.references import Reference, Samples, inside

if TYPE_CHECKING:                # scipy.interpolate costs every run 0.3 s to import: a
    from scipy.interpolate import PPoly           # CSV reference imports it when it is read

__all__ = ["Tabulated"]


_REFERENCE_COLUMNS = {
    "t": {"s": 1.0, "ms": 1e-3},
    "theta": {"rad": 1.0, "deg": math.pi / 180.0},
    "omega": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "alpha": {"rad/s^2": 1.0, "rad/s2": 1.0, "deg/s^2": math.pi / 180.0,
              "deg/s2": math.pi / 180.0},
}

_LIMITS = {
    "t": Limit(MAX_TIME, "s", "116 days: beyond any run marc allows"),
    "theta": Limit(math.radians(MAX_ANGLE_DEG), "rad",
                   f"{MAX_ANGLE_DEG:g} deg, ten turns; a table tilts by less than one"),
    "omega": Limit(math.radians(1e5), "rad/s", "1e5 deg/s, a ramp's limit: 278 turns a "
                   "second, beyond any motor of a tilting table"),
    "alpha": Limit(math.radians(1e8), "rad/s^2", "1e8 deg/s^2: 5 N m on 3e-6 kg m^2, far "
                   "beyond any table"),
}
"""Largest magnitude of each column [SI units]: a table beyond them is refused at load,
not left to overflow in the spline or the loop."""

_UNITS = {"theta": "rad", "omega": "rad/s", "alpha": "rad/s^2"}


def _checked(spline: PPoly, source: str, t: np.ndarray, name: str) -> PPoly:
    """``spline`` if its coefficients are finite, else a ValueError naming the first
    interval whose are not."""
    bad = np.flatnonzero(~np.isfinite(spline.c).all(axis=0))
    if bad.size:
        i = bad[0]
        raise ValueError(f"{source}: between t = {float(t[i])!r} s and "
                         f"{float(t[i + 1])!r} s, the cubic spline of {name} overflows "
                         f"(samples {t[i + 1] - t[i]:g} s apart); expected samples far enough "
                         f"apart for the change between them")
    return spline


def _spline(source: str, t: np.ndarray, y: np.ndarray, name: str) -> PPoly:
    """The not-a-knot cubic spline through (t, y), its failures (a slope that overflows: two
    samples too close for their change) as one ValueError naming the place."""
    from scipy.interpolate import CubicSpline
    with np.errstate(all="ignore"):
        slope = np.diff(y) / np.diff(t)
        try:
            spline = CubicSpline(t, y)
        except (ValueError, np.linalg.LinAlgError) as exc:
            bad = np.flatnonzero(~np.isfinite(slope))
            if not bad.size:
                i = int(np.argmin(np.diff(t)))
                raise ValueError(f"{source}: the cubic spline of {name} cannot be built "
                                 f"({exc}); its closest samples are between t = "
                                 f"{float(t[i])!r} s and {float(t[i + 1])!r} s; expected "
                                 f"samples far enough apart for the change between them"
                                 ) from None
            i = bad[0]
            raise ValueError(f"{source}: between t = {float(t[i])!r} s and "
                             f"{float(t[i + 1])!r} s, {name} changes by "
                             f"{y[i + 1] - y[i]:g} {_UNITS[name]}: its slope overflows; "
                             f"expected samples far enough apart for the change between "
                             f"them") from None
    return _checked(spline, source, t, name)


@dataclass(frozen=True, eq=False)
class Tabulated(Reference):
    """Reference through tabulated samples, by cubic spline.

    theta_d is :class:`scipy.interpolate.CubicSpline` through (t, theta), with not-a-knot
    ends: twice continuously differentiable, so alpha_d has no jumps at the samples (PCHIP
    is only once, and alpha_d would jump at every sample), and exact for cubics. A smooth
    table is reproduced to O(h^4) in angle, O(h^3) in velocity and O(h^2) in acceleration
    (h the sample spacing); a table with corners can overshoot between samples.
    omega_d is the spline through ``omega`` if given, else the derivative of theta's
    spline; alpha_d is the spline through ``alpha`` if given, else the derivative of
    omega_d's spline. Not periodic: before t[0] (and so before t = 0) it holds theta[0]'s
    angle and after t[-1] theta[-1]'s, both at rest.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s], strictly increasing, t[0] >= 0, n >= 4.
    theta : ndarray, shape (n,)
        Angles [rad].
    omega : ndarray, shape (n,), or None
        Velocities [rad/s], or None to differentiate theta's spline.
    alpha : ndarray, shape (n,), or None
        Accelerations [rad/s^2], or None to differentiate omega_d's spline.
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray | None = None
    alpha: np.ndarray | None = None
    _splines: tuple[PPoly, PPoly, PPoly] = field(init=False, repr=False)

    MIN_ROWS = 4
    """Fewest samples: a not-a-knot cubic spline's."""

    def __post_init__(self) -> None:
        columns = {name: getattr(self, name) for name in ("t", "theta", "omega", "alpha")}
        columns = {name: np.array(v, dtype=float) for name, v in columns.items()
                   if v is not None}
        t = columns.pop("t")
        check_samples("Tabulated", t, columns, self.MIN_ROWS, lambda i: f"row {i}", _LIMITS)
        if t[0] < 0.0:
            raise ValueError(f"Tabulated: row 0, column t: {float(t[0])!r} s must be >= 0 (a "
                             f"reference holds its t = 0 value before t = 0)")
        for name, value in {"t": t, **columns}.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        splines = {"theta": _spline("Tabulated", t, columns["theta"], "theta")}
        for name, of in (("omega", "theta"), ("alpha", "omega")):
            if name in columns:
                splines[name] = _spline("Tabulated", t, columns[name], name)
            else:
                with np.errstate(all="ignore"):
                    splines[name] = _checked(splines[of].derivative(), "Tabulated", t,
                                             f"{name} (the derivative of {of}'s)")
        object.__setattr__(self, "_splines", tuple(splines.values()))

    @classmethod
    def from_csv(cls, path: str | Path, text: str | None = None) -> "Tabulated":
        """Read a reference from a CSV file.

        The header names a ``t`` and a ``theta`` column and optionally ``omega`` and
        ``alpha``, each with an optional unit (see :mod:`marc.sim.inputs`): t in s (default)
        or ms, theta in rad (default) or deg, omega in rad/s or deg/s, alpha in rad/s^2 or
        deg/s^2 (also written rad/s2, deg/s2); for example ``t,theta_deg`` or
        ``t [s], theta [deg], omega [deg/s]``. Values are converted to SI.

        Parameters
        ----------
        path : str or Path
            The file: a regular file of at most 64 MiB.
        text : str, optional
            Its text, read already (a scenario's table travels with it to workers).

        Returns
        -------
        Tabulated

        Raises
        ------
        ValueError
            One line naming the file, and the line and column where there is one (see
            :func:`marc.sim.inputs.read_columns`), also for fewer than 4 rows, a first
            time below 0, a value beyond its column's limit (ten turns, 1e5 deg/s, 1e8
            deg/s^2, 1e7 s) and samples so close that the spline overflows.
        """
        data = read_columns(path, _REFERENCE_COLUMNS, ("t", "theta"), cls.MIN_ROWS, text,
                            _LIMITS)
        if data["t"][0] < 0.0:
            raise ValueError(f"{path}: first row, column t: {float(data['t'][0])!r} s must be "
                             f">= 0 (a reference holds its t = 0 value before t = 0)")
        try:
            return cls(**data)
        except ValueError as exc:
            raise ValueError(f"{path}: {str(exc).removeprefix('Tabulated: ')}") from None

    @property
    def period(self) -> None:
        """None: a table is not periodic."""
        return None

    def reversal_times(self, t_end: float) -> np.ndarray:
        """Instants in (0, t_end) where the velocity changes sign [s].

        The roots of omega_d's spline (:meth:`scipy.interpolate.PPoly.roots`, exact) split
        the table into stretches of one sign; a reversal is where a stretch starts whose
        sign is opposite to the last non-zero one (after a stretch of zero velocity: where
        the motion restarts, as :class:`marc.trajectory.SCurve` counts a dwell). A stretch
        whose velocity is below 1e-9 of the table's largest counts as zero, so a velocity
        that touches zero is no reversal.

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            The instants [s], ascending.
        """
        velocity = self._splines[1]
        t0, t1 = self.t[0], self.t[-1]
        roots = velocity.roots(extrapolate=False)
        roots = np.unique(roots[np.isfinite(roots) & (roots > t0) & (roots < t1)])
        edges = np.concatenate(([t0], roots, [t1]))
        middle = velocity(0.5 * (edges[:-1] + edges[1:]))
        scale = max(np.max(np.abs(velocity(self.t))), np.max(np.abs(middle)))
        # a stretch whose velocity is rounding error (between the two roots a touch of zero
        # can split into) is at rest
        signs = np.where(np.abs(middle) > 1e-9 * scale, np.sign(middle), 0.0)
        moving = np.flatnonzero(signs)
        starts = moving[1:][signs[moving[1:]] != signs[moving[:-1]]]
        return inside(edges[starts], t_end)

    def sample(self, t: np.ndarray) -> Samples:
        """Evaluate the reference at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s], any real values.

        Returns
        -------
        theta_d, omega_d, alpha_d : ndarray, shape of ``t``
            Angle [rad], velocity [rad/s] and acceleration [rad/s^2].
        """
        t = np.asarray(t, dtype=float)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        clipped = np.clip(t, self.t[0], self.t[-1])
        theta, omega, alpha = self._splines
        return (theta(clipped), np.where(inside, omega(clipped), 0.0),
                np.where(inside, alpha(clipped), 0.0))
