"""A reference read from a CSV file of t, theta and optionally its derivatives, interpolated
by a cubic spline (see :mod:`marc.sim.references` for the interface)."""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

from marc.sim.inputs import check_samples, read_columns
from marc.sim.references import Reference, Samples, inside

__all__ = ["Tabulated"]


_REFERENCE_COLUMNS = {
    "t": {"s": 1.0, "ms": 1e-3},
    "theta": {"rad": 1.0, "deg": math.pi / 180.0},
    "omega": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "alpha": {"rad/s^2": 1.0, "rad/s2": 1.0, "deg/s^2": math.pi / 180.0,
              "deg/s2": math.pi / 180.0},
}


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
        check_samples("Tabulated", t, columns, self.MIN_ROWS, lambda i: f"row {i}")
        if t[0] < 0.0:
            raise ValueError(f"Tabulated: row 0, column t: {float(t[0])!r} s must be >= 0 (a "
                             f"reference holds its t = 0 value before t = 0)")
        for name, value in {"t": t, **columns}.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        theta = CubicSpline(t, columns["theta"])
        omega = CubicSpline(t, columns["omega"]) if "omega" in columns else theta.derivative()
        alpha = CubicSpline(t, columns["alpha"]) if "alpha" in columns else omega.derivative()
        object.__setattr__(self, "_splines", (theta, omega, alpha))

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
            :func:`marc.sim.inputs.read_columns`), also for fewer than 4 rows and a first
            time below 0.
        """
        data = read_columns(path, _REFERENCE_COLUMNS, ("t", "theta"), cls.MIN_ROWS, text)
        if data["t"][0] < 0.0:
            raise ValueError(f"{path}: first row, column t: {float(data['t'][0])!r} s must be "
                             f">= 0 (a reference holds its t = 0 value before t = 0)")
        return cls(**data)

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
