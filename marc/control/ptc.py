"""Multirate perfect tracking control (PTC), eqs. 9-12.

Symbols
-------
A_c, B_c : continuous model x' = A_c x + B_c u, x = [theta, theta'] (eq. 3, or eq. 16 for
           Algorithm II)
Ad, Bd   : exact zero-order-hold discretization at Ty = Tu (eq. 9)
A, B     : lifted frame model over Tr = 2 Tu (eq. 10): A = Ad^2, B = [Ad Bd, Bd]
C, D     : lifted output: C = [Cd; Cd Ad], D = [[0, 0], [Cd Bd, 0]], Cd = [1, 0]
x_d[i]   : desired state [theta_d, theta_d'] at frame instant i (every Tr)
u_PTC[i] : the frame's two torques [u(k), u(k+1)] = B^-1 (x_d[i+1] - A x_d[i]) (eq. 11)
y0       : nominal output C x_d[i] + D u_PTC[i] at the two Tu samples of the frame: the
           reference of the feedback controller (2-DOF structure of Fig. 3)

Everything is plain Python floats: a 2x2 system is cheaper to handle by hand than through
NumPy's per-call overhead at 2.5 kHz.
"""

from __future__ import annotations

import math

__all__ = ["zoh", "linear_part", "LinearizedZoh", "LiftedPtc"]

_TAYLOR_TERMS = 12
_SCALE_LIMIT = 0.05


def zoh(a11: float, a12: float, a21: float, a22: float, b1: float, b2: float,
        T: float) -> tuple[tuple[float, float, float, float], tuple[float, float]]:
    """Exact zero-order-hold discretization of a 2x2 system (eq. 9).

    Ad = exp(A_c T), Bd = int_0^T exp(A_c s) ds B_c by a Taylor series of exp on the
    augmented 3x3 matrix, with scaling and squaring so the scaled ||A_c|| t stays below
    0.05 (12 terms: truncation far below double precision).

    Parameters
    ----------
    a11, a12, a21, a22 : float
        A_c row by row [1/s, -, 1/s^2, 1/s].
    b1, b2 : float
        B_c.
    T : float
        Sampling period [s].

    Returns
    -------
    Ad : tuple of 4 floats
        Row by row.
    Bd : tuple of 2 floats
    """
    norm = max(abs(a11) + abs(a12), abs(a21) + abs(a22)) * T
    squarings = max(0, math.ceil(math.log2(norm / _SCALE_LIMIT))) if norm > _SCALE_LIMIT else 0
    t = T / 2**squarings
    # Phi = sum (A t)^n / n!, Gam = sum A^n t^(n+1) / (n+1)! B, accumulated term by term.
    p11, p12, p21, p22 = 1.0, 0.0, 0.0, 1.0               # (A t)^n / n!, n = 0
    f11, f12, f21, f22 = 1.0, 0.0, 0.0, 1.0               # Phi
    g11, g12, g21, g22 = t, 0.0, 0.0, t                   # sum (A t)^n t / (n+1)!
    for n in range(1, _TAYLOR_TERMS):
        s = t / n
        p11, p12, p21, p22 = ((p11 * a11 + p12 * a21) * s, (p11 * a12 + p12 * a22) * s,
                              (p21 * a11 + p22 * a21) * s, (p21 * a12 + p22 * a22) * s)
        f11 += p11
        f12 += p12
        f21 += p21
        f22 += p22
        w = t / (n + 1)
        g11 += p11 * w
        g12 += p12 * w
        g21 += p21 * w
        g22 += p22 * w
    h1, h2 = g11 * b1 + g12 * b2, g21 * b1 + g22 * b2
    for _ in range(squarings):                            # (Phi, Gam)(2t) = (Phi^2, Phi Gam + Gam)
        h1, h2 = f11 * h1 + f12 * h2 + h1, f21 * h1 + f22 * h2 + h2
        f11, f12, f21, f22 = (f11 * f11 + f12 * f21, f11 * f12 + f12 * f22,
                              f21 * f11 + f22 * f21, f21 * f12 + f22 * f22)
    return (f11, f12, f21, f22), (h1, h2)


def linear_part(J: float, D: float, T: float):
    """ZOH model of the linear part of eq. 3: theta'' = (u - D theta') / J.

    Parameters
    ----------
    J : float
        Inertia [kg m^2].
    D : float
        Damping [N m s/rad].
    T : float
        Sampling period [s].

    Returns
    -------
    Ad : tuple of 4 floats
    Bd : tuple of 2 floats
    """
    return zoh(0.0, 1.0, 0.0, -D / J, 0.0, 1.0 / J, T)


