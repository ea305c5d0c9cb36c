"""Excitations for frequency responses: a chirp (linear or logarithmic) and a multisine
with random phases, as references with analytic derivatives (see :mod:`marc.sim.references`
for the interface)."""


from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from marc.typed.arguments import finite, positive
from marc.sim.references import Reference, Samples, inside

__all__ = ["Chirp", "Multisine"]


@dataclass(frozen=True)
class Chirp(Reference):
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
        return inside(times[times < self.duration], t_end)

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
class Multisine(Reference):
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
        return inside((one[None, :] + T * repeats[:, None]).ravel(), t_end)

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
