"""Feedforward of the MARC controller (Fig. 3): PTC plus the multirate nonlinearity
compensator (MNC), Algorithm I and Algorithm II of Table 1.

Symbols
-------
J, D, U          : the model the feedforward uses (nominal, or the RLS estimate, eq. 12)
theta_d[k]       : desired angle at tick k; a frame spans ticks k, k+1 (Tr = 2 Tu) and its
                   end state is theta_d[k+2]
u_PTC, u_MNC     : the frame's two feedforward torques [N m], at ticks k and k+1
y0               : nominal output at the frame's two ticks, the PID's reference (Fig. 3)

Algorithm I (eq. 13): PTC on the linear part (eq. 3) plus
    u_MNC = [U sin theta_d[k], U sin theta_d[k+2]]
(``second_sample = 1`` uses theta_d[k+1] for the second entry instead, for comparison).

Algorithm II (eqs. 14-17): at each frame theta_offset = theta_d[k]; the model linearized
there, x' = [[0, 1], [-U cos(theta_offset)/J, -D/J]] x + [0, 1/J] u (eq. 16), is discretized
anew each frame; PTC on the delta states of eq. 17,
    x_d[i] = [0, theta_d'[k]],  x_d[i+1] = [theta_d[k+2] - theta_offset, theta_d'[k+2]],
plus u_MNC = [U sin(theta_offset), U sin(theta_offset) cos(delta theta[k+2])] (eq. 16).

Each part reads only its model and the reference; it may not touch the feedback, the
estimator or the plant. A new model (an RLS update) costs Algorithm I a new ZOH and
Algorithm II the constants of :class:`LinearizedZoh`.
"""

from __future__ import annotations

import math

from marc.control.ptc import LiftedPtc, LinearizedZoh, linear_part

__all__ = ["mnc_eq13", "mnc_eq16", "coulomb_feedforward", "AlgorithmI", "AlgorithmII"]


def mnc_eq13(U: float, theta_a: float, theta_b: float) -> tuple[float, float]:
    """Algorithm I's MNC torques of one frame (eq. 13).

    Parameters
    ----------
    U : float
        Unbalance torque amplitude [N m].
    theta_a : float
        Desired angle at the frame instant, theta_d[k] [rad].
    theta_b : float
        Desired angle of the second entry, theta_d[k+2] as printed [rad].

    Returns
    -------
    tuple of 2 floats
        u_MNC at ticks k and k+1 [N m].
    """
    return U * math.sin(theta_a), U * math.sin(theta_b)


def mnc_eq16(U: float, theta_offset: float, delta: float) -> tuple[float, float]:
    """Algorithm II's MNC torques of one frame (eq. 16).

    Parameters
    ----------
    U : float
        Unbalance torque amplitude [N m].
    theta_offset : float
        The frame's linearization point theta_d[k] [rad].
    delta : float
        theta_d[k+2] - theta_offset [rad] (eq. 17).

    Returns
    -------
    tuple of 2 floats
        U sin(theta_offset) and U sin(theta_offset) cos(delta) [N m].
    """
    u = U * math.sin(theta_offset)
    return u, u * math.cos(delta)


def coulomb_feedforward(Fc: float, omega: float, v_s: float) -> float:
    """Coulomb torque ahead of the motion, Fc tanh(omega / v_s) (beyond the paper) [N m].

    Parameters
    ----------
    Fc : float
        Coulomb torque [N m].
    omega : float
        Desired velocity [rad/s].
    v_s : float
        Velocity over which the sign is smoothed [rad/s].

    Returns
    -------
    float
    """
    return Fc * math.tanh(omega / v_s)


