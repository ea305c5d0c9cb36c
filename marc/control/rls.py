"""Conditional recursive least squares of J, D, U (eqs. 4-8, 18), from measured signals.

Symbols
-------
vartheta = [J, D, U]       : parameters (eq. 4); hat: their estimate
phi = [y'', y', sin y]     : regressor (eq. 4), y the encoder angle [rad]
u                          : applied torque [N m];  model u = phi^T vartheta
L, P                       : gain and covariance (eq. 6); lambda: forgetting factor
Proj                       : projection onto [min, max] per parameter (eq. 7)
M[k]                       : PE matrix, mean of phi phi^T over the last W regressors (eq. 8);
                             kappa = its smallest eigenvalue
gate (18)                  : theta_d > 0.1 rad and |theta_d'| > 0.5 rad/s and
                             |theta_d''| > 1 rad/s^2

Regressor (the documented choice)
---------------------------------
Differentiating a quantized encoder at 0.4 ms is hopeless (one count, 4.8e-5 rad, over
(0.4 ms)^2 is 300 rad/s^2). Instead both sides of eq. 2 are filtered with one triangular
kernel w of half-width L = span (unit area, centre t_c = now - L):

    J (w * theta'') + D (w * theta') + U (w * sin theta) = (w * u)

which holds exactly because the filter is linear. With the samples y_0 .. y_2M over the
window (M = L / Ty):

* w * theta''  = (y_2M - 2 y_M + y_0) / L^2                     (exact for any C1 motion)
* w * theta'   = (mean of y over the right half - over the left half) / L (trapezoid)
* w * sin y    = trapezoid sum of w(t_j) sin(y_j) Ty
* w * u        = sum of u_j times the exact integral of w over tick j (u is held)

so the torque side is exact and the angle side has only O(Ty^2) quadrature error; the
quantization enters phi_1 attenuated by 4 / L^2 instead of 4 / Ty^2.

Friction (beyond the paper)
---------------------------
With ``friction``, a fourth parameter Fc (Coulomb torque [N m]) has the regressor
w * tanh(v / v_s): the sign of the velocity, smoothed over |v| < v_s (0.05 rad/s by
default) so the regressor and the feedforward stay continuous through a reversal, and the
velocity v from a central difference of the encoder over +-2 ms (the sign needs no accuracy
away from zero velocity). The PE matrix is then 4x4.

Forgetting
----------
``scalar``: eq. 6 with one factor lambda: P <- (I - L phi^T) P / lambda.

``per_parameter``: the paper's per-parameter factors (Table 2: 0.995, 0.950, 0.900 for
J, D, U). Applying them as P <- Lambda^-1/2 (I - L phi^T) P Lambda^-1/2 inflates the
cross-covariances as well and drifts even on noise-free data (docs/reports/method.md).
marc instead reads forgetting with
factor lambda_i as what it does to the variance of parameter i, an inflation by
(1/lambda_i - 1) of it per update, and applies it to a fixed variance scale s
(``inflation``), as a random-walk model of each parameter:

    L = P phi / (1 + phi^T P phi),   P <- (I - L phi^T) P + diag((1/lambda_i - 1) s)

so each parameter keeps its own rate of forgetting, no cross-covariance is inflated and P
grows at most linearly while the gate holds updates back. tests/test_rls.py holds both
forms to their recovery of an off-nominal plant; docs/reports/method.md gives the numbers.
"""

from __future__ import annotations

import math
import operator
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["TriangularRegressor", "RlsConfig", "ConditionalRls", "min_eig_sym3"]


