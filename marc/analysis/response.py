"""Step- and sine-response metrics of a tracking loop.

Symbols
-------
t       : sample times [s], strictly increasing
y       : response, e.g. the measured angle theta [rad]
r       : reference, e.g. theta_d [rad]
z       : normalized step response (y - start)/(final - start) [-]
f       : test frequency [Hz]; w = 2 pi f [rad/s]
Y, R    : complex amplitudes of y and r at f, fitted by least squares [rad]
G, phi  : gain |Y/R| [-] and phase arg(Y/R) [deg] of the tracking at f

Both functions take sampled arrays as a log gives them and compute from the samples alone
(no model of the loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marc.typed.arguments import finite

__all__ = ["StepMetrics", "SineMetrics", "step_metrics", "sine_metrics"]

SETTLING_BAND = 0.02
"""Half-width of the settling band, as a fraction of the step [-]."""


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of a step response; NaN where undefined.

    Attributes
    ----------
    rise_time : float
        10-90 % rise time [s]: from the first time z reaches 0.1 to the first time it
        reaches 0.9, each interpolated linearly between samples. NaN if the response
        never reaches 90 % of the step.
    overshoot_percent : float
        Overshoot 100 (max z - 1) [%, of the step], from the largest sample (no
        interpolation); 0 if the response never passes the final value.
    settling_time : float
        2 % settling time [s], from the step to the last time the response leaves the
        band final +- 2 % of the step (interpolated linearly between samples); 0 if it
        never is outside the band, NaN if it is still outside at the last sample.
    steady_state_error : float
        final minus the mean of the response over the end window [rad].
    """

    rise_time: float
    overshoot_percent: float
    settling_time: float
    steady_state_error: float


@dataclass(frozen=True)
class SineMetrics:
    """Gain and phase of the tracking at one frequency.

    Attributes
    ----------
    gain : float
        |Y/R| [-].
    phase_deg : float
        arg(Y/R) [deg], in (-180, 180]; negative when the response lags.
    """

    gain: float
    phase_deg: float


def _series(t: np.ndarray, **signals: np.ndarray) -> tuple[np.ndarray, ...]:
    """``t`` and ``signals`` as float arrays, checked: 1-D, one length, finite, t increasing."""
    t = np.asarray(t, dtype=float)
    out = [t]
    for name, values in {"t": t, **signals}.items():
        values = np.asarray(values, dtype=float)
        if values.ndim != 1 or values.size < 2:
            raise ValueError(f"{name}: shape {values.shape}, expected (n,) with n >= 2")
        if values.shape != t.shape:
            raise ValueError(f"{name}: {values.size} samples, t has {t.size}")
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}]: {float(values[bad[0]])!r} is not finite")
        if name != "t":
            out.append(values)
    bad = np.flatnonzero(np.diff(t) <= 0.0)
    if bad.size:
        i = bad[0] + 1
        raise ValueError(f"t[{i}]: {float(t[i])!r} s is not after t[{i - 1}] = "
                         f"{float(t[i - 1])!r} s (t must increase strictly)")
    return tuple(out)


def _first_reach(t: np.ndarray, z: np.ndarray, level: float) -> float:
    """First time z reaches ``level``, interpolated linearly; NaN if it never does."""
    reached = np.flatnonzero(z >= level)
    if reached.size == 0:
        return math.nan
    i = reached[0]
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - z[i - 1]) / (z[i] - z[i - 1]) * (t[i] - t[i - 1]))


