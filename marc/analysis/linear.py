"""Linear models of the PID loop, margins and measured responses.

The plant of eq. 2, J theta'' + D theta' + U sin(theta) = u, linearized at an operating angle
theta0 (the unbalance becomes the stiffness U cos(theta0), as in eq. 15), the two-inertia
bench, marc's sampled PID (:mod:`marc.control.pid`), the sampled loop they make at Tu = Ty,
its stability margins, and the excitations and estimator that measure the same responses
from time series, so a model and a measurement compare as like with like
(:class:`control.FrequencyResponseData`).

Symbols
-------
J, D, U    : inertia [kg m^2], damping [N m s/rad], unbalance torque [N m] (eq. 2)
theta0     : operating angle [rad]; the unbalance enters as the stiffness U cos(theta0) [N m/rad]
J1, J2, D1, D2, U1, U2 : the same for side 1 (motor 1, the encoder's) and side 2 of the bench
k, c       : coupling stiffness [N m/rad] and damping [N m s/rad]
g1, g2     : motor torque gains [-] (``gain1``, ``gain2``); motor i applies g_i u / 2
Kp, Ki, Kd : PID gains [N m/rad], [N m/(rad s)], [N m s/rad]; tau : derivative filter [s]
Tu, Ty     : command hold and measurement sampling periods [s] (paper section 3.3)
d          : computation delay [samples] between the controller and the plant
z          : the shift of the sampled loop, z = exp(j omega Tu)
P, C, L    : plant sampled with a zero-order hold at Tu, controller, loop C P z^-d
S, T       : sensitivity 1 / (1 + L) and complementary sensitivity L / (1 + L)
omega, f   : frequency [rad/s] inside python-control objects; f = omega / (2 pi) [Hz] for people
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy import optimize

from marc.control.pid import pid_gains
from marc.typed.arguments import nonnegative, positive, require

__all__ = ["rigid_plant", "two_inertia_plant", "coupling_mode_hz", "discrete_pid", "Loop",
           "loop", "Margins", "margins", "refine_min"]

_MINUS_3_DB = 1.0 / math.sqrt(2.0)


def rigid_plant(J: float, D: float, U: float, theta0: float = 0.0,
                stiffness: float = 0.0) -> control.TransferFunction:
    """Eq. 2 linearized at ``theta0``: torque to angle.

    G(s) = 1 / (J s^2 + D s + U cos(theta0) + stiffness), the linear dynamics of eq. 15
    with theta_offset = theta0, and any other stiffness about theta0 (the cogging's).

    Parameters
    ----------
    J : float
        Inertia [kg m^2].
    D : float
        Viscous damping [N m s/rad].
    U : float
        Unbalance torque amplitude [N m].
    theta0 : float
        Operating angle [rad].
    stiffness : float
        Further stiffness about theta0 [N m/rad], e.g. the linearized cogging
        A N cos(N theta0) of each motor; negative softens.

    Returns
    -------
    control.TransferFunction
        Continuous-time G(s) [rad/(N m)].

    Raises
    ------
    ValueError
        If J <= 0, D < 0, U < 0 or theta0 or stiffness is not finite.
    """
    positive("J", J)
    nonnegative("D", D)
    nonnegative("U", U)
    require("theta0", theta0, math.isfinite(theta0), "a finite angle [rad]")
    require("stiffness", stiffness, math.isfinite(stiffness), "a finite stiffness [N m/rad]")
    return control.tf([1.0], [J, D, U * math.cos(theta0) + stiffness])


def _two_inertia_matrices(J1: float, J2: float, U1: float, U2: float, k: float,
                          theta0: float, stiffness: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Mass matrix M and stiffness matrix K (coupling, linearized unbalance and
    ``stiffness`` on each side), (2, 2)."""
    for name, value in (("J1", J1), ("J2", J2), ("k", k)):
        positive(name, value)
    for name, value in (("U1", U1), ("U2", U2)):
        nonnegative(name, value)
    require("theta0", theta0, math.isfinite(theta0), "a finite angle [rad]")
    require("stiffness", stiffness, math.isfinite(stiffness), "a finite stiffness [N m/rad]")
    cos0 = math.cos(theta0)
    M = np.diag([J1, J2])
    K = np.array([[k + U1 * cos0 + stiffness, -k], [-k, k + U2 * cos0 + stiffness]])
    return M, K


def two_inertia_plant(J1: float, J2: float, D1: float, D2: float, U1: float, U2: float,
                      k: float, c: float, gain1: float = 1.0, gain2: float = 1.0,
                      theta0: float = 0.0, stiffness: float = 0.0) -> control.StateSpace:
    """Two-inertia bench linearized at ``theta0``: u to theta1.

    Side i obeys J_i theta_i'' + D_i theta_i' + U_i cos(theta0) theta_i = g_i u / 2 -+
    (k (theta1 - theta2) + c (theta1' - theta2')), the coupling torque acting on side 1 with
    the minus sign. Both sides are linearized at theta1 = theta2 = theta0: the static twist
    the unbalance causes away from theta0 = 0 (of order U / k) is neglected.

    Parameters
    ----------
    J1, J2 : float
        Inertia of side 1 and side 2 [kg m^2].
    D1, D2 : float
        Viscous damping of side 1 and side 2 [N m s/rad].
    U1, U2 : float
        Unbalance torque amplitude of side 1 and side 2 [N m].
    k : float
        Coupling stiffness [N m/rad].
    c : float
        Coupling damping [N m s/rad].
    gain1, gain2 : float
        Torque gains of motor 1 and motor 2 [-].
    theta0 : float
        Operating angle [rad].
    stiffness : float
        Further stiffness of each side about theta0 [N m/rad] (a motor's linearized
        cogging A N cos(N theta0)).

    Returns
    -------
    control.StateSpace
        Continuous-time model, states (theta1, theta2, theta1', theta2'), input the total
        command u [N m], output the encoder's angle theta1 [rad].

    Raises
    ------
    ValueError
        If an inertia or k is not > 0, a damping, an unbalance or c is < 0, or a gain or
        theta0 is not finite.
    """
    M, K = _two_inertia_matrices(J1, J2, U1, U2, k, theta0, stiffness)
    for name, value in (("D1", D1), ("D2", D2), ("c", c)):
        nonnegative(name, value)
    for name, value in (("gain1", gain1), ("gain2", gain2)):
        require(name, value, math.isfinite(value), "a finite torque gain [-]")
    damping = np.array([[D1 + c, -c], [-c, D2 + c]])
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ damping]])
    B = np.concatenate([np.zeros(2), Minv @ [0.5 * gain1, 0.5 * gain2]]).reshape(4, 1)
    Cy = np.array([[1.0, 0.0, 0.0, 0.0]])
    return control.ss(A, B, Cy, 0.0, inputs="u", outputs="theta1",
                      states=["theta1", "theta2", "omega1", "omega2"])