class AlgorithmI:
    """PTC on eq. 3's linear part plus the MNC of eq. 13, one frame at a time.

    Parameters
    ----------
    Tu : float
        Control period [s] (the frame is Tr = 2 Tu).
    second_sample : {1, 2}
        Tick offset of theta_d in the second MNC entry (eq. 13 as printed: 2).

    Attributes
    ----------
    u : list of 2 floats
        Feedforward u_PTC + u_MNC of the frame's two ticks [N m], after :meth:`frame`.
    y0 : list of 2 floats
        Nominal output at the frame's two ticks [rad].
    """

    def __init__(self, Tu: float, second_sample: int = 2) -> None:
        self.Tu = Tu
        self.second_sample = second_sample
        self.ptc = LiftedPtc()
        self.U = 0.0
        self.u = [0.0, 0.0]
        self.y0 = [0.0, 0.0]

    def set_model(self, J: float, D: float, U: float) -> None:
        """Discretize the linear part of a new model (eq. 9).

        Parameters
        ----------
        J, D, U : float
            Model [kg m^2], [N m s/rad], [N m].
        """
        self.U = U
        self.ptc.set_model(*linear_part(J, D, self.Tu))

    def frame(self, theta_d0: float, omega_d0: float, theta_d1: float, omega_d1: float,
              theta_mid: float) -> None:
        """Feedforward and nominal output of the frame starting now (eqs. 11, 13).

        Parameters
        ----------
        theta_d0, omega_d0 : float
            Desired state at this frame instant [rad], [rad/s].
        theta_d1, omega_d1 : float
            Desired state at the next frame instant [rad], [rad/s].
        theta_mid : float
            Desired angle at tick k+1 [rad] (used with ``second_sample = 1``).
        """
        u0, u1, y1 = self.ptc.frame(theta_d0, omega_d0, theta_d1, omega_d1)
        m0, m1 = mnc_eq13(self.U, theta_d0, theta_d1 if self.second_sample == 2 else theta_mid)
        self.u[0], self.u[1] = u0 + m0, u1 + m1
        self.y0[0], self.y0[1] = theta_d0, y1


class AlgorithmII:
    """PTC on the model linearized at each frame plus the MNC of eq. 16 (eqs. 14-17).

    Parameters
    ----------
    Tu : float
        Control period [s] (the frame is Tr = 2 Tu).

    Attributes
    ----------
    u : list of 2 floats
        Feedforward u_PTC + u_MNC of the frame's two ticks [N m], after :meth:`frame`.
    y0 : list of 2 floats
        Nominal output at the frame's two ticks [rad].
    """

    def __init__(self, Tu: float) -> None:
        self.Tu = Tu
        self.ptc = LiftedPtc()
        self.J = self.U = 0.0
        self._linearized: LinearizedZoh | None = None
        self.u = [0.0, 0.0]
        self.y0 = [0.0, 0.0]

    def set_model(self, J: float, D: float, U: float) -> None:
        """Precompute the closed-form ZOH of the linearized model (eq. 16).

        Parameters
        ----------
        J, D, U : float
            Model [kg m^2], [N m s/rad], [N m].
        """
        self.J, self.U = J, U
        self._linearized = LinearizedZoh(J, D, U, self.Tu)

    def frame(self, theta_d0: float, omega_d0: float, theta_d1: float, omega_d1: float,
              theta_mid: float) -> None:
        """Feedforward and nominal output of the frame starting now (eqs. 14-17).

        Parameters
        ----------
        theta_d0, omega_d0 : float
            Desired state at this frame instant, the linearization point [rad], [rad/s].
        theta_d1, omega_d1 : float
            Desired state at the next frame instant [rad], [rad/s].
        theta_mid : float
            Desired angle at tick k+1 [rad] (not used by Algorithm II).
        """
        U = self.U
        d11, d12, d21, d22, b1, b2 = self._linearized.at(U * math.cos(theta_d0) / self.J)
        self.ptc.set_model((d11, d12, d21, d22), (b1, b2))                           # eq. 16
        delta = theta_d1 - theta_d0                                                   # eq. 17
        u0, u1, y1 = self.ptc.frame(0.0, omega_d0, delta, omega_d1)
        m0, m1 = mnc_eq16(U, theta_d0, delta)
        self.u[0], self.u[1] = u0 + m0, u1 + m1
        self.y0[0], self.y0[1] = theta_d0, theta_d0 + y1
