"""Step and sine metrics of marc.analysis.response against closed forms.

Oracles: the first-order response 1 - exp(-t/tau) (10-90 % rise time tau ln 9, 2 %
settling time tau ln 50), the underdamped second-order response (overshoot
exp(-zeta pi/sqrt(1 - zeta^2))) and sinusoids of known gain and phase.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from marc.analysis.response import sine_metrics, step_metrics


@pytest.mark.parametrize("start, final, t_step", [(0.0, 1.0, 0.0), (0.2, -0.3, 1.0)])
def test_first_order_step_rises_in_tau_ln9_and_settles_in_tau_ln50(start, final, t_step):
    tau, dt = 0.5, 1e-4
    t = np.arange(0.0, 12.0, dt)
    z = np.where(t >= t_step, 1.0 - np.exp(-(t - t_step) / tau), 0.0)
    m = step_metrics(t, start + (final - start) * z, start, final, t_step)
    # linear interpolation between samples: error below dt^2 |z''/z'| / 8 = 5e-9 s
    assert m.rise_time == pytest.approx(tau * math.log(9.0), abs=1e-7)
    assert m.settling_time == pytest.approx(tau * math.log(50.0), abs=1e-7)
    assert m.overshoot_percent == 0.0
    assert m.steady_state_error == pytest.approx(0.0, abs=1e-9)   # exp(-10.9/0.5) left


def test_second_order_overshoot_is_exp_of_minus_zeta_pi_over_sqrt_one_minus_zeta2():
    zeta, wn, dt = 0.3, 2 * math.pi, 1e-4
    sigma, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 10.0, dt)
    y = 1.0 - np.exp(-sigma * t) * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))
    m = step_metrics(t, y, 0.0, 1.0)
    # the largest sample is within dt of the peak: below |y''| dt^2/2 ~ 1e-7 of it
    assert m.overshoot_percent == pytest.approx(
        100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-6)


def test_steady_state_error_is_final_minus_the_mean_of_the_end_window():
    t = np.linspace(0.0, 10.0, 10001)
    y = 0.9 * (1.0 - np.exp(-t / 0.2)) + np.where(t >= 9.5, 0.01, 0.0)
    m = step_metrics(t, y, 0.0, 1.0, end_fraction=0.05)       # the last 0.5 s: y = 0.91
    assert m.steady_state_error == pytest.approx(0.09, abs=1e-12)
    assert math.isnan(m.settling_time)           # still 9 % off at the end: never settles


def test_a_response_that_never_reaches_90_percent_has_no_rise_time():
    t = np.linspace(0.0, 5.0, 5001)
    m = step_metrics(t, 0.8 * (1.0 - np.exp(-t / 0.3)), 0.0, 1.0)
    assert math.isnan(m.rise_time) and math.isnan(m.settling_time)
    assert m.overshoot_percent == 0.0


def test_a_response_inside_the_band_from_the_step_on_settles_at_once():
    t = np.linspace(0.0, 1.0, 101)
    m = step_metrics(t, np.full_like(t, 1.01), 0.0, 1.0)
    assert m.settling_time == 0.0 and m.rise_time == 0.0
    assert m.overshoot_percent == pytest.approx(1.0)


@pytest.mark.parametrize("gain, phase_deg", [(0.7, -23.0), (1.3, 35.0), (0.05, -170.0)])
def test_sine_gain_and_phase_are_recovered(gain, phase_deg):
    f, w = 1.3, 2 * math.pi * 1.3
    t = np.arange(0.0, 9.77, 1e-3)                 # not a whole number of periods
    reference = 0.4 + 0.5 * np.sin(w * t + 0.2)
    transient = 0.8 * np.exp(-t / 0.1)             # below 1e-12 after 3 s
    response = -0.1 + gain * 0.5 * np.sin(w * t + 0.2 + math.radians(phase_deg)) + transient
    m = sine_metrics(t, reference, response, f, discard=3.0)
    assert m.gain == pytest.approx(gain, abs=1e-6)
    assert m.phase_deg == pytest.approx(phase_deg, abs=1e-6)


def test_sine_metrics_need_the_transient_discarded():
    t = np.arange(0.0, 9.77, 1e-3)
    reference = np.sin(2 * math.pi * t)
    response = 0.7 * reference + 0.8 * np.exp(-t / 0.5)
    assert sine_metrics(t, reference, response, 1.0).gain != pytest.approx(0.7, abs=1e-3)
    assert sine_metrics(t, reference, response, 1.0, discard=8.0).gain == \
        pytest.approx(0.7, abs=1e-6)


@pytest.mark.parametrize("call, message", [
    (lambda t, y: step_metrics(t, y, 1.0, 1.0), r"^final: 1.0 rad equals start"),
    (lambda t, y: step_metrics(t, y, 0.0, 1.0, t_step=2.0),
     r"^t_step: 2.0 s is outside the samples' \[0.0, 1.0\) s$"),
    (lambda t, y: step_metrics(t, np.where(t > 0.5, np.nan, y), 0.0, 1.0),
     r"^y\[51\]: nan is not finite$"),
    (lambda t, y: step_metrics(t[::-1], y, 0.0, 1.0),
     r"^t\[1\]: 0.99 s is not after t\[0\] = 1.0 s \(t must increase strictly\)$"),
    (lambda t, y: step_metrics(t, y[:-1], 0.0, 1.0), r"^y: 100 samples, t has 101$"),
    (lambda t, y: step_metrics(t, y, 0.0, 1.0, end_fraction=0.0),
     r"^end_fraction: 0.0 must be in \(0, 1\]$"),
    (lambda t, y: sine_metrics(t, y, y, 2.0, discard=0.6),
     r"^discard: 0.6 s leaves 0.4\d* s of samples, less than one period 0.5 s"),
    (lambda t, y: sine_metrics(t, y, y, 50.0),
     r"^frequency_hz: 50.0 Hz is not below half the sample rate"),
    (lambda t, y: sine_metrics(t, np.ones_like(t), y, 2.0),
     r"^reference: no component at frequency_hz 2.0 Hz"),
    (lambda t, y: sine_metrics(t, y, y[None, :], 2.0), r"^response: shape \(1, 101\)"),
    (lambda t, y: sine_metrics(t, y, y, -1.0), r"^frequency_hz: -1.0 Hz must be positive$"),
])
def test_bad_arguments_are_refused_naming_them(call, message):
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(ValueError, match=message):
        call(t, np.sin(2 * math.pi * 2.0 * t))