def coupling_mode_hz(J1: float, J2: float, U1: float, U2: float, k: float,
                     theta0: float = 0.0, stiffness: float = 0.0) -> float:
    """Undamped natural frequency of the coupling mode.

    The higher eigenfrequency of M q'' + K q = 0, M = diag(J1, J2) and K the coupling
    stiffness plus the linearized unbalance U_i cos(theta0) of each side; with U1 = U2 = 0
    it is sqrt(k (1/J1 + 1/J2)) / (2 pi).

    Parameters
    ----------
    J1, J2 : float
        Inertia of side 1 and side 2 [kg m^2].
    U1, U2 : float
        Unbalance torque amplitude of side 1 and side 2 [N m].
    k : float
        Coupling stiffness [N m/rad].
    theta0 : float
        Operating angle [rad].
    stiffness : float
        Further stiffness of each side about theta0 [N m/rad].

    Returns
    -------
    float
        Frequency [Hz].

    Raises
    ------
    ValueError
        If an argument is out of range, or the higher eigenvalue is not positive (the
        unbalance's negative stiffness exceeds the coupling's: no oscillating mode).
    """
    M, K = _two_inertia_matrices(J1, J2, U1, U2, k, theta0, stiffness)
    omega2 = np.linalg.eigvals(np.linalg.solve(M, K)).real.max()
    require("k", k, omega2 > 0.0,
             f"a stiffness above the negative unbalance stiffness at theta0 = {theta0!r} rad")
    return float(math.sqrt(omega2) / (2.0 * math.pi))


