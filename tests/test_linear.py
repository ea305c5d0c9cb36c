"""Linear models of the loop against closed forms, marc's Pid and python-control.

The oracles: closed forms derived in each test's docstring, :class:`marc.control.pid.Pid`
stepped sample by sample, python-control's own margins where its method works, and time
series from a plain NumPy recursion (plant sampled by ``scipy.linalg.expm``, not by
python-control) run through the measurement path.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.linalg import expm

from marc.analysis.frequency import (chirp, estimate_frf, linearity_error, multisine,
                                     nonexcited_ratio, resonance)
from marc.analysis.linear import (coupling_mode_hz, discrete_pid, loop, margins, rigid_plant,
                                  two_inertia_plant)
from marc.control.pid import Pid

J, D, U, W, TY, TAU = 20e-4, 10e-3, 10e-2, 10 * math.pi, 4e-4, 1e-3   # paper Table 2, 4.1, 5.1


def _pid_loop(theta0: float = 0.0, delay_samples: int = 0, plant=None):
    """The Table 2 PID loop on the rigid plant (or ``plant``) at ``theta0``."""
    plant = rigid_plant(J, D, U, theta0) if plant is None else plant
    return loop(plant, discrete_pid(J, D, W, TY, TAU), TY, delay_samples, theta0=theta0)


def test_rigid_plant_is_eq2_linearized():
    """G(j omega) = 1 / (J (j omega)^2 + D j omega + U cos(theta0)), eq. 15's linear part."""
    theta0 = 2.0
    w = np.array([0.3, 7.0, 100.0])
    G = rigid_plant(J, D, U, theta0)
    expected = 1.0 / (J * (1j * w) ** 2 + D * 1j * w + U * math.cos(theta0))
    assert np.allclose(G(1j * w), expected, rtol=1e-12)


def test_two_inertia_static_gain_is_the_stiffness_matrix_solution():
    """At s = 0: [[k + U1 c0, -k], [-k, k + U2 c0]] (theta1, theta2) = (g1, g2) u / 2, so
    theta1 / u = ((k + U2 c0) g1 / 2 + k g2 / 2) / det, c0 = cos(theta0)."""
    J1, J2, U1, U2, k, g1, g2, theta0 = 8e-4, 12e-4, 0.04, 0.06, 800.0, 0.9, 1.1, 0.7
    c0 = math.cos(theta0)
    det = (k + U1 * c0) * (k + U2 * c0) - k * k
    expected = ((k + U2 * c0) * g1 / 2 + k * g2 / 2) / det
    P = two_inertia_plant(J1, J2, 4e-3, 6e-3, U1, U2, k, 0.05, g1, g2, theta0)
    assert P(0.0) == pytest.approx(expected, rel=1e-9)


def test_two_inertia_plant_with_a_stiff_coupling_is_the_rigid_plant():
    """k -> infinity: one body of J1 + J2, D1 + D2, U1 + U2 driven by (g1 + g2) u / 2; at
    frequencies far below the coupling mode the two models agree to order (omega / omega_c)^2,
    7.6e-6 at 20 Hz with k = 1e6 N m/rad (a stiffer k loses digits to the conditioning)."""
    J1, J2, D1, D2, U1, U2, g1, g2 = 8e-4, 12e-4, 4e-3, 6e-3, 0.04, 0.06, 0.9, 1.1
    P = two_inertia_plant(J1, J2, D1, D2, U1, U2, 1e6, 0.0, g1, g2, theta0=0.4)
    G = rigid_plant(J1 + J2, D1 + D2, U1 + U2, theta0=0.4) * (g1 + g2) / 2
    w = 2 * math.pi * np.array([0.5, 5.0, 20.0])
    assert np.allclose(P(1j * w), G(1j * w), rtol=1e-5, atol=0.0)


def test_coupling_mode_closed_forms():
    """U = 0: f = sqrt(k (1/J1 + 1/J2)) / 2 pi. Equal sides J, U: the twist mode of
    (J / 2) phi'' + (2 k + U cos(theta0)) phi / 2 = 0, f = sqrt((2 k + U c0) / J) / 2 pi.
    And the undamped two-inertia model has its poles at +-j 2 pi f."""
    J1, J2, k = 8e-4, 12e-4, 800.0
    assert coupling_mode_hz(J1, J2, 0.0, 0.0, k) == pytest.approx(
        math.sqrt(k * (1 / J1 + 1 / J2)) / (2 * math.pi), rel=1e-12)
    theta0 = 0.5
    assert coupling_mode_hz(1e-3, 1e-3, 0.05, 0.05, k, theta0) == pytest.approx(
        math.sqrt((2 * k + 0.05 * math.cos(theta0)) / 1e-3) / (2 * math.pi), rel=1e-12)
    f = coupling_mode_hz(J1, J2, 0.04, 0.06, k, theta0)
    poles = two_inertia_plant(J1, J2, 0.0, 0.0, 0.04, 0.06, k, 0.0, theta0=theta0).poles()
    assert np.max(np.abs(poles.imag)) == pytest.approx(2 * math.pi * f, rel=1e-9)


