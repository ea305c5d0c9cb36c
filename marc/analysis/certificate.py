"""Circle-criterion stability certificate of the PID loop.

The paper leaves "a design approach that rigorously guarantees the stability of the system
with respect to the nonlinearity" to future work (section 6). This module certifies the
PID loop of section 4.1, designed on the nominal model 1 / (J_nom s^2 + D_nom s), against
the true plant of eq. 2, J theta'' + D theta' + U sin(theta) = u, by the discrete-time
circle criterion. The unbalance torque psi(theta) = U sin(theta) is a sector-bounded
nonlinearity, the mismatch of J and D between design model and plant a parametric
uncertainty checked point by point, and the feedforward a bounded exogenous input.

The sampled loop is put in Lur'e form: with the reference and the feedforward at zero,
theta = -G psi(theta) at the sample instants, G = P / (1 + C P z^-d), P the plant without
unbalance, 1 / (J s^2 + D s), sampled with a zero-order hold at Ty, C marc's PID
(:func:`marc.analysis.linear.discrete_pid`) and d the computation delay. If
G / (1 + alpha G) is stable and the Nyquist plot of G keeps out of the critical disk of
the sector [alpha, beta] (stays inside it when alpha < 0), every psi in the sector gives a
globally exponentially stable loop, with one quadratic Lyapunov function for all of them
(Kalman-Yakubovich-Popov lemma).

What is certified, for the sampled model above:

- ``sector="global"``: U sin(theta) lies in [SINC_MIN U, U], since sin(x)/x lies in
  [SINC_MIN, 1], SINC_MIN = cos(x*) = -0.2172 at the first x* > 0 with tan(x*) = x*
  (x* = 4.4934 rad). Certified: the origin is globally exponentially stable and, the
  Lyapunov function being common and quadratic, the loop is input-to-state stable from
  the reference and the feedforward, which enter the linear part additively: bounded
  reference and feedforward give a bounded angle, whatever produces them (an adaptive
  feedforward too, as long as the projection of eq. 7 keeps its estimates bounded).
- ``sector="incremental"``: the slope U cos(theta) lies in [-U, U], so the difference of
  two solutions under the same inputs obeys a Lur'e system with a time-varying gain in
  that sector. Certified in addition: any two solutions converge to each other, so a
  periodic reference with a feedforward that does not depend on the loop's state has one
  periodic steady state, which the tracking error reaches from any initial state.

What is not certified:

- between samples: the unbalance torque is taken at the sample instant and held over
  Ty like the command, while the plant's U sin(theta(t)) changes within the sample (by
  about U |theta'| Ty);
- the multirate frame: only Tu = Ty is modelled; Tr, T_rls and the lifting of the PTC
  enter only as the exogenous feedforward;
- the torque limit and the PID's anti-windup (the PID is its linear part), Coulomb and
  Stribeck friction, cogging, the current loop, the two-inertia coupling, encoder
  quantization and noise;
- the parametric uncertainty between the points checked: :func:`certify` certifies one
  (J, D, U) plant; :func:`certified_region` bisects U exactly in the sense that the
  sectors are nested in U, but says nothing between its grid ratios of J;
- the frequency condition is checked on a dense grid with a local refinement of its
  minimum, not proven at every frequency: read a margin near 0 as not certified.

Symbols
-------
J_nom, D_nom   : design model of the PID [kg m^2], [N m s/rad] (paper 4.1, Table 2)
J_true, D_true : inertia and damping of the plant [kg m^2], [N m s/rad] (eq. 2)
U_true         : unbalance torque of the plant [N m] (eq. 2)
psi            : the nonlinearity, psi(theta) = U sin(theta) [N m]
alpha, beta    : sector bounds [N m/rad]: alpha theta^2 <= psi(theta) theta <= beta theta^2
G              : linear part seen by psi [rad/(N m)], theta = -G psi(theta)
P, C, d        : plant sampled at Ty, PID, computation delay [samples]
Ty             : sampling period, equal to the hold period Tu [s]
margin         : signed distance of the Nyquist plot of G from the critical region
                 [rad/(N m)], positive when the disk condition holds
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

import control
import numpy as np
from scipy import optimize

from marc.analysis.linear import discrete_pid, refine_min, rigid_plant
from marc.typed.arguments import positive, require

__all__ = ["SINC_MIN", "CircleResult", "circle_criterion", "certify", "CertifiedRegion",
           "certified_region", "bisect_boundary"]

_SINC_MIN_ARG = optimize.brentq(lambda x: x * math.cos(x) - math.sin(x), math.pi, 1.5 * math.pi)
SINC_MIN = math.sin(_SINC_MIN_ARG) / _SINC_MIN_ARG
"""min sin(x)/x over x, at x* in (pi, 3 pi / 2) where d/dx sin(x)/x = 0, i.e. tan(x*) = x*."""


@dataclass(frozen=True)
class CircleResult:
    """Outcome of the circle criterion for one linear part and sector.

    Attributes
    ----------
    holds : bool
        Whether the criterion holds: ``stable`` and ``margin`` > 0.
    stable : bool
        Whether G / (1 + alpha G) is stable (the loop closed with the gain alpha).
    margin : float
        Signed distance of the Nyquist plot of G from the critical region [G's unit]:
        positive outside the disk (alpha > 0), right of Re = -1/beta (alpha = 0), inside
        the disk (alpha < 0).
    margin_hz : float
        Frequency where the margin is attained [Hz].
    alpha, beta : float
        The sector [G's inverse unit].
    """

    holds: bool
    stable: bool
    margin: float
    margin_hz: float
    alpha: float
    beta: float


def _frequencies(G: control.TransferFunction, n_freq: int) -> np.ndarray:
    """0 and ``n_freq`` log-spaced frequencies [rad/s]: up to Nyquist (discrete), or three
    decades either side of the poles and zeros (continuous)."""
    require("n_freq", n_freq, isinstance(n_freq, int) and n_freq >= 16, "an integer >= 16")
    if G.isdtime():
        top = math.pi / G.dt
        return np.concatenate([[0.0], np.geomspace(1e-6 * top, top, n_freq)])
    features = np.abs(np.concatenate([G.poles(), G.zeros()]))
    features = features[features > 0.0]
    lo, hi = (features.min(), features.max()) if features.size else (1.0, 1.0)
    return np.concatenate([[0.0], np.geomspace(1e-3 * lo, 1e3 * hi, n_freq)])


def circle_criterion(G: control.LTI, alpha: float, beta: float,
                     n_freq: int = 4000) -> CircleResult:
    """Circle criterion for a SISO LTI and a sector [alpha, beta].

    The feedback y = -G psi(y) is absolutely stable for every memoryless, possibly
    time-varying psi with alpha y^2 <= psi(y) y <= beta y^2 if G / (1 + alpha G) is stable
    and the Nyquist plot of G avoids the critical region: the disk whose diameter is
    [-1/alpha, -1/beta] for alpha > 0 (with G / (1 + alpha G) stable the plot encircles
    it as the Nyquist criterion asks), the half-plane Re <= -1/beta for alpha = 0, and
    everything outside the disk with diameter [-1/beta, -1/alpha] for alpha < 0. Works
    for discrete G (frequencies 0 to pi / dt) and continuous G (0, then three decades
    beyond its poles and zeros either side, where a strictly proper G has all but reached
    its value 0 at infinity); the distance is minimized on those ``n_freq`` log-spaced
    frequencies and refined between the grid neighbours of the minimum.

    Parameters
    ----------
    G : control.LTI
        Strictly proper SISO transfer function or state space (no algebraic loop).
    alpha : float
        Lower sector bound [G's inverse unit], below beta.
    beta : float
        Upper sector bound [G's inverse unit], > 0.
    n_freq : int
        Number of grid frequencies.

    Returns
    -------
    CircleResult

    Raises
    ------
    ValueError
        If G is not SISO with a timebase or not strictly proper, beta <= 0,
        alpha >= beta or n_freq < 16.
    """
    require("G", f"{type(G).__name__} with dt={G.dt}", G.issiso()
             and (G.isdtime(strict=True) or G.isctime(strict=True)),
             "a SISO system, continuous or discrete")
    G = control.tf(G)
    num, den = np.trim_zeros(G.num[0][0], "f"), np.trim_zeros(G.den[0][0], "f")
    require("G", f"numerator degree {num.size - 1}, denominator degree {den.size - 1}",
             num.size < den.size, "a strictly proper system")
    positive("beta", beta)
    require("alpha", alpha, math.isfinite(alpha) and alpha < beta,
             f"a number below beta = {beta!r}")
    poles = np.roots(np.polyadd(den, alpha * num))       # of G / (1 + alpha G)
    stable = bool(np.all(np.abs(poles) < 1.0) if G.isdtime() else np.all(poles.real < 0.0))
    if alpha == 0.0:
        def distance(g):
            return g.real + 1.0 / beta
    else:
        center = -0.5 * (1.0 / alpha + 1.0 / beta)
        radius = 0.5 * abs(1.0 / alpha - 1.0 / beta)

        def distance(g):
            return math.copysign(1.0, alpha) * (np.abs(g - center) - radius)

    dt = G.dt if G.isdtime() else None

    def at(w):
        x = np.exp(1j * np.asarray(w) * dt) if dt else 1j * np.asarray(w)
        with np.errstate(divide="ignore", invalid="ignore"):   # a pole on the contour
            return np.nan_to_num(distance(np.polyval(num, x) / np.polyval(den, x)),
                                 nan=-math.inf, posinf=math.inf, neginf=-math.inf)

    w = _frequencies(G, n_freq)
    d = at(w)
    i = int(np.argmin(d))
    w_min = refine_min(lambda x: float(at(x)), w, i)
    margin = float(at(w_min))
    return CircleResult(holds=stable and margin > 0.0, stable=stable, margin=margin,
                        margin_hz=float(w_min) / (2.0 * math.pi), alpha=float(alpha),
                        beta=float(beta))


def _sector(U_true: float, sector: str) -> tuple[float, float]:
    """The sector [alpha, beta] of U sin(theta) (``global``) or of its slope (``incremental``)."""
    require("sector", sector, sector in ("global", "incremental"),
             "'global' or 'incremental'")
    return (SINC_MIN * U_true if sector == "global" else -U_true), U_true


def certify(J_nom: float, D_nom: float, U_true: float, J_true: float, D_true: float,
            pole: float, Ty: float, derivative_tau: float, delay_samples: int = 0,
            sector: Literal["global", "incremental"] = "global",
            n_freq: int = 4000) -> CircleResult:
    """Circle criterion of the PID loop on one true plant of eq. 2.

    The PID placed on 1 / (J_nom s^2 + D_nom s) (poles at -pole), sampled at Ty = Tu,
    drives J_true theta'' + D_true theta' + U_true sin(theta) = u through a zero-order
    hold and ``delay_samples`` of delay; the unbalance is the sector nonlinearity (see
    the module docstring for what a ``holds`` certifies and what it does not).

    Parameters
    ----------
    J_nom : float
        Inertia of the design model [kg m^2].
    D_nom : float
        Damping of the design model [N m s/rad].
    U_true : float
        Unbalance torque of the plant [N m], > 0.
    J_true : float
        Inertia of the plant [kg m^2].
    D_true : float
        Damping of the plant [N m s/rad].
    pole : float
        Triple closed-loop pole of the design at -pole [rad/s].
    Ty : float
        Sampling and hold period [s].
    derivative_tau : float
        Derivative filter time constant [s].
    delay_samples : int
        Computation delay [samples].
    sector : {"global", "incremental"}
        Sector of U sin(theta), [SINC_MIN U, U], or of its slope, [-U, U].
    n_freq : int
        Number of grid frequencies of the circle criterion.

    Returns
    -------
    CircleResult
        alpha, beta in [N m/rad], margin in [rad/(N m)].

    Raises
    ------
    ValueError
        If a parameter is out of range or the sector unknown.
    """
    positive("U_true", U_true)
    G = _linear_part(J_nom, D_nom, J_true, D_true, pole, Ty, derivative_tau, delay_samples)
    return circle_criterion(G, *_sector(U_true, sector), n_freq)


def _linear_part(J_nom: float, D_nom: float, J_true: float, D_true: float, pole: float,
                 Ty: float, derivative_tau: float,
                 delay_samples: int) -> control.TransferFunction:
    """G = P / (1 + C P z^-d): the PID loop on 1 / (J_true s^2 + D_true s), seen by psi."""
    require("delay_samples", delay_samples,
             isinstance(delay_samples, int) and delay_samples >= 0, "an integer >= 0")
    C = discrete_pid(J_nom, D_nom, pole, Ty, derivative_tau)
    P = control.tf(control.sample_system(rigid_plant(J_true, D_true, 0.0), Ty, method="zoh"))
    delay = control.tf([1.0], np.r_[1.0, np.zeros(delay_samples)], Ty)     # z^-d
    return control.feedback(P, C * delay)


def bisect_boundary(is_unstable: Callable[[float], bool], lo: float, hi: float,
                    tol: float) -> tuple[float, float]:
    """Bracket a stability boundary by bisection.

    ``is_unstable`` must differ at ``lo`` and ``hi`` (either may be the unstable end);
    the interval is halved, keeping the two ends different, until it is at most ``tol``
    wide. One boundary is found even if there are several in between.

    Parameters
    ----------
    is_unstable : callable
        ``is_unstable(x) -> bool``: whether the loop at parameter value x is unstable (a
        simulation on the bench, or ``not certify(...).holds``).
    lo : float
        Lower end of the search interval.
    hi : float
        Upper end of the search interval, above lo.
    tol : float
        Width of the returned bracket, > 0.

    Returns
    -------
    stable, unstable : float
        The ends of the final bracket: a value found stable and one found unstable, at
        most ``tol`` apart.

    Raises
    ------
    ValueError
        If lo >= hi, tol <= 0, or is_unstable(lo) == is_unstable(hi).
    """
    require("hi", hi, math.isfinite(lo) and math.isfinite(hi) and lo < hi,
             f"a finite number above lo = {lo!r}")
    positive("tol", tol)
    lo_unstable = bool(is_unstable(lo))
    require("hi", hi, bool(is_unstable(hi)) != lo_unstable,
             f"an end where is_unstable differs from is_unstable(lo = {lo!r}) = {lo_unstable}")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if bool(is_unstable(mid)) == lo_unstable:
            lo = mid
        else:
            hi = mid
    return (hi, lo) if lo_unstable else (lo, hi)


@dataclass(frozen=True)
class CertifiedRegion:
    """Largest certified unbalance at each inertia mismatch.

    Attributes
    ----------
    j_ratio : numpy.ndarray, shape (n,)
        Grid of J_true / J_nom [-], increasing.
    U_max : numpy.ndarray, shape (n,)
        Largest certified U_true at each ratio [N m], to within ``tol`` below the
        boundary; ``U_hi`` where the whole range is certified; NaN where not even
        U_true = tol is.
    U_hi : float
        Top of the searched range [N m].
    tol : float
        Resolution of the bisection in U and the smallest U tried [N m].
    """

    j_ratio: np.ndarray
    U_max: np.ndarray
    U_hi: float
    tol: float

    def j_ratio_range(self, U: float) -> tuple[float, float]:
        """Largest certified J mismatch on the grid at unbalance ``U``.

        Parameters
        ----------
        U : float
            Unbalance torque [N m].

        Returns
        -------
        lo, hi : float
            The smallest and largest grid ratio of the unbroken run of ratios around
            J_true = J_nom (the grid ratio nearest 1) whose U_max is at least U.

        Raises
        ------
        ValueError
            If U is not certified at the grid ratio nearest 1.
        """
        ok = self.U_max >= U                          # False where NaN
        i = int(np.argmin(np.abs(np.log(self.j_ratio))))
        require("U", U, bool(ok[i]),
                 f"an unbalance certified at J_true / J_nom = {self.j_ratio[i]!r} "
                 f"(U_max = {self.U_max[i]!r} N m)")
        lo = hi = i
        while lo > 0 and ok[lo - 1]:
            lo -= 1
        while hi < ok.size - 1 and ok[hi + 1]:
            hi += 1
        return float(self.j_ratio[lo]), float(self.j_ratio[hi])


def certified_region(J_nom: float, D_nom: float, pole: float, Ty: float,
                     derivative_tau: float, j_ratios: np.ndarray, U_hi: float,
                     D_true: float | None = None, delay_samples: int = 0,
                     sector: Literal["global", "incremental"] = "global",
                     tol: float = 1e-3, n_freq: int = 4000) -> CertifiedRegion:
    """Largest certified U_true along each ray J_true / J_nom = const.

    At each ratio the certified set of U_true is an interval (0, U*]: the sectors grow
    with U and nest, so a certificate at U holds below it too. U* is found by
    :func:`bisect_boundary` on ``not certify(...).holds`` between tol and U_hi.

    Parameters
    ----------
    J_nom : float
        Inertia of the design model [kg m^2].
    D_nom : float
        Damping of the design model [N m s/rad].
    pole : float
        Triple closed-loop pole of the design at -pole [rad/s].
    Ty : float
        Sampling and hold period [s].
    derivative_tau : float
        Derivative filter time constant [s].
    j_ratios : array_like, shape (n,)
        J_true / J_nom to sweep [-], positive and increasing.
    U_hi : float
        Largest U_true searched [N m].
    D_true : float or None
        Damping of the plant [N m s/rad]; None: D_nom.
    delay_samples : int
        Computation delay [samples].
    sector : {"global", "incremental"}
        Sector of the nonlinearity (:func:`certify`).
    tol : float
        Resolution in U_true and the smallest U_true tried [N m], below U_hi.
    n_freq : int
        Number of grid frequencies of the circle criterion.

    Returns
    -------
    CertifiedRegion

    Raises
    ------
    ValueError
        If j_ratios is not positive and increasing, tol is not in (0, U_hi), or a
        parameter of :func:`certify` is out of range.
    """
    j_ratios = np.asarray(j_ratios, dtype=float)
    require("j_ratios", j_ratios.tolist(), j_ratios.ndim == 1 and j_ratios.size >= 1
             and bool(np.all(j_ratios > 0.0)) and bool(np.all(np.diff(j_ratios) > 0.0)),
             "a 1-D array of positive, increasing ratios")
    positive("U_hi", U_hi)
    require("tol", tol, 0.0 < tol < U_hi, f"a resolution in (0, U_hi = {U_hi!r}) N m")
    D_true = D_nom if D_true is None else D_true
    U_max = np.empty(j_ratios.size)
    for n, ratio in enumerate(j_ratios):
        G = _linear_part(J_nom, D_nom, ratio * J_nom, D_true, pole, Ty, derivative_tau,
                         delay_samples)

        def is_unstable(U, G=G):
            return not circle_criterion(G, *_sector(U, sector), n_freq).holds

        if is_unstable(tol):
            U_max[n] = math.nan
        elif not is_unstable(U_hi):
            U_max[n] = U_hi
        else:
            U_max[n] = bisect_boundary(is_unstable, tol, U_hi, tol)[0]
    return CertifiedRegion(j_ratio=j_ratios, U_max=U_max, U_hi=float(U_hi), tol=float(tol))