def step_metrics(t: np.ndarray, y: np.ndarray, start: float, final: float,
                 t_step: float = 0.0, end_fraction: float = 0.1) -> StepMetrics:
    """Rise time, overshoot, settling time and steady-state error.

    Only the samples at t >= t_step count. The step is final - start, of either sign; the
    response is normalized to z = (y - start)/(final - start).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s], strictly increasing.
    y : ndarray, shape (n,)
        Response [rad].
    start : float
        Value before the step [rad].
    final : float
        Value the step goes to [rad], != start.
    t_step : float
        Instant of the step [s], in [t[0], t[-1]).
    end_fraction : float
        End window of the steady-state error, as a fraction of t[-1] - t_step, in (0, 1]:
        the samples at t >= t[-1] - end_fraction (t[-1] - t_step).

    Returns
    -------
    StepMetrics

    Raises
    ------
    ValueError
        One line naming the argument: arrays not (n,) of one length or not finite, t not
        strictly increasing, final == start, t_step outside [t[0], t[-1]), end_fraction
        outside (0, 1].
    """
    t, y = _series(t, y=y)
    start, final = finite("start", start, "rad"), finite("final", final, "rad")
    if final == start:
        raise ValueError(f"final: {final!r} rad equals start (a step needs final != start)")
    t_step = finite("t_step", t_step, "s")
    if not t[0] <= t_step < t[-1]:
        raise ValueError(f"t_step: {t_step!r} s is outside the samples' [{float(t[0])!r}, "
                         f"{float(t[-1])!r}) s")
    end_fraction = finite("end_fraction", end_fraction, "")
    if not 0.0 < end_fraction <= 1.0:
        raise ValueError(f"end_fraction: {end_fraction!r} must be in (0, 1]")
    after = t >= t_step
    t, y = t[after], y[after]
    z = (y - start) / (final - start)
    rise = _first_reach(t, z, 0.9) - _first_reach(t, z, 0.1)
    overshoot = 100.0 * max(0.0, float(np.max(z)) - 1.0)
    e = z - 1.0
    outside = np.flatnonzero(np.abs(e) > SETTLING_BAND)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == e.size - 1:
        settling = math.nan
    else:
        i = outside[-1]
        edge = math.copysign(SETTLING_BAND, e[i])
        settling = float(t[i] + (edge - e[i]) / (e[i + 1] - e[i]) * (t[i + 1] - t[i]) - t_step)
    window = t >= t[-1] - end_fraction * (t[-1] - t_step)
    return StepMetrics(rise_time=float(rise), overshoot_percent=overshoot,
                       settling_time=settling,
                       steady_state_error=float(final - np.mean(y[window])))


def sine_metrics(t: np.ndarray, reference: np.ndarray, response: np.ndarray,
                 frequency_hz: float, discard: float = 0.0) -> SineMetrics:
    """Gain and phase of the tracking at one frequency.

    After the first ``discard`` seconds (the transient), reference and response are each
    fitted by least squares with a sin(w t) + b cos(w t) + c; their complex amplitudes are
    Y = a_y + j b_y and R = a_r + j b_r (x = |X| sin(w t + arg X) + c), and the result is
    Y/R. The fit is exact for a sinusoid plus a constant over any window, whole periods or
    not; other frequencies in the window leak into it less the more periods it holds.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s], strictly increasing.
    reference : ndarray, shape (n,)
        r [rad].
    response : ndarray, shape (n,)
        y [rad].
    frequency_hz : float
        f [Hz], > 0 and below half the sample rate.
    discard : float
        Time left out at the start of the record [s], >= 0; at least one period of f must
        remain.

    Returns
    -------
    SineMetrics

    Raises
    ------
    ValueError
        One line naming the argument: arrays not (n,) of one length or not finite, t not
        strictly increasing, frequency_hz not positive or not below half the sample rate,
        less than one period left after discard, no component of the reference at f.
    """
    t, reference, response = _series(t, reference=reference, response=response)
    f = finite("frequency_hz", frequency_hz, "Hz")
    if f <= 0.0:
        raise ValueError(f"frequency_hz: {f!r} Hz must be positive")
    discard = finite("discard", discard, "s")
    if discard < 0.0:
        raise ValueError(f"discard: {discard!r} s must be >= 0")
    kept = t >= t[0] + discard
    t, reference, response = t[kept], reference[kept], response[kept]
    if t.size < 3 or t[-1] - t[0] < 1.0 / f:
        span = float(t[-1] - t[0]) if t.size else 0.0
        raise ValueError(f"discard: {discard!r} s leaves {span!r} s of samples, less than one "
                         f"period {1.0 / f!r} s of frequency_hz {f!r}")
    longest = float(np.max(np.diff(t)))
    if f * longest >= 0.5:
        raise ValueError(f"frequency_hz: {f!r} Hz is not below half the sample rate "
                         f"(1/(2 {longest!r} s) for the widest sample spacing)")
    arg = 2.0 * math.pi * np.mod(f * t, 1.0)
    basis = np.column_stack((np.sin(arg), np.cos(arg), np.ones_like(t)))
    coefficients = np.linalg.lstsq(basis, np.column_stack((reference, response)),
                                   rcond=None)[0]
    (a_r, a_y), (b_r, b_y) = coefficients[0], coefficients[1]
    R, Y = complex(a_r, b_r), complex(a_y, b_y)
    if abs(R) <= 1e-12 * max(1.0, float(np.max(np.abs(reference)))):
        raise ValueError(f"reference: no component at frequency_hz {f!r} Hz (|R| = "
                         f"{abs(R)!r} rad)")
    ratio = Y / R
    return SineMetrics(gain=abs(ratio), phase_deg=math.degrees(math.atan2(ratio.imag,
                                                                          ratio.real)))
