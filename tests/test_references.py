"""References of marc.sim.references against closed forms and scipy.

Oracles: the closed forms in the tests, central finite differences of ``sample`` for the
derivatives, scipy.signal (step and impulse responses, chirp) and the FFT; the cubic
spline's error bounds for the tabulated reference; a dense grid of velocity signs for the
reversal times.
"""

from __future__ import annotations

import math
import os
import signal as os_signal

import numpy as np
import pytest
from scipy import signal

from marc.sim.excitations import Chirp, Multisine
from marc.sim.inputs import read_input_file
from marc.sim.references import Ramp, Sine, Step
from marc.sim.tabulated import Tabulated

_KNOTS = np.linspace(0.0, 2.0, 41)
_TABLE = Tabulated(_KNOTS, np.sin(3.0 * _KNOTS) + 0.5 * _KNOTS)

# (reference, windows of t where it is smooth): every shape, its hold before t = 0 included
SMOOTH = {
    "step": (Step(0.1, 1.0, 0.5), [(-1.0, 0.499), (0.501, 3.0)]),
    "step_second_order_under": (Step(0.1, -1.0, 0.2, "second_order", 2.0, 0.3),
                                [(-1.0, 0.199), (0.201, 4.0)]),
    "step_second_order_critical": (Step(0.0, 1.0, 0.0, "second_order", 1.5, 1.0),
                                   [(-1.0, -0.001), (0.001, 4.0)]),
    "step_second_order_over": (Step(0.0, 1.0, 0.0, "second_order", 1.5, 2.5),
                               [(-1.0, -0.001), (0.001, 4.0)]),
    "step_quintic": (Step(0.0, 2.0, 0.3, "quintic", rise_time=0.8), [(-1.0, 3.0)]),
    "ramp": (Ramp(0.2, -0.7, 0.4), [(-1.0, 0.399), (0.401, 3.0)]),
    "sine": (Sine(0.1, 0.4, 1.7, 0.3), [(-2.0, 3.0)]),
    "chirp_linear": (Chirp(0.0, 0.5, 0.5, 4.0, 3.0), [(-1.0, -0.001), (0.001, 2.999),
                                                       (3.001, 4.0)]),
    "chirp_logarithmic": (Chirp(0.1, 0.5, 0.5, 4.0, 3.0, "logarithmic"),
                          [(-1.0, -0.001), (0.001, 2.999), (3.001, 4.0)]),
    "multisine": (Multisine(0.1, [0.2, 0.1, 0.05], [0.5, 1.5, 4.0], 7, 2.0), [(-3.0, 5.0)]),
    "tabulated": (_TABLE, [(-1.0, -0.001), (0.001, 1.999), (2.001, 3.0)]),
}


@pytest.mark.parametrize("name", SMOOTH)
def test_derivatives_are_the_derivatives(name):
    ref, windows = SMOOTH[name]
    t = np.concatenate([np.linspace(lo, hi, 4001) for lo, hi in windows])
    h = 1e-6
    _, om, al = ref.sample(t)
    thp, omp, _ = ref.sample(t + h)
    thm, omm, _ = ref.sample(t - h)
    # central differences: truncation h^2/6 |theta'''|, rounding eps |theta|/h (~1e-10)
    assert np.max(np.abs((thp - thm) / (2 * h) - om)) < 1e-6 * max(1, np.max(np.abs(om)))
    assert np.max(np.abs((omp - omm) / (2 * h) - al)) < 1e-5 * max(1, np.max(np.abs(al)))


