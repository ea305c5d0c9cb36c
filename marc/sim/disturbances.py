"""External torque disturbances on the table's axis.

Symbols
-------
d     : disturbance torque [N m], acting on the axis as the motor torque T_m of eq. 2 does
        (J theta'' + D theta' + U sin(theta) = T_m + d)
t     : time [s]
f     : frequency [Hz] (fields ending in ``_hz``); w = 2 pi f [rad/s]
Tu    : sample period of the noise [s] (the paper's control-input period)
h     : FIR taps of the noise's band-pass filter [-], scaled to sum(h^2) = 1
B     : samples of noise generated at a time (one block) [-]

Each disturbance is a frozen dataclass with ``torque(t) -> d`` for an array of any real
times: vectorized, deterministic, and the value at a time does not depend on the other
times asked for in the same call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marc.sim.inputs import Limit, check_samples, read_columns
from marc.typed.arguments import finite, positive

__all__ = ["StepTorque", "SineTorque", "NoiseTorque", "TabulatedTorque"]


@dataclass(frozen=True)
class StepTorque:
    """Torque step: d = amplitude for t >= time, 0 before.

    Parameters
    ----------
    amplitude : float
        Torque after the step [N m].
    time : float
        Instant of the step [s].
    """

    amplitude: float
    time: float

    def __post_init__(self) -> None:
        finite("amplitude", self.amplitude, "N m")
        finite("time", self.time, "s")

    def torque(self, t: np.ndarray) -> np.ndarray:
        """Disturbance torque at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s].

        Returns
        -------
        ndarray, shape of ``t``
            d [N m].
        """
        t = np.asarray(t, dtype=float)
        return np.where(t >= self.time, float(self.amplitude), 0.0)


@dataclass(frozen=True)
class SineTorque:
    """Sinusoidal torque d = amplitude sin(2 pi f t + phase).

    Parameters
    ----------
    amplitude : float
        Amplitude [N m].
    frequency_hz : float
        Frequency [Hz], > 0.
    phase : float
        Phase at t = 0 [rad].
    """

    amplitude: float
    frequency_hz: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        finite("amplitude", self.amplitude, "N m")
        positive("frequency_hz", self.frequency_hz, "Hz")
        finite("phase", self.phase, "rad")

    def torque(self, t: np.ndarray) -> np.ndarray:
        """Disturbance torque at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s].

        Returns
        -------
        ndarray, shape of ``t``
            d [N m].
        """
        t = np.asarray(t, dtype=float)
        return self.amplitude * np.sin(2.0 * math.pi * np.mod(self.frequency_hz * t, 1.0)
                                       + self.phase)


@dataclass(frozen=True)
class NoiseTorque:
    """Band-limited Gaussian noise torque, reproducible for a seed.

    The noise is a sequence d_k at t = k Tu (k any integer): white Gaussian noise filtered
    by an FIR band-pass h, d_k = rms sum_j h_j n_(k-j). The taps are
    :func:`scipy.signal.firwin` with a Kaiser window (:func:`scipy.signal.kaiserord` for
    65 dB of stopband attenuation, a margin over the 60 dB promised below for its empirical
    formula; transition width w = min(f_hi - f_lo, f_lo)/4, or (f_hi - f_lo)/4 when
    f_lo = 0), cut off at f_lo + w/2 and f_hi - w/2: both transition bands lie inside
    ``band_hz``, so outside it the power spectrum is at least 60 dB below the passband's
    peak, and a band starting at 0 Hz is low-pass noise. The taps are scaled to
    sum(h^2) = 1, so every d_k has variance rms^2.

    The white noise n comes in blocks of B samples (B the larger of 4096 and the power of
    2 at or above the number of taps): block b, samples b B to b B + B - 1, is
    ``numpy.random.default_rng([seed, b + 2**63]).standard_normal(B)``. d in block b is
    computed from blocks b - 1 and b alone, always the same way, so d_k depends only on
    seed, band_hz, Tu and k, never on which times are asked for together. The last
    blocks computed are kept, so asking tick by tick costs no more than asking in chunks
    (a memo: it changes no value). Between samples d is interpolated linearly. The taps
    are the attribute ``taps``.

    Parameters
    ----------
    rms : float
        Standard deviation of d [N m], > 0.
    band_hz : tuple of float
        (f_lo, f_hi) [Hz], 0 <= f_lo < f_hi < 1/(2 Tu).
    seed : int
        Seed of the white noise, >= 0.
    Tu : float
        Sample period [s], > 0.
    """

    rms: float
    band_hz: tuple[float, float]
    seed: int
    Tu: float
    taps: np.ndarray = field(init=False, repr=False, compare=False)
    _block: int = field(init=False, repr=False, compare=False)
    _memo: dict[int, np.ndarray] = field(init=False, repr=False, compare=False)

    MAX_TAPS = 1 << 16
    """Longest filter designed (a narrower transition would need more taps)."""

    MEMO_BLOCKS = 4
    """Blocks of d kept after they are computed."""

    def __post_init__(self) -> None:
        positive("rms", self.rms, "N m")
        Tu = positive("Tu", self.Tu, "s")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ValueError(f"seed: {self.seed!r} must be an integer >= 0")
        try:
            f_lo, f_hi = (float(f) for f in self.band_hz)
        except (TypeError, ValueError):
            raise ValueError(f"band_hz: {self.band_hz!r} must be two frequencies "
                             f"(f_lo, f_hi) [Hz]") from None
        nyquist = 0.5 / Tu
        if not (math.isfinite(f_lo) and math.isfinite(f_hi)
                and 0.0 <= f_lo < f_hi < nyquist):
            raise ValueError(f"band_hz: {self.band_hz!r} Hz must satisfy 0 <= f_lo < f_hi < "
                             f"1/(2 Tu) = {nyquist!r} Hz")
        width = min(f_hi - f_lo, f_lo if f_lo > 0.0 else math.inf) / 4.0
        from scipy import signal        # here: scipy.signal costs every run 0.6 s to import
        numtaps, beta = signal.kaiserord(65.0, width / nyquist)
        numtaps |= 1                                  # odd: a whole-sample delay
        if numtaps > self.MAX_TAPS:
            raise ValueError(f"band_hz: {self.band_hz!r} Hz needs a filter of {numtaps} taps "
                             f"at Tu = {Tu!r} s (at most {self.MAX_TAPS}: widen the band, "
                             f"raise f_lo or set it to 0)")
        if f_lo > 0.0:
            taps = signal.firwin(numtaps, [f_lo + width / 2, f_hi - width / 2],
                                 window=("kaiser", beta), pass_zero=False, fs=1.0 / Tu)
        else:
            taps = signal.firwin(numtaps, f_hi - width / 2, window=("kaiser", beta),
                                 fs=1.0 / Tu)
        taps = taps / math.sqrt(np.sum(taps**2))
        taps.setflags(write=False)
        object.__setattr__(self, "taps", taps)
        object.__setattr__(self, "_block", max(4096, 1 << (numtaps - 1).bit_length()))
        object.__setattr__(self, "_memo", {})

    def _white(self, b: int) -> np.ndarray:
        """White noise of block ``b``."""
        return np.random.default_rng([int(self.seed), int(b) + 2**63]).standard_normal(
            self._block)

    def _samples(self, b: int) -> np.ndarray:
        """d_k of block ``b`` [N m], shape (B,)."""
        if b not in self._memo:
            history = self._white(b - 1)[self._block - (self.taps.size - 1):]
            white = np.concatenate((history, self._white(b)))
            if len(self._memo) >= self.MEMO_BLOCKS:
                del self._memo[next(iter(self._memo))]            # the oldest
            from scipy import signal
            self._memo[b] = self.rms * signal.fftconvolve(white, self.taps, mode="valid")
        return self._memo[b]

    def torque(self, t: np.ndarray) -> np.ndarray:
        """Disturbance torque at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s], finite.

        Returns
        -------
        ndarray, shape of ``t``
            d [N m].

        Raises
        ------
        ValueError
            If a time is not finite or not within 2^62 Tu of 0.
        """
        t = np.asarray(t, dtype=float)
        x = t / self.Tu
        if not np.all(np.abs(x) < 2.0**62):          # also NaN: k below must fit in int64
            raise ValueError(f"t: every time must be finite and within 2^62 Tu = "
                             f"{2.0**62 * self.Tu!r} s of 0 [s]")
        k = np.floor(x)
        frac = x - k
        k = k.astype(np.int64)
        if t.size == 0:
            return np.zeros_like(t)
        blocks = np.unique(np.concatenate((k.ravel() // self._block,
                                           (k.ravel() + 1) // self._block)))
        table = np.stack([self._samples(b) for b in blocks])

        def at(index: np.ndarray) -> np.ndarray:
            block = index // self._block
            return table[np.searchsorted(blocks, block), index - block * self._block]

        d0 = at(k)
        return d0 + frac * (at(k + 1) - d0)


_TORQUE_COLUMNS = {"t": {"s": 1.0, "ms": 1e-3}, "torque": {"N m": 1.0}}

_TORQUE_LIMIT = Limit(1e4, "N m", "every disturbance's bound: 2000 times a bench motor's "
                      "rated 5.09 N m")
_TORQUE_LIMITS = {"t": Limit(1e7, "s", "116 days: beyond any run marc allows"),
                  "torque": _TORQUE_LIMIT, "d": _TORQUE_LIMIT}
"""Largest magnitude of a table's columns [s, N m], checked at load."""


