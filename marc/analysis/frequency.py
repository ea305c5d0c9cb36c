"""Measured frequency responses: excitations (multisine, chirp), the estimate of a response
from time series over whole periods, checks of linearity, and the location of a resonance.

A measured response is a :class:`control.FrequencyResponseData`, like the models of
:mod:`marc.analysis.linear`, so the two compare as like with like; frequencies are in rad/s
inside python-control objects, in Hz (``_hz``) for people.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
from scipy import signal

from marc.analysis.linear import Margins
from marc.typed.arguments import positive, require, whole_multiple

__all__ = ["multisine", "chirp", "estimate_frf", "linearity_error", "nonexcited_ratio", "Resonance",
           "resonance", "resonance_or_none", "measured_margins", "image_ratio"]

def _bins(freqs_hz: np.ndarray, period: float, n: int) -> np.ndarray:
    """DFT bin index of each frequency [Hz] on the grid k / ``period``, below Nyquist."""
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    require("freqs_hz", freqs_hz.tolist(), freqs_hz.ndim == 1 and freqs_hz.size >= 1,
             "a 1-D array of frequencies [Hz]")
    k = freqs_hz * period
    for f, ki in zip(freqs_hz, k):
        require("freqs_hz", float(f), abs(ki - round(ki)) <= 1e-6 * max(1.0, abs(ki)),
                 f"a frequency on the grid k / period = k * {1.0 / period!r} Hz")
        require("freqs_hz", float(f), 0 < round(ki) < n / 2,
                 f"a frequency in (0, {n / (2.0 * period)!r}) Hz, below Nyquist")
    k = np.round(k).astype(int)
    require("freqs_hz", freqs_hz.tolist(), np.unique(k).size == k.size,
             "distinct frequencies")
    return k


def multisine(freqs_hz: np.ndarray, amplitude: float | np.ndarray, period: float, Tu: float,
              seed: int) -> np.ndarray:
    """One period of a multisine with random phases.

    u[n] = sum_i a_i cos(2 pi f_i n Tu + phi_i), a_i = amplitude (one for all lines, or one
    per line), phi_i uniform in [0, 2 pi) from
    ``seed``; each f_i a whole number of cycles per period, so the signal repeats with
    ``period`` and each component falls on one DFT bin of a whole number of periods.

    Parameters
    ----------
    freqs_hz : array_like, shape (m,)
        Excited frequencies [Hz], distinct, on the grid k / period, below 1 / (2 Tu).
    amplitude : float or array_like, shape (m,)
        Amplitude of each component [the excitation's unit, e.g. N m or rad], > 0.
    period : float
        Period [s], a whole multiple of Tu.
    Tu : float
        Sampling period [s].
    seed : int
        Seed of the phases (``numpy.random.default_rng``).

    Returns
    -------
    numpy.ndarray, shape (period / Tu,)
        The samples u[n], n = 0 .. period / Tu - 1.

    Raises
    ------
    ValueError
        If a frequency is off the grid (the message names it), at or above Nyquist, or
        repeated; if period is not a whole multiple of Tu or amplitude is not > 0.
    """
    n = whole_multiple("period", period, Tu)
    k = _bins(freqs_hz, period, n)
    a = np.asarray(amplitude, dtype=float)
    require("amplitude", a.tolist(), a.ndim == 0 or a.shape == k.shape,
             f"one amplitude, or one for each of the {k.size} frequencies")
    for value in np.broadcast_to(a, k.shape):
        positive("amplitude", float(value))
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, k.size)
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[k] = 0.5 * n * a * np.exp(1j * phases)   # irfft: cos of amplitude 1
    return np.fft.irfft(spectrum, n)


def chirp(f0_hz: float, f1_hz: float, duration: float, Tu: float, amplitude: float,
          method: Literal["linear", "logarithmic"] = "linear") -> np.ndarray:
    """A swept sine from f0 to f1 over ``duration``.

    u[n] = amplitude * cos(phase(n Tu)), the instantaneous frequency going from f0 at t = 0
    to f1 at t = duration linearly or logarithmically in time (:func:`scipy.signal.chirp`).
    For time-domain sweeps; :func:`estimate_frf` wants a periodic excitation.

    Parameters
    ----------
    f0_hz : float
        Start frequency [Hz], >= 0 (> 0 for ``logarithmic``).
    f1_hz : float
        End frequency [Hz], above f0 and at most 1 / (2 Tu).
    duration : float
        Length [s], a whole multiple of Tu.
    Tu : float
        Sampling period [s].
    amplitude : float
        Amplitude [the excitation's unit].
    method : {"linear", "logarithmic"}
        How the frequency moves with time.

    Returns
    -------
    numpy.ndarray, shape (duration / Tu,)
        The samples at t = n Tu.

    Raises
    ------
    ValueError
        If f0 >= f1, a frequency is out of range, the method unknown, duration not a whole
        multiple of Tu or amplitude not > 0.
    """
    n = whole_multiple("duration", duration, Tu)
    positive("amplitude", amplitude)
    require("method", method, method in ("linear", "logarithmic"),
             "'linear' or 'logarithmic'")
    lowest = 0.0 if method == "linear" else math.nextafter(0.0, 1.0)
    require("f0_hz", f0_hz, math.isfinite(f0_hz) and f0_hz >= lowest,
             "a frequency >= 0 Hz" if method == "linear" else "a frequency > 0 Hz")
    require("f1_hz", f1_hz, math.isfinite(f1_hz) and f0_hz < f1_hz <= 0.5 / Tu,
             f"a frequency above f0_hz = {f0_hz!r} Hz and at most Nyquist {0.5 / Tu!r} Hz")
    t = Tu * np.arange(n)
    return amplitude * signal.chirp(t, f0_hz, duration, f1_hz, method=method)


def _period_spectra(signals: tuple[np.ndarray, ...], periods: int,
                    discard_periods: int) -> tuple[int, list[np.ndarray]]:
    """Samples per period and the DFT of each signal averaged over the kept periods."""
    require("periods", periods, isinstance(periods, int) and periods >= 1, "an integer >= 1")
    require("discard_periods", discard_periods, isinstance(discard_periods, int)
             and 0 <= discard_periods < periods, f"an integer in [0, periods = {periods})")
    arrays = [np.asarray(x, dtype=float) for x in signals]
    size = arrays[0].size
    for name, x in zip(("u", "y"), arrays):
        require(name, f"array of shape {x.shape}", x.ndim == 1 and x.size == size
                 and size % periods == 0 and size >= 2 * periods,
                 f"1-D, the same length as u, a whole number of periods = {periods}")
    n = size // periods
    return n, [np.fft.rfft(x.reshape(periods, n)[discard_periods:].mean(axis=0))
               for x in arrays]


def estimate_frf(u: np.ndarray, y: np.ndarray, Tu: float, freqs_hz: np.ndarray, periods: int,
                 discard_periods: int) -> control.FrequencyResponseData:
    """Frequency response y / u at the excited bins of a periodic test.

    The record holds ``periods`` whole periods of a periodic excitation (:func:`multisine`);
    the first ``discard_periods`` (the transient) are dropped, the rest averaged period by
    period, and H(f_i) = Y[k_i] / U[k_i] taken at each excited bin k_i = f_i * period.
    Exact for a linear system in periodic steady state without noise.

    Parameters
    ----------
    u : array_like, shape (n,)
        Input samples.
    y : array_like, shape (n,)
        Output samples, taken with u at the same instants.
    Tu : float
        Sampling period [s].
    freqs_hz : array_like, shape (m,)
        Excited frequencies [Hz] on the grid k / period.
    periods : int
        Number of whole periods in the record (n / periods samples each).
    discard_periods : int
        Leading periods dropped as transient, fewer than ``periods``.

    Returns
    -------
    control.FrequencyResponseData
        The response at omega = 2 pi freqs_hz [rad/s], dt = Tu.

    Raises
    ------
    ValueError
        If the lengths do not match, a frequency is off the grid or the input has no
        energy at an excited bin.
    """
    positive("Tu", Tu)
    n, (U, Y) = _period_spectra((u, y), periods, discard_periods)
    k = _bins(freqs_hz, n * Tu, n)
    scale = np.abs(U).max()
    for f, Uk in zip(np.asarray(freqs_hz, dtype=float), U[k]):
        require("freqs_hz", float(f), abs(Uk) > 1e-9 * scale, "a frequency u excites")
    omega = 2.0 * math.pi * k / (n * Tu)
    order = np.argsort(omega)
    return control.FrequencyResponseData((Y[k] / U[k])[order], omega[order], dt=Tu)


def linearity_error(frf_a: control.FrequencyResponseData,
                    frf_b: control.FrequencyResponseData) -> np.ndarray:
    """Relative difference of two measured responses per frequency.

    |H_a - H_b| / |H_a|: measured at two excitation amplitudes, a linear system gives the
    same H (the estimate divides by the input), so this is the nonlinearity's footprint
    plus noise; the ratio of the amplitudes does not enter.

    Parameters
    ----------
    frf_a : control.FrequencyResponseData
        Response at the first amplitude (the reference).
    frf_b : control.FrequencyResponseData
        Response at the second amplitude, at the same frequencies.

    Returns
    -------
    numpy.ndarray, shape (m,)
        Relative difference [-] at each frequency.

    Raises
    ------
    ValueError
        If the frequencies differ.
    """
    require("frf_b", "FrequencyResponseData", np.array_equal(frf_a.omega, frf_b.omega),
             "the frequencies of frf_a")
    a, b = frf_a.complex.ravel(), frf_b.complex.ravel()
    return np.abs(a - b) / np.abs(a)


def nonexcited_ratio(y: np.ndarray, Tu: float, freqs_hz: np.ndarray, periods: int,
                     discard_periods: int) -> float:
    """Energy at the DFT bins a periodic test does not excite.

    Sum of |Y[k]|^2 over the bins k > 0 below Nyquist that are not excited, over the sum
    at the excited bins, after dropping ``discard_periods`` and averaging the rest. Zero for
    a linear system in periodic steady state without noise; harmonics and intermodulation
    of a nonlinearity, and noise, raise it. Leave bins between the excited ones (a sparse
    grid) for it to see them.

    Parameters
    ----------
    y : array_like, shape (n,)
        Output samples.
    Tu : float
        Sampling period [s].
    freqs_hz : array_like, shape (m,)
        Excited frequencies [Hz] on the grid k / period.
    periods : int
        Number of whole periods in the record.
    discard_periods : int
        Leading periods dropped as transient.

    Returns
    -------
    float
        Energy ratio [-].

    Raises
    ------
    ValueError
        If the record is not a whole number of periods or a frequency is off the grid.
    """
    positive("Tu", Tu)
    n, (Y,) = _period_spectra((y,), periods, discard_periods)
    k = _bins(freqs_hz, n * Tu, n)
    power = np.abs(Y[1:(n + 1) // 2]) ** 2          # bins 1 .. below Nyquist
    excited = np.zeros(power.size, dtype=bool)
    excited[k - 1] = True
    return float(power[~excited].sum() / power[excited].sum())


def image_ratio(y: np.ndarray, Tu: float, freqs_hz: np.ndarray, periods: int,
                discard_periods: int, frame_period: float) -> np.ndarray:
    """Size of the images a system periodic in ``frame_period`` makes of each line.

    A loop whose feedforward works in frames of Tr = M Tu (a multirate, M-periodic
    system) answers a line at bin k also at the bins k + m n / M (m = 1 .. M - 1, n the
    samples per period), folded into [0, n / 2]: for M = 2 at 1 / Tr - f. The ratio is
    the largest |Y| there over |Y[k]|; 0 for a time-invariant loop.

    Parameters
    ----------
    y : array_like, shape (n periods,)
        Output samples.
    Tu : float
        Sampling period [s].
    freqs_hz : array_like, shape (m,)
        Excited frequencies [Hz] on the grid k / period.
    periods : int
        Number of whole periods in the record.
    discard_periods : int
        Leading periods dropped as transient.
    frame_period : float
        Tr [s], a whole multiple of Tu whose frames fit a whole number of times in a period.

    Returns
    -------
    numpy.ndarray, shape (m,)
        The ratio [-] per line; NaN where an image falls on an excited bin (not separable
        from that line's own response).

    Raises
    ------
    ValueError
        If Tr is not a whole multiple of Tu, or the period not of Tr.
    """
    positive("Tu", Tu)
    M = whole_multiple("frame_period", frame_period, Tu)
    n, (Y,) = _period_spectra((y,), periods, discard_periods)
    require("frame_period", frame_period, n % M == 0,
             f"a period whose {n} samples hold whole frames")
    k = _bins(freqs_hz, n * Tu, n)
    excited = set(k.tolist())
    out = np.zeros(k.size)
    for i, ki in enumerate(k):
        images = [(ki + m * n // M) % n for m in range(1, M)]
        images = [j if j <= n // 2 else n - j for j in images]
        out[i] = (math.nan if excited & set(images)
                  else max((abs(Y[j]) for j in images), default=0.0) / abs(Y[ki]))
    return out


@dataclass(frozen=True)
class Resonance:
    """A lightly damped mode located from a frequency response.

    Attributes
    ----------
    frequency_hz : float
        Natural frequency of the fitted pole pair [Hz].
    damping_ratio : float
        Damping ratio of the fitted pole pair [-].
    peak_hz : float
        The grid frequency of the largest magnitude the fit started from [Hz].
    """

    frequency_hz: float
    damping_ratio: float
    peak_hz: float


def resonance(frf: control.FrequencyResponseData, f_lo_hz: float,
              f_hi_hz: float) -> Resonance:
    """Locate a mode between grid points by a local second-order fit.

    Near a lightly damped pole pair, 1 / H(s) is close to a quadratic in s with the pair
    as its roots. The peak is the largest local maximum of |H| (a grid point above both
    neighbours) within [f_lo, f_hi]; the quadratic through 1 / H there and at its two
    neighbours (s = j omega) gives the pair: natural frequency |p| / (2 pi) and damping
    ratio -Re(p) / |p| of the root p nearest j omega at the peak.

    Parameters
    ----------
    frf : control.FrequencyResponseData
        SISO frequency response.
    f_lo_hz : float
        Lower end of the search band [Hz].
    f_hi_hz : float
        Upper end of the search band [Hz], above f_lo_hz.

    Returns
    -------
    Resonance

    Raises
    ------
    ValueError
        If the band is empty or holds no local maximum of |H|.
    """
    require("f_hi_hz", f_hi_hz, f_hi_hz > f_lo_hz, f"a frequency above f_lo_hz = {f_lo_hz!r}")
    omega = np.asarray(frf.omega, dtype=float)
    H = frf.complex.ravel()
    mag = np.abs(H)
    peaks = 1 + np.flatnonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] > mag[2:]))
    f = omega[peaks] / (2.0 * math.pi)
    peaks = peaks[(f >= f_lo_hz) & (f <= f_hi_hz)]
    require("f_lo_hz", f_lo_hz, peaks.size > 0,
             f"a band [f_lo_hz, {f_hi_hz!r}] Hz holding a local maximum of |H|")
    i = int(peaks[np.argmax(mag[peaks])])
    s = 1j * omega[i - 1:i + 2]
    roots = np.roots(np.linalg.solve(np.vander(s, 3), 1.0 / H[i - 1:i + 2]))
    p = roots[np.argmin(np.abs(roots - 1j * omega[i]))]
    return Resonance(frequency_hz=float(abs(p) / (2.0 * math.pi)),
                     damping_ratio=float(-p.real / abs(p)),
                     peak_hz=float(omega[i] / (2.0 * math.pi)))


def resonance_or_none(H: control.FrequencyResponseData, f_lo_hz: float,
                      f_hi_hz: float) -> Resonance | None:
    """:func:`resonance`, or None where |H| has no local maximum in the band (a mode the
    measured output barely sees).

    Parameters
    ----------
    H : control.FrequencyResponseData
        SISO frequency response.
    f_lo_hz, f_hi_hz : float
        The search band [Hz].

    Returns
    -------
    Resonance or None
    """
    try:
        return resonance(H, f_lo_hz, f_hi_hz)
    except ValueError:
        return None


def _interpolated_crossings(logf: np.ndarray, x: np.ndarray, level: float,
                            *others: np.ndarray) -> list[tuple[float, ...]]:
    """Where ``x`` crosses ``level`` between grid points, linear in log f: the frequency
    [Hz] and each of ``others`` interpolated there."""
    out = []
    for i in np.flatnonzero(np.sign(x[:-1] - level) * np.sign(x[1:] - level) < 0):
        a = (level - x[i]) / (x[i + 1] - x[i])
        out.append((float(10.0 ** (logf[i] + a * (logf[i + 1] - logf[i]))),
                    *(float(o[i] + a * (o[i + 1] - o[i])) for o in others)))
    return out


def measured_margins(S: control.FrequencyResponseData,
                     T: control.FrequencyResponseData) -> Margins:
    """Margins and bandwidth read from measured S and T on their grid.

    L = T / S. Gain crossovers are where log |L| crosses 0 and phase crossovers where the
    unwrapped phase of L crosses -180 deg (mod 360), both interpolated linearly in log f
    between grid points; the margins picked as :func:`marc.analysis.linear.margins` picks
    them (the gain margin closest to 1 on a log scale, the smallest phase margin). The
    modulus margin is 1 / max |S| over the grid points (no refinement: a peak between
    points is missed), the bandwidth the first crossing of |T| below -3 dB. A crossing
    outside the measured band is not seen: its margin is inf and its frequency NaN.

    Parameters
    ----------
    S, T : control.FrequencyResponseData
        Measured sensitivity and complementary sensitivity on the same frequencies.

    Returns
    -------
    Margins

    Raises
    ------
    ValueError
        If the frequencies differ or there are fewer than 2.
    """
    require("T", "FrequencyResponseData", np.array_equal(S.omega, T.omega) and S.omega.size >= 2,
             "the frequencies of S, at least 2")
    s, t = S.complex.ravel(), T.complex.ravel()
    L = t / s
    logf = np.log10(S.omega / (2.0 * math.pi))
    phase = np.degrees(np.unwrap(np.angle(L)))
    gain_db = 20.0 * np.log10(np.abs(L))
    gc = _interpolated_crossings(logf, gain_db, 0.0, phase)
    pms = [(f, (p + 180.0 + 180.0) % 360.0 - 180.0) for f, p in gc]
    pc = []
    for n in range(math.floor((phase.min() + 180.0) / 360.0), math.floor(
            (phase.max() + 180.0) / 360.0) + 1):
        pc += [(f, -g) for f, g in _interpolated_crossings(logf, phase, -180.0 + 360.0 * n,
                                                           gain_db)]
    gm = min(pc, key=lambda x: abs(x[1]), default=(math.nan, math.inf))
    pm = min(pms, key=lambda x: abs(x[1]), default=(math.nan, math.inf))
    i_ms = int(np.argmax(np.abs(s)))
    bw = _interpolated_crossings(logf, np.abs(t), 1.0 / math.sqrt(2.0))
    gain_margin = 10.0 ** (gm[1] / 20.0)
    return Margins(gain_margin=gain_margin, gain_margin_db=gm[1], phase_margin_deg=pm[1],
                   phase_crossover_hz=gm[0], gain_crossover_hz=pm[0],
                   modulus_margin=float(1.0 / abs(s[i_ms])),
                   modulus_margin_hz=float(S.omega[i_ms] / (2.0 * math.pi)),
                   bandwidth_hz=bw[0][0] if bw and abs(t[0]) >= 1.0 / math.sqrt(2.0)
                   else math.nan)