def test_sine_takes_its_exact_values_at_the_quarter_periods():
    A, c, f = 0.5, 0.2, 2.0
    w = 2 * math.pi * f
    ref = Sine(offset=c, amplitude=A, frequency_hz=f)
    th, om, al = ref.sample(np.array([0.0, 0.125, 0.25, 0.375, -0.125, 100.125]))
    assert th == pytest.approx([c, c + A, c, c - A, c - A, c + A], abs=1e-12)
    assert om == pytest.approx([A * w, 0, -A * w, 0, 0, 0], abs=1e-12)
    assert al == pytest.approx([0, -A * w**2, 0, A * w**2, A * w**2, -A * w**2], abs=1e-10)
    assert ref.period == 0.5
    assert Sine(0.0, 1.0, 1.0, math.pi / 2).initial == pytest.approx((1.0, 0.0), abs=1e-15)
    # reversals: zeros of cos(w t + phase), t = (pi/2 + k pi - phase)/w
    assert Sine(0.0, 1.0, 1.0, 0.3).reversal_times(1.6) == pytest.approx(
        [(math.pi / 2 - 0.3) / (2 * math.pi), (3 * math.pi / 2 - 0.3) / (2 * math.pi),
         (5 * math.pi / 2 - 0.3) / (2 * math.pi)], abs=1e-15)


def test_a_raw_step_jumps_after_its_time_with_zero_derivatives():
    ref = Step(start=0.1, amplitude=-0.4, time=0.5)
    th, om, al = ref.sample(np.array([-1.0, 0.0, 0.5, 0.5 + 1e-12, 3.0]))
    assert th == pytest.approx([0.1, 0.1, 0.1, -0.3, -0.3], abs=1e-15)
    assert np.all(om == 0) and np.all(al == 0)
    assert ref.initial == (0.1, 0.0)
    assert ref.reversal_times(10.0).size == 0 and ref.period is None


@pytest.mark.parametrize("zeta", [0.3, 1.0, 2.5])
def test_second_order_step_is_scipys_step_response(zeta):
    A, t0, f = 0.7, 0.25, 1.5
    wn = 2 * math.pi * f
    ref = Step(start=-0.2, amplitude=A, time=t0, filter="second_order",
               natural_frequency_hz=f, damping=zeta)
    tau = np.linspace(0.0, 5.0, 501)
    den = [1.0, 2 * zeta * wn, wn**2]
    _, y = signal.step(signal.lti([wn**2], den), T=tau)
    _, dy = signal.impulse(signal.lti([wn**2], den), T=tau)          # y' : impulse response
    _, ddy = signal.impulse(signal.lti([wn**2, 0.0], den), T=tau[1:])  # y'': of s H(s)
    th, om, al = ref.sample(t0 + tau)
    assert th == pytest.approx(-0.2 + A * y, abs=1e-9)
    assert om == pytest.approx(A * dy, abs=1e-8)
    assert al[1:] == pytest.approx(A * ddy, abs=1e-6)


def test_an_underdamped_steps_reversals_are_every_half_damped_period():
    f, zeta, t0 = 2.0, 0.2, 0.3
    ref = Step(0.0, 1.0, t0, "second_order", f, zeta)
    wd = 2 * math.pi * f * math.sqrt(1 - zeta**2)
    assert ref.reversal_times(2.0) == pytest.approx(
        t0 + math.pi / wd * np.arange(1, math.floor((2.0 - t0) * wd / math.pi) + 1), abs=1e-15)
    assert Step(0.0, 1.0, t0, "second_order", f, 1.0).reversal_times(2.0).size == 0


def test_quintic_step_ends_at_rest_with_its_peak_velocity_midway():
    A, T, t0 = 2.0, 0.8, 0.3
    ref = Step(0.5, A, t0, "quintic", rise_time=T)
    th, om, al = ref.sample(np.array([t0, t0 + T / 2, t0 + T, t0 + 2 * T]))
    assert th == pytest.approx([0.5, 0.5 + A / 2, 0.5 + A, 0.5 + A], abs=1e-15)
    assert om == pytest.approx([0, 15 / 8 * A / T, 0, 0], abs=1e-12)   # quintic: 15/8 A/T
    assert al == pytest.approx([0, 0, 0, 0], abs=1e-12)