class LinearizedZoh:
    """Exact ZOH of the model linearized at theta_offset (eq. 16), in closed form.

    x' = A x + B u with A = [[0, 1], [-w, -a]], B = [0, b], a = D/J, b = 1/J and
    w = U cos(theta_offset) / J, which changes every frame. For a 2x2 matrix
    exp(T A) = e^(-h) [C(x) I + S(x) (T A + h I)] with h = a T / 2, x = h^2 - w T^2,
    C(x) = cosh(sqrt x) and S(x) = sinh(sqrt x) / sqrt x, entire in x:

        Ad = e^(-h) [[C + h S, T S], [-w T S, C - h S]]

    and, from Bd = A^-1 (Ad - I) B, Bd2 = b Ad12 and Bd1 = b (1 - Ad11) / w, whose
    cancellation at small w is removed by writing it as a divided difference of
    g(x) = C(x) + h S(x) between x0 = h^2 (where g = e^h) and x. Both series are summed to
    x^5, exact to rounding for |x| <= 1e-2 (Table 2: |x| <= 1.1e-5); beyond that
    :func:`zoh` is used. A frame costs about 50 float operations, and a new model (an RLS
    update) only the constants.

    Parameters
    ----------
    J, D, U : float
        Model [kg m^2], [N m s/rad], [N m].
    T : float
        Sampling period [s].

    Attributes
    ----------
    at : callable
        ``at(w) -> (Ad11, Ad12, Ad21, Ad22, Bd1, Bd2)`` for w [1/s^2].
    """

    _C = tuple(1.0 / math.factorial(2 * n) for n in range(6))         # cosh(sqrt x)
    _S = tuple(1.0 / math.factorial(2 * n + 1) for n in range(6))     # sinh(sqrt x)/sqrt x

    def __init__(self, J: float, D: float, U: float, T: float) -> None:
        self.a, self.b, self.T = D / J, 1.0 / J, T
        h = 0.5 * self.a * T
        self._h, self._h2, self._T2, self._E = h, h * h, T * T, math.exp(-h)
        self._g = tuple(c + h * s for c, s in zip(self._C, self._S))   # coefficients of g
        small = self._h2 + abs(U) / J * T * T <= 1e-2
        self.at = self._closed if small else self._direct

    def _direct(self, w: float) -> tuple[float, ...]:
        Ad, Bd = zoh(0.0, 1.0, -w, -self.a, 0.0, self.b, self.T)
        return (*Ad, *Bd)

    def _closed(self, w: float) -> tuple[float, ...]:
        h, x0, T, E, b = self._h, self._h2, self.T, self._E, self.b
        x = x0 - w * self._T2
        c0, c1, c2, c3, c4, c5 = self._C
        s0, s1, s2, s3, s4, s5 = self._S
        C = c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * c5))))
        S = s0 + x * (s1 + x * (s2 + x * (s3 + x * (s4 + x * s5))))
        # (g(x0) - g(x)) / (x0 - x) = sum_n g_n q_n, q_n = (x0^n - x^n) / (x0 - x)
        _, g1, g2, g3, g4, g5 = self._g
        q2 = x + x0
        q3 = x * q2 + x0 * x0
        q4 = x * q3 + x0 * x0 * x0
        q5 = x * q4 + x0 * x0 * x0 * x0
        dd = g1 + g2 * q2 + g3 * q3 + g4 * q4 + g5 * q5
        ES = E * S
        return (E * (C + h * S), ES * T, -ES * w * T, E * (C - h * S),
                b * E * self._T2 * dd, b * ES * T)


class LiftedPtc:
    """Feedforward of one frame of Tr = 2 Tu from a discretized 2x2 model (eqs. 10-11).

    Call :meth:`set_model` with (Ad, Bd) whenever the model changes, then :meth:`frame`
    each Tr.
    """

    def set_model(self, Ad: tuple[float, float, float, float], Bd: tuple[float, float]) -> None:
        """Precompute A = Ad^2, B^-1 and the output row Cd Ad, Cd Bd (eq. 10).

        Parameters
        ----------
        Ad : tuple of 4 floats
            Discrete state matrix, row by row.
        Bd : tuple of 2 floats
            Discrete input matrix.
        """
        d11, d12, d21, d22 = Ad
        b1, b2 = Bd
        self.A = (d11 * d11 + d12 * d21, d11 * d12 + d12 * d22,
                  d21 * d11 + d22 * d21, d21 * d12 + d22 * d22)
        B11, B21 = d11 * b1 + d12 * b2, d21 * b1 + d22 * b2   # column Ad Bd
        B12, B22 = b1, b2                                     # column Bd
        det = B11 * B22 - B12 * B21
        self.Binv = (B22 / det, -B12 / det, -B21 / det, B11 / det)
        self.c1 = (d11, d12, b1)                              # y0[1] = Cd Ad x + Cd Bd u0

    def frame(self, x0: float, v0: float, x1: float, v1: float) -> tuple[float, float, float]:
        """Torques of the frame and the nominal output at its second sample.

        Parameters
        ----------
        x0, v0 : float
            Desired state at this frame instant [rad], [rad/s].
        x1, v1 : float
            Desired state at the next frame instant [rad], [rad/s].

        Returns
        -------
        u0, u1 : float
            u_PTC at the two Tu samples [N m] (eq. 11).
        y1 : float
            Nominal output at the second sample [rad] (the first is ``x0``).
        """
        a11, a12, a21, a22 = self.A
        r1 = x1 - a11 * x0 - a12 * v0
        r2 = v1 - a21 * x0 - a22 * v0
        i11, i12, i21, i22 = self.Binv
        u0 = i11 * r1 + i12 * r2
        c11, c12, cb = self.c1
        return u0, i21 * r1 + i22 * r2, c11 * x0 + c12 * v0 + cb * u0