def discrete_pid(J: float, D: float, pole: float, Ty: float,
                 derivative_tau: float) -> control.TransferFunction:
    """Transfer function of marc's Pid, error to feedback torque.

    C(z) = Kp + (Ki Ty / 2) (z + 1) / (z - 1) + (2 Kd / (2 tau + Ty)) (z - 1) / (z - a),
    a = (2 tau - Ty) / (2 tau + Ty): the Tustin integrator and filtered derivative of
    :class:`marc.control.pid.Pid` with the gains of :func:`marc.control.pid.pid_gains`.
    The anti-windup (conditional integration) is left out: it acts only while the total
    command is beyond the torque limit, never for small signals. A fresh ``Pid`` takes
    e[-1] = e[0] on its first update; after one update with e = 0 it is in this transfer
    function's zero initial state.

    Parameters
    ----------
    J : float
        Nominal inertia [kg m^2].
    D : float
        Nominal damping [N m s/rad].
    pole : float
        Triple closed-loop pole at -pole [rad/s] on 1 / (J s^2 + D s).
    Ty : float
        Sampling period [s].
    derivative_tau : float
        Derivative filter time constant [s].

    Returns
    -------
    control.TransferFunction
        C(z) [N m/rad], dt = Ty.

    Raises
    ------
    ValueError
        If J, pole, Ty or derivative_tau is not > 0, or D < 0.
    """
    positive("J", J)
    nonnegative("D", D)
    positive("pole", pole)
    positive("Ty", Ty)
    positive("derivative_tau", derivative_tau)
    Kp, Ki, Kd = pid_gains(J, D, pole)
    a = (2.0 * derivative_tau - Ty) / (2.0 * derivative_tau + Ty)
    integral = 0.5 * Ki * Ty * np.polymul([1.0, 1.0], [1.0, -a])
    derivative = 2.0 * Kd / (2.0 * derivative_tau + Ty) * np.polymul([1.0, -1.0], [1.0, -1.0])
    den = np.polymul([1.0, -1.0], [1.0, -a])
    num = Kp * den + integral + derivative
    return control.tf(num, den, Ty)


@dataclass(frozen=True)
class Loop:
    """The sampled PID loop at one operating angle (Tu = Ty).

    Attributes
    ----------
    P : control.TransferFunction
        Plant sampled with a zero-order hold at Tu [rad/(N m)].
    C : control.TransferFunction
        Controller [N m/rad].
    L : control.TransferFunction
        Loop C P z^-d, the computation delay included [-].
    S : control.TransferFunction
        Sensitivity 1 / (1 + L), reference to error [-].
    T : control.TransferFunction
        Complementary sensitivity L / (1 + L), reference to angle [-].
    theta0 : float
        Operating angle of the plant's linearization [rad].
    delay_samples : int
        Computation delay d [samples].
    """

    P: control.TransferFunction
    C: control.TransferFunction
    L: control.TransferFunction
    S: control.TransferFunction
    T: control.TransferFunction
    theta0: float
    delay_samples: int