class TriangularRegressor:
    """Filtered regressor and torque of eq. 4 from the encoder and the applied torque.

    Parameters
    ----------
    M : int
        Half-width of the triangular kernel in samples of Ty (L = M Ty).
    Ty : float
        Sampling period [s] (the encoder and the torque share it: Ty = Tu).
    friction_velocity : float
        v_s [rad/s] of the smoothed sign tanh(v / v_s) of the Coulomb-friction regressor;
        0 (default) leaves it out.
    velocity_half_span : int
        Samples on each side of the central difference that gives v for that regressor.
    """

    def __init__(self, M: int, Ty: float, friction_velocity: float = 0.0,
                 velocity_half_span: int = 5) -> None:
        self.M = M
        self.friction_velocity = friction_velocity
        self._h = velocity_half_span
        self._Ty = Ty
        L = M * Ty
        n = 2 * M + 1
        c1 = [0.0] * n
        c1[0], c1[M], c1[2 * M] = 1.0 / L**2, -2.0 / L**2, 1.0 / L**2
        c2 = [0.0] * n
        for j in range(n):
            side = 1.0 if j > M else (-1.0 if j < M else 0.0)
            edge = 0.5 if j in (0, M, 2 * M) else 1.0
            c2[j] = side * edge * Ty / L**2
        w = [(M - abs(j - M)) / M**2 for j in range(n)]          # Ty * w(t_j)
        self._c1, self._c2, self._c3 = c1, c2, w
        self._c4 = [0.5 * (w[j] + w[j + 1]) for j in range(n - 1)]   # int of w over tick j
        self.reset()

    def reset(self) -> None:
        """Forget all samples."""
        self._y: deque[float] = deque(maxlen=2 * self.M + 1)
        self._u: deque[float] = deque(maxlen=2 * self.M + 1)

    def push(self, y: float, u: float) -> None:
        """Add the sample of one tick and the torque held after it.

        Parameters
        ----------
        y : float
            Encoder sample [rad].
        u : float
            Torque held after it [N m].
        """
        self._y.append(y)
        self._u.append(u)

    @property
    def ready(self) -> bool:
        """Whether a full window of samples is there."""
        return len(self._y) == 2 * self.M + 1

    def regress(self) -> tuple[float, ...]:
        """Filtered (theta'', theta', sin theta) and torque over the last window.

        The window ends at the latest sample; the torque after the latest sample is not
        used. The centre is M samples before the latest one.

        Returns
        -------
        phi1, phi2, phi3[, phi4] : float
            [rad/s^2], [rad/s], [-] and, with friction, the filtered smoothed sign [-].
        u : float
            Filtered torque [N m].
        """
        y, mul = self._y, operator.mul
        phi = (sum(map(mul, self._c1, y)), sum(map(mul, self._c2, y)),
               sum(map(mul, self._c3, map(math.sin, y))))
        if self.friction_velocity:
            phi += (sum(map(mul, self._c3, self._velocity_sign(list(y)))),)
        # c4 has one entry fewer than the window: the torque after the newest sample drops out
        return (*phi, sum(map(mul, self._c4, self._u)))

    def _velocity_sign(self, y: list[float]) -> list[float]:
        """tanh(v / v_s) at each sample, v by a central difference over +-h samples
        (one-sided near the window's ends, where the kernel weight is small)."""
        h, last, vs = self._h, len(y) - 1, self.friction_velocity * self._Ty
        out = []
        for j in range(len(y)):
            a, b = max(j - h, 0), min(j + h, last)
            out.append(math.tanh((y[b] - y[a]) / ((b - a) * vs)))
        return out