def test_ramp_rises_at_its_rate_after_its_time():
    ref = Ramp(start=0.2, rate=-0.5, time=1.0)
    th, om, al = ref.sample(np.array([-1.0, 0.5, 1.0, 3.0]))
    assert th == pytest.approx([0.2, 0.2, 0.2, 0.2 - 0.5 * 2.0], abs=1e-15)
    assert om.tolist() == [0, 0, 0, -0.5] and np.all(al == 0)
    assert ref.initial == (0.2, 0.0) and ref.reversal_times(5.0).size == 0


@pytest.mark.parametrize("method", ["linear", "logarithmic"])
def test_chirp_is_scipys_chirp_as_a_sine(method):
    ref = Chirp(offset=0.1, amplitude=0.3, f0_hz=0.5, f1_hz=6.0, duration=4.0, method=method)
    t = np.linspace(0.0, 4.0, 8001)
    expected = 0.1 + 0.3 * signal.chirp(t, f0=0.5, t1=4.0, f1=6.0, method=method, phi=-90)
    assert ref.sample(t)[0] == pytest.approx(expected, abs=1e-10)


@pytest.mark.parametrize("method, duration", [
    ("linear", 2.0),                   # phi(D) = 2 pi (f0 + f1) D/2 = 2 pi 6
    ("logarithmic", math.log(4.0)),    # phi(D) = 2 pi f0 D (r - 1)/ln r = 2 pi 3
])
def test_chirps_instantaneous_frequency_is_f0_and_f1_at_its_ends(method, duration):
    # at both ends sin(phi) = 0, where phi = arcsin((theta - offset)/A) + 2 pi n holds
    A, f0, f1, h = 0.3, 1.0, 5.0 if method == "linear" else 4.0, 1e-5
    ref = Chirp(0.1, A, f0, f1, duration, method)

    def phase(t):
        return np.arcsin((ref.sample(np.asarray(t))[0] - 0.1) / A)

    start = phase([0.0, h, 2 * h])
    end = phase([duration, duration - h, duration - 2 * h])
    # one-sided second-order differences (the chirp holds outside [0, duration])
    f_start = (-3 * start[0] + 4 * start[1] - start[2]) / (2 * h) / (2 * math.pi)
    f_end = (3 * end[0] - 4 * end[1] + end[2]) / (2 * h) / (2 * math.pi)
    assert f_start == pytest.approx(f0, rel=1e-6)
    assert f_end == pytest.approx(f1, rel=1e-6)


def test_chirp_holds_outside_its_sweep():
    ref = Chirp(0.1, 0.3, 0.5, 3.0, 2.0)
    th, om, al = ref.sample(np.array([-2.0, -1e-9, 2.0 + 1e-9, 10.0]))
    end = ref.sample(np.array([2.0]))[0][0]
    assert th == pytest.approx([0.1, 0.1, end, end], abs=1e-15)
    assert np.all(om == 0) and np.all(al == 0)
    assert ref.initial == pytest.approx((0.1, 0.3 * 2 * math.pi * 0.5), abs=1e-15)
    assert ref.period is None


@pytest.mark.parametrize("f0, f1", [(2.0, 2.0), (3.0, 1.0)])
def test_chirp_refuses_a_sweep_that_does_not_go_up(f0, f1):
    with pytest.raises(ValueError, match=r"^f0_hz: .* must be below f1_hz"):
        Chirp(0.0, 1.0, f0, f1, 1.0)


