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
    """ZOH of the model linearized at theta_offset (eq. 16), as polynomials in w.

    x' = [[0, 1], [-w, -a]] x + [0, b] u, with a = D/J, b = 1/J and
    w = U cos(theta_offset) / J, changes every frame; J, D, U only when the RLS updates.
    The Taylor series of (Ad, Bd) is summed here with polynomials in w as coefficients,
    truncated after w^4: the dropped terms are of relative size (|w| T^2)^5 / 5!, below
    1e-25 for Table 2 (|w| T^2 <= 8e-6). Built once per model (about 200 float operations),
    a frame then costs six Horner evaluations instead of a matrix exponential. Where
    (|w| T^2) or (a T) is not small the frame falls back to :func:`zoh`.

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


    def __init__(self, J: float, D: float, U: float, T: float) -> None:
        self.a, self.b, self.T = D / J, 1.0 / J, T
        small = abs(U) / J * T * T < 1e-3 and self.a * T < 0.1
        self.at = self._poly if small else self._direct
        if not small:
            return
        # Terms in T until nu^n / n! < 1e-17, nu = max(a T, sqrt|w| T) (at most 12 for 0.1).
        nu, terms, mag = max(self.a * T, math.sqrt(abs(U) / J) * T, 1e-12), 1, 1.0
        while mag > 1e-17:
            mag *= nu / terms
            terms += 1
        a, zero = self.a, [0.0] * 5
        p11, p12, p21, p22 = [1.0, 0, 0, 0, 0], list(zero), list(zero), [1.0, 0, 0, 0, 0]
        f11, f12, f21, f22 = list(p11), list(zero), list(zero), list(p22)
        g12, g22 = list(zero), [T, 0, 0, 0, 0]               # sum A^n e2 T^(n+1) / (n+1)!
        for n in range(1, terms):
            s, r = T / n, T / (n + 1)
            # (A0 - w E) p: -w p12 shifts a degree up (dropping w^5), p11 - a p12, ...
            p11, p12, p21, p22 = ([0.0] + [-s * c for c in p12[:4]],
                                  [s * (x - a * y) for x, y in zip(p11, p12)],
                                  [0.0] + [-s * c for c in p22[:4]],
                                  [s * (x - a * y) for x, y in zip(p21, p22)])
            f11 = [x + y for x, y in zip(f11, p11)]
            f12 = [x + y for x, y in zip(f12, p12)]
            f21 = [x + y for x, y in zip(f21, p21)]
            f22 = [x + y for x, y in zip(f22, p22)]
            g12 = [x + r * y for x, y in zip(g12, p12)]
            g22 = [x + r * y for x, y in zip(g22, p22)]
        b = self.b
        self._coef = (f11, f12, f21, f22, [b * c for c in g12], [b * c for c in g22])

    def _direct(self, w: float) -> tuple[float, ...]:
        Ad, Bd = zoh(0.0, 1.0, -w, -self.a, 0.0, self.b, self.T)
        return (*Ad, *Bd)

    def _poly(self, w: float) -> tuple[float, ...]:
        (a0, a1, a2, a3, a4), (b0, b1, b2, b3, b4), (c0, c1, c2, c3, c4), \
            (d0, d1, d2, d3, d4), (e0, e1, e2, e3, e4), (f0, f1, f2, f3, f4) = self._coef
        return (a0 + w * (a1 + w * (a2 + w * (a3 + w * a4))),
                b0 + w * (b1 + w * (b2 + w * (b3 + w * b4))),
                c0 + w * (c1 + w * (c2 + w * (c3 + w * c4))),
                d0 + w * (d1 + w * (d2 + w * (d3 + w * d4))),
                e0 + w * (e1 + w * (e2 + w * (e3 + w * e4))),
                f0 + w * (f1 + w * (f2 + w * (f3 + w * f4))))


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
