"""Reference trajectories: steps, ramps, sines, chirps, tables.

Symbols
-------
theta_d : desired angle [rad]; omega_d = d theta_d/dt [rad/s]; alpha_d = d2 theta_d/dt2 [rad/s^2]
t       : time [s]; tau = t - time: time since a step or ramp starts [s]
f       : frequency [Hz] (fields ending in ``_hz``); w = 2 pi f [rad/s]
phi     : phase of a sine [rad]; phi(t): instantaneous phase of a chirp [rad]
wn      : natural frequency of the second-order step filter, 2 pi natural_frequency_hz [rad/s]
zeta    : its damping ratio [-]; wd = wn sqrt(1 - zeta^2) [rad/s] when zeta < 1
T       : period of a periodic reference [s]

Each reference is a frozen dataclass with the interface of :class:`marc.trajectory.SCurve`:
``sample(t) -> (theta_d, omega_d, alpha_d)`` for an array of any real times, the ``period``
[s] (None when not periodic), ``reversal_times(t_end)``, the instants in (0, t_end) where
omega_d changes sign (empty when it never does), and ``initial``, (theta_d, omega_d) at
t = 0. Derivatives are analytic. The periodic references (:class:`Sine`,
:class:`Multisine`) wrap for any t, negative included; the others hold their t = 0 angle
with zero velocity and acceleration for t < 0 (which is why their start times are >= 0).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from marc.typed.arguments import finite, positive, quantity

__all__ = ["Reference", "Step", "Ramp", "Sine", "Samples", "inside", "not_negative"]

Samples = tuple[np.ndarray, np.ndarray, np.ndarray]


def not_negative(name: str, value: float, unit: str) -> float:
    """A finite time or angle that is not negative (a reference holds before t = 0).

    Parameters
    ----------
    name : str
        The argument, for the message.
    value : float
        Its value.
    unit : str
        Its unit, for the message.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If it is not finite or is negative.
    """
    value = finite(name, value, unit)
    if value < 0.0:
        raise ValueError(f"{name}: {quantity(value, unit)} must be >= 0 (a reference holds "
                         f"its t = 0 value before t = 0)")
    return value


def inside(times: np.ndarray, t_end: float) -> np.ndarray:
    """The ``times`` in (0, t_end), ascending.

    Parameters
    ----------
    times : ndarray
        Instants [s].
    t_end : float
        End of the run [s].

    Returns
    -------
    ndarray
    """
    times = np.sort(np.asarray(times, dtype=float))
    return times[(times > 0.0) & (times < t_end)]


class Reference:
    """What every reference derives from its ``sample`` and its fields."""

    @property
    def initial(self) -> tuple[float, float]:
        """Angle [rad] and velocity [rad/s] at t = 0."""
        theta, omega, _ = self.sample(np.zeros(1))
        return float(theta[0]), float(omega[0])

    def describe(self) -> dict:
        """The profile (the class's name, lower case) and its scalar parameters, SI units
        (what an external program's hello carries).

        Returns
        -------
        dict
        """
        out: dict = {"profile": type(self).__name__.lower()}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.init and isinstance(value, (int, float, str)) or value is None:
                out[f.name] = value
            elif f.init and isinstance(value, (tuple, list)):
                out[f.name] = [float(v) for v in value]
        return out


def _second_order_step(tau: np.ndarray, wn: float, zeta: float) -> Samples:
    """Unit-step response of wn^2/(s^2 + 2 zeta wn s + wn^2) and its derivatives, tau >= 0.

    With sigma = zeta wn, y = 1 - (C + sigma S), y' = wn^2 S, y'' = wn^2 (C - sigma S),
    where C = e^(-sigma tau) cos(wd tau), S = e^(-sigma tau) sin(wd tau)/wd (zeta < 1), with
    cosh and sinh of beta = wn sqrt(zeta^2 - 1) for zeta > 1 and C = e^(-wn tau),
    S = tau e^(-wn tau) for zeta = 1 (S' = C - sigma S, C' = -sigma C - (wn^2 - sigma^2) S).
    """
    sigma = zeta * wn
    if zeta < 1.0:
        wd = wn * math.sqrt(1.0 - zeta**2)
        decay = np.exp(-sigma * tau)
        c, s = decay * np.cos(wd * tau), decay * np.sin(wd * tau) / wd
    elif zeta == 1.0:
        c = np.exp(-wn * tau)
        s = tau * c
    else:
        beta = wn * math.sqrt(zeta**2 - 1.0)
        slow = np.exp(-wn / (zeta + math.sqrt(zeta**2 - 1.0)) * tau)   # e^(-(sigma - beta) tau)
        fast = np.exp(-(sigma + beta) * tau)
        c = 0.5 * (slow + fast)
        s = -slow * np.expm1(-2.0 * beta * tau) / (2.0 * beta)        # (slow - fast)/(2 beta)
    return 1.0 - (c + sigma * s), wn**2 * s, wn**2 * (c - sigma * s)


@dataclass(frozen=True)
class Step(Reference):
    """Step from ``start`` to ``start + amplitude`` after ``time``.

    With tau = t - time, ``filter`` shapes it:

    - ``None``: a raw step, theta_d = start for t <= time and start + amplitude after;
      omega_d = alpha_d = 0 everywhere (the impulse at ``time`` is not represented).
    - ``"second_order"``: start + amplitude times the unit-step response of
      wn^2/(s^2 + 2 zeta wn s + wn^2), in closed form (zeta < 1, = 1 and > 1): for zeta < 1,
      theta_d = start + amplitude (1 - e^(-zeta wn tau) (cos(wd tau) + zeta wn sin(wd tau)/wd)),
      omega_d = amplitude wn^2 e^(-zeta wn tau) sin(wd tau)/wd and
      alpha_d = amplitude wn^2 e^(-zeta wn tau) (cos(wd tau) - zeta wn sin(wd tau)/wd).
      Angle and velocity are continuous; alpha_d jumps from 0 to amplitude wn^2 after
      ``time``. The velocity changes sign at time + k pi/wd (k >= 1) when zeta < 1.
    - ``"quintic"``: the minimum-jerk blend of :class:`marc.trajectory.SCurve` over
      ``rise_time``: theta_d = start + amplitude s(x), x = tau/rise_time clipped to [0, 1],
      s(x) = 10 x^3 - 15 x^4 + 6 x^5; angle, velocity and acceleration continuous, peak
      velocity 15/8 amplitude/rise_time at x = 1/2.

    Not periodic; for t < 0 (and up to ``time``) it holds ``start`` at rest.

    Parameters
    ----------
    start : float
        Angle before the step [rad].
    amplitude : float
        Signed size of the step [rad].
    time : float
        Instant of the step [s], >= 0: ``initial`` is (start, 0).
    filter : {None, "second_order", "quintic"}
        Shape of the step.
    natural_frequency_hz : float or None
        wn/(2 pi) of ``"second_order"`` [Hz]; only with it.
    damping : float or None
        zeta of ``"second_order"`` [-], > 0; only with it.
    rise_time : float or None
        Duration of the ``"quintic"`` blend, from 0 to 100 % of the step [s]; only with it.
    """

    start: float
    amplitude: float
    time: float = 0.0
    filter: Literal["second_order", "quintic"] | None = None
    natural_frequency_hz: float | None = None
    damping: float | None = None
    rise_time: float | None = None

    def __post_init__(self) -> None:
        finite("start", self.start, "rad")
        finite("amplitude", self.amplitude, "rad")
        not_negative("time", self.time, "s")
        uses = {None: (), "second_order": ("natural_frequency_hz", "damping"),
                "quintic": ("rise_time",)}
        if self.filter not in uses:
            raise ValueError(f"filter: {self.filter!r} is not None, 'second_order' or "
                             f"'quintic'")
        for name, unit in (("natural_frequency_hz", "Hz"), ("damping", ""),
                           ("rise_time", "s")):
            value = getattr(self, name)
            if name in uses[self.filter]:
                if value is None:
                    raise ValueError(f"{name}: missing (filter {self.filter!r} needs "
                                     f"{' and '.join(uses[self.filter])})")
                positive(name, value, unit)
            elif value is not None:
                raise ValueError(f"{name}: {value!r} is not used by filter "
                                 f"{self.filter or 'none'} (leave it out)")

    @property
    def period(self) -> None:
        """None: a step is not periodic."""
        return None

    def reversal_times(self, t_end: float) -> np.ndarray:
        """Instants in (0, t_end) where the velocity changes sign [s].

        Only an underdamped second-order step has them: time + k pi/wd, k >= 1.

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            The instants [s], ascending (empty for the other shapes).
        """
        if self.filter != "second_order" or self.damping >= 1.0:
            return np.empty(0)
        wd = 2.0 * math.pi * self.natural_frequency_hz * math.sqrt(1.0 - self.damping**2)
        half = math.pi / wd
        return inside(self.time + half * np.arange(1, max(1, math.ceil(t_end / half)) + 1),
                       t_end)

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
        after = t > self.time
        tau = np.where(after, t - self.time, 0.0)
        if self.filter is None:
            s, ds, dds = after.astype(float), np.zeros_like(tau), np.zeros_like(tau)
        elif self.filter == "second_order":
            s, ds, dds = _second_order_step(tau, 2.0 * math.pi * self.natural_frequency_hz,
                                            self.damping)
        else:
            T = self.rise_time
            x = np.minimum(tau / T, 1.0)                    # tau >= 0
            moving = x < 1.0
            s = x**3 * (10.0 + x * (-15.0 + 6.0 * x))
            ds = np.where(moving, 30.0 * x**2 * (1.0 - x) ** 2 / T, 0.0)
            dds = np.where(moving, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / T**2, 0.0)
        A = self.amplitude
        # at tau = 0 every shape is at rest, but the second-order acceleration starts at wn^2
        return self.start + A * s, A * ds, A * np.where(after, dds, 0.0)


@dataclass(frozen=True)
class Ramp(Reference):
    """Constant-velocity ramp from ``start`` after ``time``.

    theta_d = start for t <= time and start + rate (t - time) after; omega_d = 0 up to
    ``time`` and ``rate`` after; alpha_d = 0 everywhere (the velocity step at ``time`` is an
    impulse of acceleration, not represented). Not periodic; the velocity never changes sign.

    Parameters
    ----------
    start : float
        Angle before the ramp [rad].
    rate : float
        Signed velocity of the ramp [rad/s].
    time : float
        Instant the ramp starts [s], >= 0: ``initial`` is (start, 0).
    """

    start: float
    rate: float
    time: float = 0.0

    def __post_init__(self) -> None:
        finite("start", self.start, "rad")
        finite("rate", self.rate, "rad/s")
        not_negative("time", self.time, "s")

    @property
    def period(self) -> None:
        """None: a ramp is not periodic."""
        return None

    def reversal_times(self, t_end: float) -> np.ndarray:
        """No instants: a ramp's velocity never changes sign.

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            Empty [s].
        """
        return np.empty(0)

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
        after = t > self.time
        return (self.start + self.rate * np.where(after, t - self.time, 0.0),
                np.where(after, self.rate, 0.0), np.zeros_like(t))


@dataclass(frozen=True)
class Sine(Reference):
    """Sinusoid theta_d = offset + amplitude sin(2 pi f t + phase).

    omega_d = amplitude w cos(w t + phase), alpha_d = -amplitude w^2 sin(w t + phase),
    w = 2 pi frequency_hz. Periodic with T = 1/frequency_hz, for any t.

    Parameters
    ----------
    offset : float
        Mean angle [rad].
    amplitude : float
        Amplitude [rad].
    frequency_hz : float
        Frequency [Hz], > 0.
    phase : float
        Phase at t = 0 [rad].
    """

    offset: float
    amplitude: float
    frequency_hz: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        finite("offset", self.offset, "rad")
        finite("amplitude", self.amplitude, "rad")
        positive("frequency_hz", self.frequency_hz, "Hz")
        finite("phase", self.phase, "rad")

    @property
    def period(self) -> float:
        """Period 1/frequency_hz [s]."""
        return 1.0 / self.frequency_hz

    def reversal_times(self, t_end: float) -> np.ndarray:
        """Instants in (0, t_end) where the velocity changes sign [s].

        They are the zeros of cos(w t + phase): t = (pi/2 + k pi - phase)/w, k integer.

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            The instants [s], ascending (empty if the amplitude is zero).
        """
        if self.amplitude == 0.0 or t_end <= 0.0:
            return np.empty(0)
        w = 2.0 * math.pi * self.frequency_hz
        k = np.arange(math.floor((self.phase - math.pi / 2) / math.pi),
                      math.ceil((w * t_end + self.phase - math.pi / 2) / math.pi) + 1)
        return inside((math.pi / 2 + k * math.pi - self.phase) / w, t_end)

    def sample(self, t: np.ndarray) -> Samples:
        """Evaluate the reference at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s], any real values (the sine is periodic).

        Returns
        -------
        theta_d, omega_d, alpha_d : ndarray, shape of ``t``
            Angle [rad], velocity [rad/s] and acceleration [rad/s^2].
        """
        t = np.asarray(t, dtype=float)
        w = 2.0 * math.pi * self.frequency_hz
        arg = 2.0 * math.pi * np.mod(self.frequency_hz * t, 1.0) + self.phase
        A = self.amplitude
        return self.offset + A * np.sin(arg), A * w * np.cos(arg), -A * w**2 * np.sin(arg)