def min_eig_sym3(a11: float, a12: float, a13: float, a22: float, a23: float, a33: float) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix (closed form, trigonometric).

    Parameters
    ----------
    a11, a12, a13, a22, a23, a33 : float
        Upper triangle.

    Returns
    -------
    float
    """
    p1 = a12 * a12 + a13 * a13 + a23 * a23
    q = (a11 + a22 + a33) / 3.0
    b11, b22, b33 = a11 - q, a22 - q, a33 - q
    p2 = b11 * b11 + b22 * b22 + b33 * b33 + 2.0 * p1
    if p2 <= 1e-300:
        return q
    p = math.sqrt(p2 / 6.0)
    det = (b11 * (b22 * b33 - a23 * a23) - a12 * (a12 * b33 - a23 * a13)
           + a13 * (a12 * a23 - b22 * a13))
    r = max(-1.0, min(1.0, det / (2.0 * p**3)))
    return q + 2.0 * p * math.cos(math.acos(r) / 3.0 + 2.0 * math.pi / 3.0)


@dataclass(frozen=True)
class RlsConfig:
    """Settings of the conditional RLS (see :class:`marc.config.EstimatorConfig`).

    Attributes
    ----------
    forgetting : str
        ``"per_parameter"`` or ``"scalar"``.
    lambdas : tuple of n floats
        Per-parameter factors for J, D, U (and Fc) (per_parameter).
    lam : float
        Scalar factor (scalar).
    p0 : tuple of n floats
        Initial covariance diagonal.
    inflation : float
        Variance scale s of the per-parameter forgetting.
    lower, upper : tuple of n floats
        Projection bounds of J, D, U (and Fc) (eq. 7).
    kappa_min : float
        PE threshold on the smallest eigenvalue of M[k] (eq. 8).
    window : int
        W of eq. 8.
    theta_min, omega_min, alpha_min : float
        Gate (18) on the desired trajectory [rad], [rad/s], [rad/s^2].
    """

    forgetting: str
    lambdas: tuple[float, ...]
    lam: float
    p0: tuple[float, ...]
    inflation: float
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    kappa_min: float
    window: int
    theta_min: float
    omega_min: float
    alpha_min: float


class ConditionalRls:
    """RLS of [J, D, U] (or [J, D, U, Fc]) with projection, forgetting and the PE gates
    (eqs. 5-8, 18).

    Parameters
    ----------
    cfg : RlsConfig
        Settings, one entry per parameter.
    initial : tuple of n floats
        Initial estimate of J, D, U (Table 2: the nominal values) and Fc.

    Attributes
    ----------
    estimate : list of n floats
        Current J [kg m^2], D [N m s/rad], U [N m] (and Fc [N m]).
    P : list of n lists of n floats
        Covariance.
    kappa : float
        Smallest eigenvalue of the PE matrix at the last call.
    gate : bool
        Whether the gate (18) held at the last call.
    updated : bool
        Whether the last call updated the estimate.
    """

    def __init__(self, cfg: RlsConfig, initial: tuple[float, float, float]) -> None:
        self.cfg = cfg
        self.initial = tuple(initial)
        self.n = len(self.initial)
        if not all(len(v) == self.n for v in (cfg.lambdas, cfg.p0, cfg.lower, cfg.upper)):
            raise ValueError("RLS settings and initial estimate differ in length")
        self._inflation = [(1.0 / lam - 1.0) * cfg.inflation for lam in cfg.lambdas]
        self.reset()

    def reset(self) -> None:
        """Back to the initial estimate and covariance; empty PE window."""
        c = self.cfg
        n = self.n
        self.estimate = [min(max(v, lo), hi) for v, lo, hi in zip(self.initial, c.lower, c.upper)]
        self.P = [[c.p0[i] if i == j else 0.0 for j in range(n)] for i in range(n)]
        self._window: deque[list[float]] = deque()         # upper triangles of phi phi^T
        self._S = [0.0] * (n * (n + 1) // 2)
        self._since_refresh = 0
        self.kappa = 0.0
        self.gate = False
        self.updated = False

    def _pe(self, phi: tuple[float, ...]) -> float:
        """Push phi into the moving window and return kappa (eq. 8)."""
        S, n = self._S, self.n
        outer = [phi[i] * phi[j] for i in range(n) for j in range(i, n)]   # upper triangle
        S[:] = map(operator.add, S, outer)
        self._window.append(outer)
        if len(self._window) > self.cfg.window:
            S[:] = map(operator.sub, S, self._window.popleft())
        self._since_refresh += 1
        if self._since_refresh >= self.cfg.window:          # keep the running sum exact
            self._since_refresh = 0
            S[:] = [sum(col) for col in zip(*self._window)]
        W = self.cfg.window
        if n == 3:
            return min_eig_sym3(*(v / W for v in S))
        M = np.zeros((n, n))
        M[np.triu_indices(n)] = S
        return float(np.linalg.eigvalsh(M / W, UPLO="U")[0])

    def _project(self, i: int, delta: float) -> None:
        """Eq. 7, then clip into the box."""
        c, est = self.cfg, self.estimate
        if (est[i] >= c.upper[i] and delta >= 0.0) or (est[i] <= c.lower[i] and delta <= 0.0):
            return
        est[i] = min(max(est[i] + delta, c.lower[i]), c.upper[i])

    def update(self, phi: tuple[float, ...], u: float, theta_d: float, omega_d: float,
               alpha_d: float) -> bool:
        """One conditional update (eqs. 5-8), gated by (18) and by kappa > kappa_min.

        Parameters
        ----------
        phi : tuple of n floats
            Regressor [rad/s^2, rad/s, -(, -)].
        u : float
            Torque [N m].
        theta_d, omega_d, alpha_d : float
            Desired state at the regressor's instant, for the gate (18).

        Returns
        -------
        bool
            Whether the estimate was updated; otherwise estimate and P are unchanged.
        """
        c = self.cfg
        self.kappa = self._pe(phi)
        self.gate = (theta_d > c.theta_min and abs(omega_d) > c.omega_min
                     and abs(alpha_d) > c.alpha_min)
        self.updated = self.gate and self.kappa > c.kappa_min
        if not self.updated:
            return False
        est, P, r = self.estimate, self.P, range(self.n)
        lam = c.lam if c.forgetting == "scalar" else 1.0
        Pphi = [sum(map(operator.mul, row, phi)) for row in P]
        denom = lam + sum(map(operator.mul, phi, Pphi))
        e = u - sum(map(operator.mul, phi, est))
        gain = [v / denom for v in Pphi]                                  # L, eq. 6
        for i in r:
            self._project(i, gain[i] * e)                                 # eqs. 5, 7
        # (I - L phi^T) P = P - L (P phi)^T, kept symmetric; P is symmetric, so the
        # symmetrized update is P - (L Pphi^T + Pphi L^T) / 2
        if c.forgetting == "scalar":
            inv = 1.0 / lam
            self.P = [[(P[i][j] - 0.5 * (gain[i] * Pphi[j] + gain[j] * Pphi[i])) * inv
                       for j in r] for i in r]
        else:
            q = self._inflation
            self.P = [[P[i][j] - 0.5 * (gain[i] * Pphi[j] + gain[j] * Pphi[i])
                       + (q[i] if i == j else 0.0) for j in r] for i in r]
        return True