def loop(plant: control.LTI, pid: control.TransferFunction, Tu: float,
         delay_samples: int = 0, *, theta0: float) -> Loop:
    """The sampled loop of a continuous plant and a discrete PID.

    The command is held over Tu (zero-order hold), the angle sampled every Ty = Tu at the
    instant the command changes, and ``delay_samples`` samples of computation delay sit
    between the controller and the plant. Ty != Tu (a multirate loop) is not modelled.

    Parameters
    ----------
    plant : control.LTI
        Continuous-time plant, command to angle (:func:`rigid_plant`,
        :func:`two_inertia_plant`).
    pid : control.TransferFunction
        Discrete controller, error to command, sampled at Ty (:func:`discrete_pid`).
    Tu : float
        Command hold period [s].
    delay_samples : int
        Computation delay d [samples], 0 or more.
    theta0 : float
        Operating angle the plant was linearized at [rad], kept with the loop.

    Returns
    -------
    Loop

    Raises
    ------
    ValueError
        If the plant is not continuous-time SISO, the PID's period is not Tu, or
        delay_samples is negative.
    """
    positive("Tu", Tu)
    require("plant", f"{type(plant).__name__} with dt={plant.dt}",
             plant.isctime(strict=True) and plant.issiso(), "a continuous-time SISO system")
    require("pid", f"{type(pid).__name__} with dt={pid.dt}",
             pid.isdtime(strict=True) and pid.issiso()
             and math.isclose(pid.dt, Tu, rel_tol=1e-9),
             f"a SISO controller sampled at Ty = Tu = {Tu!r} s (Ty != Tu is not modelled)")
    require("delay_samples", delay_samples,
             isinstance(delay_samples, int) and delay_samples >= 0, "an integer >= 0")
    require("theta0", theta0, math.isfinite(theta0), "a finite angle [rad]")
    P = control.tf(control.sample_system(plant, Tu, method="zoh"))
    delay = control.tf([1.0], np.r_[1.0, np.zeros(delay_samples)], Tu)     # z^-d
    L = pid * delay * P
    return Loop(P=P, C=pid, L=L, S=control.feedback(1, L), T=control.feedback(L, 1),
                theta0=theta0, delay_samples=delay_samples)


@dataclass(frozen=True)
class Margins:
    """Stability margins and bandwidth of a sampled loop.

    Attributes
    ----------
    gain_margin : float
        Gain margin [-]: the factor on L that brings the Nyquist plot to -1 at the phase
        crossover closest to gain 1 (python-control's choice); below 1 for a loop that a
        gain decrease destabilizes; inf without a phase crossover.
    gain_margin_db : float
        The same in decibels [dB].
    phase_margin_deg : float
        Phase margin at the gain crossover with the smallest margin [deg]; inf without one.
    phase_crossover_hz : float
        Frequency of the gain margin [Hz]; NaN without a phase crossover.
    gain_crossover_hz : float
        Frequency of the phase margin [Hz]; NaN without a gain crossover.
    modulus_margin : float
        1 / max |S|, the shortest distance from the Nyquist plot to -1 [-].
    modulus_margin_hz : float
        Frequency of max |S| [Hz].
    bandwidth_hz : float
        First frequency where |T| drops below -3 dB [Hz]; NaN if |T| starts below -3 dB
        or never drops below it up to the Nyquist frequency.
    """

    gain_margin: float
    gain_margin_db: float
    phase_margin_deg: float
    phase_crossover_hz: float
    gain_crossover_hz: float
    modulus_margin: float
    modulus_margin_hz: float
    bandwidth_hz: float


def _grid(dt: float, n_freq: int) -> np.ndarray:
    """``n_freq`` log-spaced frequencies [rad/s] from 1e-5 Nyquist to Nyquist, pi / dt."""
    require("n_freq", n_freq, isinstance(n_freq, int) and n_freq >= 16, "an integer >= 16")
    return np.geomspace(1e-5 * math.pi / dt, math.pi / dt, n_freq)


def refine_min(f, w: np.ndarray, i: int) -> float:
    """The minimizer of a scalar function between the neighbours of a grid point.

    Parameters
    ----------
    f : callable
        ``f(w) -> float``.
    w : ndarray
        The grid.
    i : int
        The grid point whose neighbours bound the search.

    Returns
    -------
    float
        The minimizer, or ``w[i]`` when no point between is lower.
    """
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
    x = optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                 options={"xatol": 1e-10 * hi}).x
    return x if f(x) < f(w[i]) else w[i]