def test_multisine_spectrum_has_energy_only_at_its_bins():
    P, N = 2.0, 1024
    amps, freqs = [0.2, 0.1, 0.05, 0.3], [0.5, 1.5, 4.0, 20.0]
    ref = Multisine(offset=0.1, amplitudes=amps, frequencies_hz=freqs, seed=7, period=P)
    theta = ref.sample(P * np.arange(N) / N)[0]
    X = np.fft.rfft(theta) / N
    bins = np.rint(np.array(freqs) * P).astype(int)
    assert X[0].real == pytest.approx(0.1, abs=1e-14)
    assert 2 * np.abs(X[bins]) == pytest.approx(amps, abs=1e-13)
    # a sin(2 pi k n/N + phi) has rfft bin k = (N/2) a e^{j(phi - pi/2)}
    phases = np.random.default_rng(7).uniform(0, 2 * math.pi, 4)
    assert np.angle(X[bins] * 1j) == pytest.approx(np.angle(np.exp(1j * phases)), abs=1e-12)
    others = np.delete(np.abs(X), np.concatenate(([0], bins)))
    assert np.max(others) < 1e-14


def test_multisine_phases_come_from_the_seed():
    ms = [Multisine(0.0, 1.0, [1.0, 2.0, 3.0], seed, 1.0) for seed in (3, 3, 4)]
    t = np.linspace(0, 1, 101)
    assert np.array_equal(ms[0].sample(t)[0], ms[1].sample(t)[0])
    assert not np.allclose(ms[0].sample(t)[0], ms[2].sample(t)[0])


@pytest.mark.parametrize("kwargs, message", [
    ({"frequencies_hz": [0.5, 1.3]},
     r"^frequencies_hz\[1\]: 1.3 Hz is not an integer multiple of 1/period = 0.5 Hz$"),
    ({"frequencies_hz": [1.0, 1.0]}, r"^frequencies_hz\[1\]: 1.0 Hz appears twice$"),
    ({"frequencies_hz": [0.0]}, r"^frequencies_hz\[0\]: 0.0 Hz must be positive$"),
    ({"amplitudes": [1.0, 2.0]}, r"^amplitudes: 2 values for 3 frequencies_hz"),
    ({"seed": -1}, r"^seed: -1 must be an integer >= 0$"),
    ({"period": 0.0}, r"^period: 0.0 s must be positive$"),
])
def test_multisine_refuses_bad_arguments(kwargs, message):
    args = {"offset": 0.0, "amplitudes": 1.0, "frequencies_hz": [0.5, 1.0, 1.5], "seed": 1,
            "period": 2.0, **kwargs}
    with pytest.raises(ValueError, match=message):
        Multisine(**args)


@pytest.mark.parametrize("ref", [SMOOTH["sine"][0], SMOOTH["multisine"][0]],
                         ids=["sine", "multisine"])
def test_periodic_references_wrap_for_any_t(ref):
    t = np.linspace(0.0, ref.period, 501)
    for k in (-3, -1, 2, 50):
        for now, then in zip(ref.sample(t + k * ref.period), ref.sample(t)):
            assert now == pytest.approx(then, abs=1e-9 * max(1, np.max(np.abs(then))))


@pytest.mark.parametrize("name", [n for n in SMOOTH
                                  if n not in ("sine", "multisine")])
def test_other_references_hold_their_t0_value_before_t0(name):
    ref = SMOOTH[name][0]
    th, om, al = ref.sample(np.array([-1e3, -1.0, -1e-9]))
    assert ref.period is None
    assert np.all(th == ref.sample(np.zeros(1))[0][0])
    assert np.all(om == 0) and np.all(al == 0)


@pytest.mark.parametrize("name", SMOOTH)
def test_reversal_times_are_where_the_velocity_changes_sign(name):
    ref = SMOOTH[name][0]
    t_end, dt = 4.0, 1e-4
    t = np.arange(1, round(t_end / dt)) * dt
    v = ref.sample(t)[1]
    s = np.sign(v)
    nonzero = np.flatnonzero(s)
    flips = nonzero[1:][s[nonzero[1:]] != s[nonzero[:-1]]]   # first sample of the new sign
    found = ref.reversal_times(t_end)
    assert found.size == flips.size
    assert np.all((found > t[flips - 1] - 1e-12) & (found <= t[flips] + 1e-12))