def test_discrete_pid_reproduces_marc_pid_sample_by_sample():
    """marc's Pid (anti-windup out of reach, primed with one zero error) driven by a random
    error sequence equals control.forced_response of the transfer function to 1e-12."""
    pid = Pid.from_poles(J, D, W, TY, TAU, u_max=1e300)
    pid.update(0.0)
    e = np.random.default_rng(0).standard_normal(2000)
    u = np.array([pid.update(x) for x in e])
    response = control.forced_response(discrete_pid(J, D, W, TY, TAU), TY * np.arange(e.size), e)
    assert np.max(np.abs(response.outputs - u)) < 1e-12 * np.max(np.abs(u))


def test_loop_delay_is_one_sample_of_phase():
    """L with d = 1 is L with d = 0 times z^-1: the ratio is exp(-j omega Tu)."""
    z = np.exp(1j * 2 * math.pi * np.array([1.0, 30.0, 600.0]) * TY)
    ratio = _pid_loop(delay_samples=1).L(z) / _pid_loop().L(z)
    assert np.allclose(ratio, 1 / z, rtol=1e-9)


def test_loop_sensitivities_are_one_over_one_plus_L():
    """S = 1 / (1 + L), T = L / (1 + L), evaluated pointwise from L."""
    lp = _pid_loop(theta0=1.0, delay_samples=1)
    z = np.exp(1j * 2 * math.pi * np.array([0.2, 5.0, 80.0, 1000.0]) * TY)
    L = lp.L(z)
    assert np.allclose(lp.S(z), 1 / (1 + L), rtol=1e-9)
    assert np.allclose(lp.T(z), L / (1 + L), rtol=1e-9)


def _integrator_loop(K: float, T: float, delay_samples: int):
    """L = K z^-d / (z - 1): the plant 1/s sampled with a hold, a gain K / T."""
    return loop(control.tf([1.0], [1.0, 0.0]), control.tf([K / T], [1.0], T), T, delay_samples,
                theta0=0.0)


