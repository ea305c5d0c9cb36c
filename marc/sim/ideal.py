"""The ideal model of eq. 2, one rigid body, with the bench's friction and drives."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from marc.sim.description import PlantDescription, load_change_time
from marc.sim.encoder import Encoder

__all__ = ["IdealPlant"]


class IdealPlant:
    """The ideal model of eq. 2, one rigid body, integrated with the torque held over Tu.

    Classical RK4 with ``substeps`` steps per Tu (Tu / 4 by default); the global error
    against a converged reference is below 1e-9 rad (tested).

    The plant section's friction and actuator apply to the rigid body too: J, D, U and the
    friction of both sides add up, the two motors' torque gains average, cogging is both
    motors' (in phase), the delay and the current loop are the same. Friction is integrated
    as stick-slip, with no smoothing of the sign: at rest the body stays at rest while the
    other torques are within the total breakaway level (no creep); otherwise each RK4 step
    keeps the friction's direction of its start (the velocity's, or the net torque's when
    breaking away), and a step whose velocity crosses zero ends at rest, to be tested
    against the breakaway level at the next step. The stop instant is so resolved to one
    physics step (Tu / substeps). Without friction, cogging, gains or current loop this is
    exactly the plain RK4 of eq. 2.

    Parameters
    ----------
    desc : PlantDescription
        The resolved plant (:func:`marc.sim.description.describe_plant`); the coupling is
        not part of the rigid body and is ignored.
    Tu : float
        Control period [s].
    seed : int
        Seed of the encoder noise.
    """

    kind = "ideal"
    coupling_frequency = None
    """The rigid body has no coupling mode."""

    def __init__(self, desc: PlantDescription, Tu: float, seed: int = 0) -> None:
        self.desc = desc
        self.Tu = Tu
        self.substeps = desc.substeps
        s1, s2 = desc.sides
        self.params = self._initial_params = desc.totals
        self._laws = (s1.stribeck_law, s2.stribeck_law)
        self._gain = 0.5 * (s1.torque_gain + s2.torque_gain)
        cog = desc.actuator.cogging
        self._cog = (2.0 * cog.amplitude, float(cog.periods_per_rev))
        hz = desc.actuator.current_loop_hz
        self._tau_c = None if hz is None else 1.0 / (2.0 * math.pi * hz)
        self._delay = desc.actuator.delay_samples == 1
        self._rigid = (self.params.breakaway == 0.0 and self._gain == 1.0
                       and cog.amplitude == 0.0 and hz is None)
        self.encoder = Encoder.from_config(desc.encoder, Tu, seed)
        self.u_max = 2.0 * desc.torque_limit
        self._h = Tu / desc.substeps
        self._scratch = [0.0] * desc.substeps       # the substeps when no one asks for them
        self.reset()

    def reset(self, theta0: float = 0.0, omega0: float = 0.0) -> None:
        """At angle ``theta0`` [rad] and velocity ``omega0`` [rad/s]; restart the encoder
        noise; undo a load change."""
        self.params = self._initial_params
        self._change_at = load_change_time(self.desc.load_change, self.Tu)
        self.theta = theta0
        self.omega = omega0
        self.torque = 0.0
        self.time = 0.0
        self._k = 0
        self._pending = 0.0
        self.encoder.reset()

    def step(self, u: float, substeps: list[float] | None = None,
             torque: Sequence[float] | None = None) -> float:
        """Hold total torque command ``u`` [N m] for Tu; return the command applied.

        Parameters
        ----------
        u : float
            Within +-:attr:`u_max` (the scheduler saturates it).
        substeps : list of float, optional
            Filled with the angle after each RK4 step [rad] (length :attr:`substeps`).
        torque : sequence of 2 float, optional
            External torque on side 1 and side 2 [N m], held over the tick: both act on the
            rigid body.

        Returns
        -------
        float
            The command applied (after the computation delay).
        """
        if self._delay:
            u, self._pending = self._pending, u
        if self._change_at is not None and self.time >= self._change_at:
            change, p = self.desc.load_change, self.params
            self.params = dataclasses.replace(p, J=p.J * change.J_factor, U=p.U * change.U_factor)
            self._change_at = None
        out = self._scratch if substeps is None else substeps
        d = 0.0 if torque is None else torque[0] + torque[1]
        try:
            if self._rigid:                       # gain 1, no current loop: d adds to u
                self._step_rigid(u + d, out)
            else:
                self._step_general(u, out, d)
        except (ValueError, OverflowError):       # sin(inf): the state has blown up
            self.theta = self.omega = math.nan
        self._k += 1
        self.time = self._k * self.Tu
        return u

    def _step_rigid(self, u: float, out: list[float]) -> None:
        """Eq. 2 alone: classical RK4 over the substeps (the angles after each into ``out``)."""
        inv_J = 1.0 / self.params.J
        a, b = u * inv_J, self.params.D * inv_J       # theta'' = a - b theta' - c sin(theta)
        c = self.params.U * inv_J
        h, sin = self._h, math.sin
        th, om = self.theta, self.omega
        for i in range(self.substeps):
            k1v = a - b * om - c * sin(th)
            th2, om2 = th + 0.5 * h * om, om + 0.5 * h * k1v
            k2v = a - b * om2 - c * sin(th2)
            th3, om3 = th + 0.5 * h * om2, om + 0.5 * h * k2v
            k3v = a - b * om3 - c * sin(th3)
            th4, om4 = th + h * om3, om + h * k3v
            k4v = a - b * om4 - c * sin(th4)
            th += h / 6.0 * (om + 2.0 * om2 + 2.0 * om3 + om4)
            om += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            out[i] = th
        self.theta, self.omega = th, om

    def _step_general(self, u: float, out: list[float], d: float) -> None:
        """Eq. 2 with friction (stick-slip), motor gains, current loop and cogging (the
        angles after each substep into ``out``)."""
        p = self.params
        J, D, U = p.J, p.D, p.U
        (c1, s1, iv1), (c2, s2, iv2) = self._laws
        A, N = self._cog
        sticks = p.breakaway > 0.0
        h, sin, exp = self._h, math.sin, math.exp
        target = self._gain * u
        fade = (exp(-0.5 * h / self._tau_c), exp(-h / self._tau_c)) if self._tau_c else (0.0, 0.0)
        th, om, tau = self.theta, self.omega, self.torque
        for i in range(self.substeps):
            # motor torque at the start, middle and end of the step (exact first-order lag)
            if self._tau_c is None:
                t0 = tm = t1 = target
            else:
                t0 = tau
                tm = target + (tau - target) * fade[0]
                t1 = target + (tau - target) * fade[1]
            if om == 0.0 and sticks:
                drive = t0 + d - U * sin(th) - A * sin(N * th)
                if -p.breakaway <= drive <= p.breakaway:
                    out[i] = th                       # static friction holds the body
                    tau = t1
                    continue
                s = 1.0 if drive > 0.0 else -1.0      # breaks away in the net torque's sense
            else:
                s = 1.0 if om >= 0.0 else -1.0

            def acc(th_: float, om_: float, torque: float) -> float:
                v1, v2 = om_ * iv1, om_ * iv2
                friction = c1 + s1 * exp(-v1 * v1) + c2 + s2 * exp(-v2 * v2)
                return (torque + d - D * om_ - U * sin(th_) - A * sin(N * th_)
                        - s * friction) / J

            k1v = acc(th, om, t0)
            th2, om2 = th + 0.5 * h * om, om + 0.5 * h * k1v
            k2v = acc(th2, om2, tm)
            th3, om3 = th + 0.5 * h * om2, om + 0.5 * h * k2v
            k3v = acc(th3, om3, tm)
            th4, om4 = th + h * om3, om + h * k3v
            k4v = acc(th4, om4, t1)
            th += h / 6.0 * (om + 2.0 * om2 + 2.0 * om3 + om4)
            om += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            if sticks and om * s < 0.0:
                om = 0.0                              # the velocity crossed zero: at rest
            out[i] = th
            tau = t1
        self.theta, self.omega, self.torque = th, om, tau

    def measure(self) -> float:
        """Encoder reading [rad] at the current time."""
        return self.encoder.read(self.theta)

    def sample(self) -> tuple[float, float, float, float]:
        """Encoder reading, the true angle twice [rad] and a coupling torque of 0 [N m]."""
        theta = self.theta
        return self.encoder.read(theta), theta, theta, 0.0

    def angles(self) -> tuple[float, float, float]:
        """True angle [rad], twice (the ideal plant is one rigid body), and 0 coupling
        torque [N m]."""
        return self.theta, self.theta, 0.0

    def check_warnings(self) -> None:
        """The ideal plant raises no warnings; present for the common interface."""