def test_tabulated_reversals_are_the_extrema_of_the_table():
    t = np.linspace(0.0, 3.0, 301)
    ref = Tabulated(t, np.sin(2 * math.pi * t))
    # extrema of sin(2 pi t): t = 1/4 + k/2; the spline's are within its O(h^3) slope error
    assert ref.reversal_times(2.6) == pytest.approx(0.25 + 0.5 * np.arange(5), abs=1e-5)


@pytest.fixture
def no_hang():
    """Fail a test that blocks for 5 s (opening a FIFO for reading waits for a writer)."""
    class Blocked(BaseException):
        """Not an OSError, which the reader would turn into its message."""

    def alarm(signum, frame):
        raise Blocked("blocked for 5 s")

    previous = os_signal.signal(os_signal.SIGALRM, alarm)
    os_signal.setitimer(os_signal.ITIMER_REAL, 5.0)
    yield
    os_signal.setitimer(os_signal.ITIMER_REAL, 0.0)
    os_signal.signal(os_signal.SIGALRM, previous)


def test_a_velocity_that_touches_zero_without_changing_sign_is_no_reversal():
    t = np.linspace(0.0, 2.0, 9)
    # (t - 1)^3: the spline is the cubic itself, its velocity 3 (t - 1)^2 touches 0 at t = 1
    assert Tabulated(t, (t - 1.0) ** 3).reversal_times(3.0).size == 0
    # omega given: (t - 0.5)^2 (t - 1.5) touches 0 at 0.5 and changes sign at 1.5
    omega = np.poly1d([1.0, -0.5]) ** 2 * np.poly1d([1.0, -1.5])
    ref = Tabulated(t, omega.integ()(t), omega=omega(t))
    assert ref.reversal_times(3.0) == pytest.approx([1.5], abs=1e-12)


