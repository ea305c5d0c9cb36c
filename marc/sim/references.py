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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

from marc.sim.inputs import check_samples, finite, positive, quantity, read_columns

__all__ = ["Step", "Ramp", "Sine", "Chirp", "Multisine", "Tabulated"]

Samples = tuple[np.ndarray, np.ndarray, np.ndarray]


def _not_negative(name: str, value: float, unit: str) -> float:
    value = finite(name, value, unit)
    if value < 0.0:
        raise ValueError(f"{name}: {quantity(value, unit)} must be >= 0 (a reference holds "
                         f"its t = 0 value before t = 0)")
    return value


def _inside(times: np.ndarray, t_end: float) -> np.ndarray:
    """The ``times`` in (0, t_end), ascending."""
    times = np.sort(np.asarray(times, dtype=float))
    return times[(times > 0.0) & (times < t_end)]


class _Reference:
    """What every reference derives from its ``sample``."""

    @property
    def initial(self) -> tuple[float, float]:
        """Angle [rad] and velocity [rad/s] at t = 0."""
        theta, omega, _ = self.sample(np.zeros(1))
        return float(theta[0]), float(omega[0])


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
class Step(_Reference):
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
        _not_negative("time", self.time, "s")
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
                raise ValueError(f"{name}: {value!r} is not used by filter {self.filter!r} "
                                 f"(leave it None)")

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
        return _inside(self.time + half * np.arange(1, max(1, math.ceil(t_end / half)) + 1),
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
class Ramp(_Reference):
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
        _not_negative("time", self.time, "s")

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
class Sine(_Reference):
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
        return _inside((math.pi / 2 + k * math.pi - self.phase) / w, t_end)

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


@dataclass(frozen=True)
class Chirp(_Reference):
    """Sine sweep from ``f0_hz`` to ``f1_hz``, then held.

    For 0 <= t <= duration, theta_d = offset + amplitude sin(phi(t)) with phi(0) = 0 and the
    instantaneous frequency f(t) = phi'(t)/(2 pi):

    - ``"linear"``: f(t) = f0 + (f1 - f0) t/duration,
      phi = 2 pi (f0 t + (f1 - f0) t^2/(2 duration));
    - ``"logarithmic"``: f(t) = f0 r^(t/duration), r = f1/f0,
      phi = 2 pi f0 duration (r^(t/duration) - 1)/ln r.

    These are :func:`scipy.signal.chirp`'s methods of those names with ``phi=-90`` (its cosine
    turned into a sine, so the sweep starts at ``offset``). omega_d = amplitude phi' cos(phi),
    alpha_d = amplitude (phi'' cos(phi) - phi'^2 sin(phi)). Not periodic: before t = 0 it
    holds ``offset`` and after ``duration`` it holds theta_d(duration), both at rest (so
    the velocity jumps at 0 and at ``duration``).

    Parameters
    ----------
    offset : float
        Angle the sweep oscillates about [rad].
    amplitude : float
        Amplitude [rad].
    f0_hz : float
        Frequency at t = 0 [Hz], > 0.
    f1_hz : float
        Frequency at t = duration [Hz], > f0_hz.
    duration : float
        Length of the sweep [s], > 0.
    method : {"linear", "logarithmic"}
        How the frequency goes from f0_hz to f1_hz.
    """

    offset: float
    amplitude: float
    f0_hz: float
    f1_hz: float
    duration: float
    method: Literal["linear", "logarithmic"] = "linear"

    def __post_init__(self) -> None:
        finite("offset", self.offset, "rad")
        finite("amplitude", self.amplitude, "rad")
        positive("f0_hz", self.f0_hz, "Hz")
        positive("f1_hz", self.f1_hz, "Hz")
        if self.f0_hz >= self.f1_hz:
            raise ValueError(f"f0_hz: {self.f0_hz!r} Hz must be below f1_hz {self.f1_hz!r} Hz "
                             f"(the sweep goes up)")
        positive("duration", self.duration, "s")
        if self.method not in ("linear", "logarithmic"):
            raise ValueError(f"method: {self.method!r} is not 'linear' or 'logarithmic'")

    @property
    def period(self) -> None:
        """None: the sweep runs once."""
        return None

    def _phase(self, tau: np.ndarray) -> Samples:
        """phi, phi', phi'' at times ``tau`` in [0, duration] [rad, rad/s, rad/s^2]."""
        f0, D = self.f0_hz, self.duration
        if self.method == "linear":
            k = (self.f1_hz - f0) / D
            return (2.0 * math.pi * tau * (f0 + 0.5 * k * tau), 2.0 * math.pi * (f0 + k * tau),
                    np.full_like(tau, 2.0 * math.pi * k))
        log_r = math.log(self.f1_hz / f0)
        growth = np.exp(log_r * tau / D)
        return (2.0 * math.pi * f0 * D * np.expm1(log_r * tau / D) / log_r,
                2.0 * math.pi * f0 * growth, 2.0 * math.pi * f0 * growth * log_r / D)

    def _time_at(self, cycles: np.ndarray) -> np.ndarray:
        """Times [s] where phi/(2 pi) reaches ``cycles`` (the inverse of the phase)."""
        f0, D = self.f0_hz, self.duration
        if self.method == "linear":
            k = (self.f1_hz - f0) / D
            return 2.0 * cycles / (f0 + np.sqrt(f0**2 + 2.0 * k * cycles))
        log_r = math.log(self.f1_hz / f0)
        return D * np.log1p(cycles * log_r / (f0 * D)) / log_r

    def reversal_times(self, t_end: float) -> np.ndarray:
        """Instants in (0, t_end) where the velocity changes sign [s].

        They are the zeros of cos(phi(t)) during the sweep: phi = pi/2 + k pi, k >= 0,
        solved for t in closed form. The stop at ``duration`` is not one (the velocity goes
        to zero there, it does not change sign).

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            The instants [s], ascending (empty if the amplitude is zero).
        """
        if self.amplitude == 0.0:
            return np.empty(0)
        total = float(self._phase(np.array(self.duration))[0]) / (2.0 * math.pi)
        times = self._time_at(0.25 + 0.5 * np.arange(0, math.floor(2.0 * total) + 1))
        return _inside(times[times < self.duration], t_end)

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
        sweeping = (t >= 0.0) & (t <= self.duration)
        phi, dphi, ddphi = self._phase(np.clip(t, 0.0, self.duration))
        A = self.amplitude
        sin, cos = np.sin(phi), np.cos(phi)                 # phi(0) = 0: offset before 0
        return (self.offset + A * sin, np.where(sweeping, A * dphi * cos, 0.0),
                np.where(sweeping, A * (ddphi * cos - dphi**2 * sin), 0.0))


@dataclass(frozen=True)
class Multisine(_Reference):
    """Sum of sines at harmonics of 1/period, with random phases.

    theta_d = offset + sum_i a_i sin(2 pi f_i t + phi_i), the phases
    phi_i = ``numpy.random.default_rng(seed).uniform(0, 2 pi, n)`` in the order of
    ``frequencies_hz``. Every f_i must be an integer multiple k_i >= 1 of 1/period (within
    1e-9 of k_i relative), and the k_i distinct; the sines use exactly k_i/period, so the
    reference is periodic with ``period`` for any t and one period holds whole cycles only.
    The derivatives are the sums of the sines' derivatives.

    Parameters
    ----------
    offset : float
        Mean angle [rad].
    amplitudes : float or sequence of float
        a_i [rad]: one for all frequencies, or one per frequency.
    frequencies_hz : sequence of float
        f_i [Hz], each an integer multiple of 1/period.
    seed : int
        Seed of the phases, >= 0.
    period : float
        T [s], > 0.
    """

    offset: float
    amplitudes: float | Sequence[float]
    frequencies_hz: Sequence[float]
    seed: int
    period: float
    phases: np.ndarray = field(init=False, repr=False, compare=False)
    _harmonics: np.ndarray = field(init=False, repr=False, compare=False)
    _amplitudes: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        finite("offset", self.offset, "rad")
        positive("period", self.period, "s")
        freqs = np.atleast_1d(np.asarray(self.frequencies_hz, dtype=float))
        if freqs.ndim != 1 or freqs.size == 0:
            raise ValueError(f"frequencies_hz: {self.frequencies_hz!r} must be a non-empty "
                             f"list of frequencies [Hz]")
        harmonics = np.rint(freqs * self.period)
        for i, (f, k) in enumerate(zip(freqs.tolist(), harmonics.tolist())):
            name = f"frequencies_hz[{i}]"
            positive(name, f, "Hz")
            if abs(f * self.period - k) > 1e-9 * k or k < 1:
                raise ValueError(f"{name}: {f!r} Hz is not an integer multiple of 1/period = "
                                 f"{1.0 / self.period!r} Hz")
        _, first = np.unique(harmonics, return_index=True)
        if first.size < harmonics.size:
            i = min(set(range(harmonics.size)) - set(first))
            raise ValueError(f"frequencies_hz[{i}]: {float(freqs[i])!r} Hz appears twice")
        amps = np.asarray(self.amplitudes, dtype=float)
        if amps.ndim == 0:
            amps = np.full(freqs.size, float(amps))
        if amps.shape != freqs.shape:
            raise ValueError(f"amplitudes: {amps.size} values for {freqs.size} frequencies_hz "
                             f"(give one, or one per frequency)")
        for i, a in enumerate(amps.tolist()):
            finite(f"amplitudes[{i}]", a, "rad")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ValueError(f"seed: {self.seed!r} must be an integer >= 0")
        phases = np.random.default_rng(self.seed).uniform(0.0, 2.0 * math.pi, freqs.size)
        for name, value in (("phases", phases), ("_harmonics", harmonics),
                            ("_amplitudes", amps)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def reversal_times(self, t_end: float) -> np.ndarray:
        """Instants in (0, t_end) where the velocity changes sign [s].

        Found in one period: the velocity is sampled 64 times per period of the highest
        harmonic, each sign change is bisected to the resolution of a float, and the
        instants are repeated every period. Two reversals closer than that spacing
        (1/64 of the shortest period) may be missed.

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            The instants [s], ascending.
        """
        if t_end <= 0.0 or not np.any(self._amplitudes):
            return np.empty(0)
        T = self.period
        grid = T * np.arange(64 * int(self._harmonics.max()) + 1) / (64 * self._harmonics.max())
        v = self.sample(grid)[1]
        brackets = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)
        lo, hi = grid[brackets], grid[brackets + 1]
        v_lo = v[brackets]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            same = np.sign(self.sample(mid)[1]) == np.sign(v_lo)
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        one = 0.5 * (lo + hi)
        repeats = np.arange(math.ceil(t_end / T) + 1)
        return _inside((one[None, :] + T * repeats[:, None]).ravel(), t_end)

    def sample(self, t: np.ndarray) -> Samples:
        """Evaluate the reference at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s], any real values (the multisine is periodic).

        Returns
        -------
        theta_d, omega_d, alpha_d : ndarray, shape of ``t``
            Angle [rad], velocity [rad/s] and acceleration [rad/s^2].
        """
        t = np.asarray(t, dtype=float)
        cycles = np.mod(t / self.period, 1.0)
        theta = np.full_like(t, self.offset)
        omega, alpha = np.zeros_like(t), np.zeros_like(t)
        for k, a, phi in zip(self._harmonics, self._amplitudes, self.phases):
            w = 2.0 * math.pi * k / self.period
            arg = 2.0 * math.pi * np.mod(k * cycles, 1.0) + phi
            sin = np.sin(arg)
            theta += a * sin
            omega += a * w * np.cos(arg)
            alpha -= a * w**2 * sin
        return theta, omega, alpha


_REFERENCE_COLUMNS = {
    "t": {"s": 1.0, "ms": 1e-3},
    "theta": {"rad": 1.0, "deg": math.pi / 180.0},
    "omega": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "alpha": {"rad/s^2": 1.0, "rad/s2": 1.0, "deg/s^2": math.pi / 180.0,
              "deg/s2": math.pi / 180.0},
}


@dataclass(frozen=True, eq=False)
class Tabulated(_Reference):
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
    def from_csv(cls, path: str | Path) -> "Tabulated":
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
        data = read_columns(path, _REFERENCE_COLUMNS, ("t", "theta"), cls.MIN_ROWS)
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
        return _inside(edges[starts], t_end)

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