def test_margins_of_a_hand_computed_loop():
    """L = K / (z (z - 1)) on z = exp(j x): |z - 1| = 2 sin(x/2), arg L = -pi/2 - 3x/2.
    Phase crossover x = pi/3 where |L| = K: gain margin 1/K. Gain crossover
    x = 2 asin(K/2): phase margin pi/2 - 3 asin(K/2). |1 + L|^2 = q(c) / (2 - 2c) with
    q(c) = ((1 + K) c - 1)^2 + (1 - K)^2 (1 - c^2), c = cos x; |T|^2 = K^2 / q(c) = 1/2 at
    the root of 4 K c^2 - 2 (1 + K) c + 2 - 2K - K^2 in [-1, 1]. K = 0.5, T = 1 ms."""
    K, T = 0.5, 1e-3
    m = margins(_integrator_loop(K, T, 1))
    hz = 1 / (2 * math.pi * T)
    assert m.gain_margin == pytest.approx(1 / K, rel=1e-9)
    assert m.gain_margin_db == pytest.approx(20 * math.log10(1 / K), rel=1e-9)
    assert m.phase_crossover_hz == pytest.approx(math.pi / 3 * hz, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(90 - 3 * math.degrees(math.asin(K / 2)),
                                               rel=1e-9)
    assert m.gain_crossover_hz == pytest.approx(2 * math.asin(K / 2) * hz, rel=1e-9)
    c = np.linspace(-1, 1 - 1e-9, 2_000_001)
    q = ((1 + K) * c - 1) ** 2 + (1 - K) ** 2 * (1 - c * c)
    assert m.modulus_margin == pytest.approx(math.sqrt(np.min(q / (2 - 2 * c))), rel=1e-6)
    roots = np.roots([4 * K, -2 * (1 + K), 2 - 2 * K - K * K])
    c_bw = roots[(roots.real >= -1) & (roots.real <= 1)].real.max()
    assert m.bandwidth_hz == pytest.approx(math.acos(c_bw) * hz, rel=1e-9)


def test_margins_at_the_nyquist_frequency():
    """L = K / (z - 1): L(-1) = -K/2, the only phase crossover is at Nyquist, gain margin
    2/K; |S| = |z - 1| / |z - 1 + K| is largest at z = -1: modulus margin 1 - K/2."""
    K, T = 0.5, 1e-3
    m = margins(_integrator_loop(K, T, 0))
    assert m.gain_margin == pytest.approx(2 / K, rel=1e-9)
    assert m.phase_crossover_hz == pytest.approx(0.5 / T, rel=1e-12)
    assert m.modulus_margin == pytest.approx(1 - K / 2, rel=1e-9)


@pytest.mark.parametrize("theta0, delay_samples", [(0.0, 0), (1.0, 1)])
def test_margins_of_the_pid_loop_agree_with_python_control(theta0, delay_samples):
    """control.stability_margins on its own frequency grid (its 'frd' method; its 'poly'
    method finds spurious crossings at Tu = 0.4 ms) gives the same margins and frequencies
    (to its interpolation, 1e-5)."""
    lp = _pid_loop(theta0, delay_samples)
    m = margins(lp)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(lp.L, method="frd")
    hz = 1 / (2 * math.pi)
    assert (m.gain_margin, m.phase_margin_deg, m.modulus_margin) == pytest.approx(
        (gm, pm, sm), rel=1e-5)
    assert (m.phase_crossover_hz, m.gain_crossover_hz, m.modulus_margin_hz) == pytest.approx(
        (wpc * hz, wgc * hz, wms * hz), rel=1e-5)


def test_multisine_puts_each_component_on_its_bin():
    """|DFT| is amplitude * N / 2 at each excited bin and zero elsewhere; the seed fixes
    the phases."""
    period, A = 0.2, 0.3
    freqs = np.array([5.0, 15.0, 100.0, 1245.0])
    u = multisine(freqs, A, period, TY, seed=3)
    X = np.abs(np.fft.rfft(u))
    k = np.round(freqs * period).astype(int)
    assert u.shape == (500,)
    assert np.allclose(X[k], A * u.size / 2, rtol=1e-12)
    assert np.max(np.delete(X, k)) < 1e-12 * A * u.size
    assert np.array_equal(u, multisine(freqs, A, period, TY, seed=3))
    assert not np.allclose(u, multisine(freqs, A, period, TY, seed=4))


@pytest.mark.parametrize("method", ["linear", "logarithmic"])
def test_chirp_matches_its_closed_form(method):
    """Phase 2 pi (f0 t + (f1 - f0) t^2 / (2 T)) (linear) or
    2 pi f0 T (b^(t/T) - 1) / ln b, b = f1 / f0 (logarithmic)."""
    f0, f1, T, A = 2.0, 400.0, 1.0, 0.2
    t = TY * np.arange(round(T / TY))
    if method == "linear":
        phase = 2 * math.pi * (f0 * t + (f1 - f0) * t * t / (2 * T))
    else:
        b = f1 / f0
        phase = 2 * math.pi * f0 * T * (b ** (t / T) - 1) / math.log(b)
    assert np.allclose(chirp(f0, f1, T, TY, A, method), A * np.cos(phase), atol=1e-9)


def _expm_zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold sampling: expm of [[A, B], [0, 0]] T."""
    n = A.shape[0]
    M = expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * T)
    return M[:n, :n], M[:n, n:]


def _closed_loop(A, B, Cy, r, delay_samples):
    """y, e, u of marc's Pid on the plant (A, B, Cy) sampled by expm, reference r."""
    Ad, Bd = _expm_zoh(A, B, TY)
    pid = Pid.from_poles(J, D, W, TY, TAU, u_max=1e300)
    pid.update(0.0)
    x = np.zeros(A.shape[0])
    held = [0.0] * delay_samples
    y, e, u = (np.empty(r.size) for _ in range(3))
    for n, rn in enumerate(r):
        y[n] = Cy @ x
        e[n] = rn - y[n]
        u[n] = pid.update(e[n])
        held.append(u[n])
        x = Ad @ x + Bd[:, 0] * held.pop(0)
    return y, e, u


@pytest.mark.parametrize("delay_samples", [0, 1])
def test_estimate_frf_recovers_the_closed_loop_S_and_T(delay_samples):
    """A multisine reference through the simulated loop at theta0 = 1 rad: the measured
    r -> y and r -> e are the model's T and S within 1 %."""
    theta0, period, periods, discard = 1.0, 0.2, 6, 3
    A = np.array([[0.0, 1.0], [-U * math.cos(theta0) / J, -D / J]])
    B = np.array([[0.0], [1.0 / J]])
    freqs = np.array([5.0, 10.0, 20.0, 45.0, 100.0, 300.0, 800.0])
    r = np.tile(multisine(freqs, 1e-3, period, TY, seed=1), periods)
    y, e, _ = _closed_loop(A, B, np.array([1.0, 0.0]), r, delay_samples)
    lp = _pid_loop(theta0, delay_samples)
    z = np.exp(1j * 2 * math.pi * freqs * TY)
    for measured, model in ((estimate_frf(r, y, TY, freqs, periods, discard), lp.T),
                            (estimate_frf(r, e, TY, freqs, periods, discard), lp.S)):
        assert np.allclose(measured.omega, 2 * math.pi * freqs)
        assert np.max(np.abs(measured.complex.ravel() / model(z) - 1)) < 0.01


def test_resonance_locates_the_coupling_mode_within_5_percent():
    """Command -> theta1 measured in the closed loop on the two-inertia plant with a 20 Hz
    grid: the largest bin misses the coupling mode by more than 5 %, the local fit is
    within 5 %."""
    J1, J2, k, c = 8e-4, 12e-4, 800.0, 0.05
    P = two_inertia_plant(J1, J2, D / 2, D / 2, U / 2, U / 2, k, c)
    f_mode = coupling_mode_hz(J1, J2, U / 2, U / 2, k)
    period, periods, discard = 0.05, 12, 8
    freqs = 20.0 * np.arange(1, 31)
    r = np.tile(multisine(freqs, 1e-4, period, TY, seed=2), periods)
    y, _, u = _closed_loop(P.A, P.B, P.C[0], r, 0)
    found = resonance(estimate_frf(u, y, TY, freqs, periods, discard), 100.0, 400.0)
    assert abs(found.peak_hz / f_mode - 1) > 0.05
    assert found.frequency_hz == pytest.approx(f_mode, rel=0.05)


def test_linearity_helpers_see_a_cubic_and_not_a_linear_filter():
    """A linear filter: two amplitudes give the same response and the non-excited bins
    stay empty. y = u + u^3: the response depends on the amplitude and the cube puts
    energy between the excited bins (every third bin excited)."""
    period, periods = 0.2, 2
    freqs = np.array([15.0, 30.0, 60.0])
    base = np.tile(multisine(freqs, 1.0, period, TY, seed=5), periods)
    Fz = control.tf([0.2], [1.0, -0.8], TY)
    t = TY * np.arange(base.size)

    def frf(system, amplitude):
        u = amplitude * base
        y = system(u)
        return estimate_frf(u, y, TY, freqs, periods, 1), y

    def linear(u):
        return control.forced_response(Fz, t, u).outputs

    def cubic(u):
        return u + u**3

    (a, y_lin), (b, _) = frf(linear, 0.1), frf(linear, 1.0)
    assert np.max(linearity_error(a, b)) < 1e-9
    assert nonexcited_ratio(y_lin, TY, freqs, periods, 1) < 1e-9
    (a, _), (b, y_cub) = frf(cubic, 0.1), frf(cubic, 1.0)
    assert np.max(linearity_error(a, b)) > 0.1
    assert nonexcited_ratio(y_cub, TY, freqs, periods, 1) > 0.01


@pytest.mark.parametrize("call, message", [
    (lambda: rigid_plant(-1.0, D, U), "J: -1.0 must be positive"),
    (lambda: two_inertia_plant(1e-3, 1e-3, 0, 0, 0, 0, 800, -0.1), "c: -0.1 must be >= 0"),
    (lambda: discrete_pid(J, D, W, TY, 0.0), "derivative_tau: 0.0 must be positive"),
    (lambda: loop(rigid_plant(J, D, U), discrete_pid(J, D, W, 2 * TY, TAU), TY, theta0=0.0),
     "Ty != Tu is not modelled"),
    (lambda: loop(rigid_plant(J, D, U), discrete_pid(J, D, W, TY, TAU), TY, -1, theta0=0.0),
     "delay_samples = -1"),
    (lambda: multisine([5.0, 7.5], 1.0, 0.2, TY, 0), "freqs_hz = 7.5: expected a frequency on "
     "the grid"),
    (lambda: multisine([1250.0], 1.0, 0.2, TY, 0), "freqs_hz = 1250.0"),
    (lambda: multisine([5.0, 5.0], 1.0, 0.2, TY, 0), "expected distinct frequencies"),
    (lambda: multisine([5.0], 1.0, 0.2001, TY, 0), "period = 0.2001"),
    (lambda: chirp(10.0, 10.0, 1.0, TY, 1.0), "f1_hz = 10.0: expected a frequency above"),
    (lambda: chirp(0.0, 10.0, 1.0, TY, 1.0, "logarithmic"), "f0_hz = 0.0"),
    (lambda: estimate_frf(np.ones(10), np.ones(10), TY, [2500.0], 2, 2), "discard_periods = 2"),
    (lambda: estimate_frf(multisine([5.0], 1.0, 0.2, TY, 0), np.ones(500), TY, [10.0], 1, 0),
     "freqs_hz = 10.0: expected a frequency u excites"),
])
def test_bad_input_raises_a_one_line_value_error(call, message):
    with pytest.raises(ValueError) as info:
        call()
    assert message in str(info.value) and "\n" not in str(info.value)