def _csv(tmp_path, text, name="ref.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_reference_reproduces_a_sine_and_its_derivatives(tmp_path):
    f, h = 1.0, 0.01
    w = 2 * math.pi * f
    knots = np.round(np.arange(0.0, 2.0 + h / 2, h), 12)
    rows = "".join(f"{t!r},{math.degrees(math.sin(w * t))!r}\n" for t in knots.tolist())
    ref = Tabulated.from_csv(_csv(tmp_path, "t [s], theta [deg]\n" + rows))
    t = np.linspace(0.0, 2.0, 20001)
    th, om, al = ref.sample(t)
    # the error bounds of a cubic spline with spacing h through f with |f''''| <= M4 = w^4
    # (Hall and Meyer 1976, clamped ends: 5/384 h^4 M4, h^3 M4/24, 3/8 h^2 M4), doubled for
    # not-a-knot ends
    M4 = w**4
    assert np.max(np.abs(th - np.sin(w * t))) < 2 * 5 / 384 * h**4 * M4
    assert np.max(np.abs(om - w * np.cos(w * t))) < 2 * h**3 * M4 / 24
    assert np.max(np.abs(al + w**2 * np.sin(w * t))) < 2 * 3 / 8 * h**2 * M4
    # outside the table it holds the end angles at rest
    th, om, al = ref.sample(np.array([-1.0, 3.0]))
    assert th == pytest.approx([0.0, math.sin(w * 2.0)], abs=1e-12)
    assert np.all(om == 0) and np.all(al == 0)


@pytest.mark.parametrize("header, factor", [
    ("t,theta", 1.0), ("t_s,theta_rad", 1.0), ("t[ms],theta[deg]", math.pi / 180),
    ("T, Theta_Deg", math.pi / 180), ("t (s),theta", None),
])
def test_csv_header_units_convert_to_si(tmp_path, header, factor):
    scale_t = 1e-3 if "ms" in header else 1.0
    rows = "".join(f"{k},{k * k}\n" for k in range(5))
    path = _csv(tmp_path, header + "\n" + rows)
    if factor is None:
        with pytest.raises(ValueError, match=r"column 't \(s\)' is not one of t, theta, omega"):
            Tabulated.from_csv(path)
        return
    ref = Tabulated.from_csv(path)
    assert ref.t == pytest.approx(scale_t * np.arange(5.0))
    assert ref.theta == pytest.approx(factor * np.arange(5.0) ** 2)


def test_csv_given_derivatives_are_interpolated_themselves(tmp_path):
    knots = np.linspace(0.0, 1.0, 11)
    # omega and alpha deliberately unlike theta's derivatives: the columns must win
    rows = "".join(f"{t!r},{t**2!r},{5.0 + t!r},{-3.0 * t!r}\n" for t in knots.tolist())
    ref = Tabulated.from_csv(_csv(tmp_path, "t,theta,omega_rad_s,alpha[rad/s^2]\n" + rows))
    th, om, al = ref.sample(knots)
    assert th == pytest.approx(knots**2, abs=1e-15)
    assert om == pytest.approx(5.0 + knots, abs=1e-14)
    assert al == pytest.approx(-3.0 * knots, abs=1e-14)
    # omega given, alpha not: alpha is omega's spline's derivative (a line's: 1)
    rows = "".join(f"{t!r},{t**2!r},{5.0 + t!r}\n" for t in knots.tolist())
    ref = Tabulated.from_csv(_csv(tmp_path, "t,theta,omega\n" + rows, "b.csv"))
    assert ref.sample(knots + 0.01)[2][:-1] == pytest.approx(1.0, abs=1e-12)


GOOD = "t,theta\n0,0\n0.1,1\n0.2,2\n0.3,3\n"


@pytest.mark.parametrize("text, message", [
    ("t,theta\n0,0\n0.1,1\n0.1,2\n0.3,3\n",
     r"line 4, column t: 0.1 s is not after the previous row's 0.1 s \(t must increase"),
    ("t,theta\n0,0\n0.1,nan\n0.2,2\n0.3,3\n", r"line 3, column theta: nan is not finite"),
    ("t,theta\n0,0\n0.1,1\n0.2,-inf\n0.3,3\n", r"line 4, column theta: -inf is not finite"),
    ("t,theta\n0,0\n0.1,abc\n0.2,2\n0.3,3\n", r"line 3, column theta: 'abc' is not a number"),
    ("t,theta\n0,0\n0.1,1\n0.2,2\n", r": 3 rows, expected at least 4$"),
    ("t,omega\n0,0\n0.1,1\n0.2,2\n0.3,3\n", r": no column theta in the header"),
    ("t,theta[grad]\n0,0\n", r": column 'theta\[grad\]': unit 'grad' is not understood "
     r"\(expected rad or deg\)$"),
    ("t,theta,phi\n0,0,0\n", r": column 'phi' is not one of t, theta, omega, alpha"),
    ("t,theta,theta_deg\n0,0,0\n", r": column theta appears twice in the header$"),
    ("t,theta\n0,0\n0.1,1,7\n", r": line 3: 3 values, expected 2 \(t, theta\)$"),
    ("# only a comment\n\n", r": no header line \(expected column names such as t, theta\)"),
    ("t,theta\n-0.1,0\n0.1,1\n0.2,2\n0.3,3\n", r": first row, column t: -0.1 s must be >= 0"),
])
def test_csv_reference_refuses_a_bad_table_naming_the_place(tmp_path, text, message):
    path = _csv(tmp_path, text)
    with pytest.raises(ValueError, match=message) as info:
        Tabulated.from_csv(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_csv_comments_and_blank_lines_are_skipped(tmp_path):
    text = "# made by hand\n\n" + GOOD.replace("\n0.2", "\n  \n0.2")
    ref = Tabulated.from_csv(_csv(tmp_path, text))
    assert ref.theta.tolist() == [0, 1, 2, 3]


def test_csv_reference_refuses_what_is_not_a_regular_file(tmp_path, no_hang):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)                     # opened for reading, a FIFO would wait for a writer
    for path, kind in ((fifo, "a FIFO"), (tmp_path, "a directory"),
                       ("/dev/null", "a character device")):
        with pytest.raises(ValueError, match=f"^{path}: {kind}, not a regular file"):
            Tabulated.from_csv(path)
    with pytest.raises(ValueError, match=r"missing.csv: cannot read \(No such file"):
        Tabulated.from_csv(tmp_path / "missing.csv")
    bad = tmp_path / "latin1.csv"
    bad.write_bytes(b"t,theta\n0,0\xe9\n")
    with pytest.raises(ValueError, match=r"latin1.csv: byte 11 is not UTF-8 text$"):
        Tabulated.from_csv(bad)


def test_a_fifo_swapped_in_after_the_check_is_refused_without_waiting(tmp_path, monkeypatch,
                                                                       no_hang):
    regular, fifo = _csv(tmp_path, GOOD), tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    real_stat = os.stat
    monkeypatch.setattr(os, "stat", lambda path, *a, **k: real_stat(
        regular if str(path) == str(fifo) else path, *a, **k))     # the check sees a file
    with pytest.raises(ValueError, match=r"fifo.csv: a FIFO, not a regular file"):
        read_input_file(fifo)


def test_csv_reference_refuses_a_file_over_64_mib(tmp_path):
    big = _csv(tmp_path, GOOD, "big.csv")
    os.truncate(big, (64 << 20) + 1)                 # sparse: nothing is written
    with pytest.raises(ValueError, match=r"big.csv: larger than 64 MiB$"):
        Tabulated.from_csv(big)
    with pytest.raises(ValueError, match=r"larger than 10 bytes$"):
        read_input_file(_csv(tmp_path, GOOD, "small.csv"), limit=10)


@pytest.mark.parametrize("make, message", [
    (lambda: Step(0.0, 1.0, time=-1.0), r"^time: -1.0 s must be >= 0"),
    (lambda: Step(0.0, 1.0, filter="second_order", natural_frequency_hz=1.0),
     r"^damping: missing \(filter 'second_order' needs natural_frequency_hz and damping\)$"),
    (lambda: Step(0.0, 1.0, filter="quintic", rise_time=1.0, damping=0.5),
     r"^damping: 0.5 is not used by filter quintic \(leave it out\)$"),
    (lambda: Step(0.0, 1.0, filter="quintic", rise_time=0.0),
     r"^rise_time: 0.0 s must be positive$"),
    (lambda: Step(0.0, 1.0, filter="box"),
     r"^filter: 'box' is not None, 'second_order' or 'quintic'$"),
    (lambda: Ramp(0.0, math.nan), r"^rate: nan rad/s must be a finite number$"),
    (lambda: Sine(0.0, 1.0, -2.0), r"^frequency_hz: -2.0 Hz must be positive$"),
    (lambda: Chirp(0.0, 1.0, 1.0, 2.0, 1.0, method="cubic"),
     r"^method: 'cubic' is not 'linear' or 'logarithmic'$"),
    (lambda: Chirp(0.0, 1.0, 1.0, 2.0, 0.0), r"^duration: 0.0 s must be positive$"),
    (lambda: Tabulated(np.arange(4.0), np.zeros(3)), r"^Tabulated: column theta has 3 rows"),
    (lambda: Tabulated(np.array([0, 1, 1, 2.0]), np.zeros(4)),
     r"^Tabulated: row 2, column t: 1.0 s is not after the previous row's 1.0 s"),
    (lambda: Tabulated(np.arange(4.0) - 1, np.zeros(4)),
     r"^Tabulated: row 0, column t: -1.0 s must be >= 0"),
])
def test_constructors_refuse_bad_arguments_naming_them(make, message):
    with pytest.raises(ValueError, match=message):
        make()