@dataclass(frozen=True, eq=False)
class TabulatedTorque:
    """Torque interpolated linearly between tabulated samples.

    Before t[0] it holds d[0] and after t[-1] it holds d[-1].

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s], strictly increasing, n >= 2.
    d : ndarray, shape (n,)
        Torques [N m].
    """

    t: np.ndarray
    d: np.ndarray

    MIN_ROWS = 2
    """Fewest samples: a line's."""

    def __post_init__(self) -> None:
        t, d = np.array(self.t, dtype=float), np.array(self.d, dtype=float)
        check_samples("TabulatedTorque", t, {"d": d}, self.MIN_ROWS, lambda i: f"row {i}",
                      _TORQUE_LIMITS)
        for name, value in (("t", t), ("d", d)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def from_csv(cls, path: str | Path, text: str | None = None) -> "TabulatedTorque":
        """Read a torque disturbance from a CSV file.

        The header names a ``t`` column, in s (default) or ms, and a ``torque`` column in
        N m (see :mod:`marc.sim.inputs`), for example ``t,torque`` or ``t_ms,torque[N m]``.

        Parameters
        ----------
        path : str or Path
            The file: a regular file of at most 64 MiB.
        text : str, optional
            Its text, read already (a scenario's table travels with it to workers).

        Returns
        -------
        TabulatedTorque

        Raises
        ------
        ValueError
            One line naming the file, and the line and column where there is one (see
            :func:`marc.sim.inputs.read_columns`), also for fewer than 2 rows and a torque
            beyond +-1e4 N m or a time beyond 1e7 s.
        """
        data = read_columns(path, _TORQUE_COLUMNS, ("t", "torque"), cls.MIN_ROWS, text,
                            _TORQUE_LIMITS)
        return cls(t=data["t"], d=data["torque"])

    def torque(self, t: np.ndarray) -> np.ndarray:
        """Disturbance torque at times ``t``.

        Parameters
        ----------
        t : ndarray
            Times [s], any real values.

        Returns
        -------
        ndarray, shape of ``t``
            d [N m].
        """
        return np.interp(np.asarray(t, dtype=float), self.t, self.d)