def _crossings(f, w: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Roots of the scalar function ``f`` in each grid interval where ``values`` change sign."""
    i = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    return np.array([optimize.brentq(f, w[j], w[j + 1], xtol=1e-12 * w[j + 1]) for j in i])


def margins(loop: Loop, n_freq: int = 20000) -> Margins:
    """Gain, phase and modulus margins and bandwidth of a loop.

    All come from L(exp(j omega Tu)) on ``n_freq`` log-spaced frequencies from 1e-5 times
    the Nyquist frequency pi / Tu up to it (a crossing below the grid is not seen), each
    crossing refined by root finding on the model between its two grid neighbours:
    phase crossovers where Im L changes sign with Re L < 0 (and the Nyquist frequency
    itself when L(-1) < 0), gain crossovers where |L| crosses 1, the bandwidth the first
    where |T| crosses 1/sqrt(2). The modulus margin is the grid's smallest |1 + L|
    refined by a bounded scalar search between its grid neighbours. The margins picked
    are python-control's (:func:`control.stability_margins`): the gain margin closest to
    1 on a log scale, the smallest phase margin. That function itself is not used: its
    polynomial method finds spurious crossings for loops sampled this fast, and its
    interpolated-data method is slow on a grid this dense.

    Parameters
    ----------
    loop : Loop
        The sampled loop.
    n_freq : int
        Number of grid frequencies.

    Returns
    -------
    Margins

    Raises
    ------
    ValueError
        If n_freq is not an integer >= 16.
    """
    dt = loop.L.dt
    w = _grid(dt, n_freq)

    def response(sys, x):
        return sys(np.exp(1j * np.asarray(x) * dt))

    L = response(loop.L, w)
    w_pc = _crossings(lambda x: response(loop.L, x).imag, w, L.imag)
    if w_pc.size:
        w_pc = w_pc[response(loop.L, w_pc).real < 0.0]
    if L[-1].real < 0.0:                  # z = -1: L is real there
        w_pc = np.append(w_pc, w[-1])
    gms = 1.0 / np.abs(response(loop.L, w_pc))
    w_gc = _crossings(lambda x: abs(response(loop.L, x)) - 1.0, w, np.abs(L) - 1.0)
    pms = np.degrees(np.angle(-response(loop.L, w_gc)))
    i_gm = int(np.argmin(np.abs(np.log(gms)))) if gms.size else None
    i_pm = int(np.argmin(np.abs(pms))) if pms.size else None

    def distance(x):                      # |1 + L| = 1 / |S|
        return float(np.abs(1.0 + response(loop.L, x)))

    w_ms = refine_min(distance, w, int(np.argmin(np.abs(1.0 + L))))
    Tmag = np.abs(response(loop.T, w))
    w_bw = _crossings(lambda x: abs(response(loop.T, x)) - _MINUS_3_DB, w, Tmag - _MINUS_3_DB)
    bandwidth = w_bw[0] if w_bw.size and Tmag[0] >= _MINUS_3_DB else math.nan
    hz = 1.0 / (2.0 * math.pi)
    gm = math.inf if i_gm is None else float(gms[i_gm])
    return Margins(gain_margin=gm, gain_margin_db=20.0 * math.log10(gm),
                   phase_margin_deg=math.inf if i_pm is None else float(pms[i_pm]),
                   phase_crossover_hz=math.nan if i_gm is None else float(w_pc[i_gm]) * hz,
                   gain_crossover_hz=math.nan if i_pm is None else float(w_gc[i_pm]) * hz,
                   modulus_margin=distance(w_ms), modulus_margin_hz=float(w_ms) * hz,
                   bandwidth_hz=float(bandwidth) * hz)
