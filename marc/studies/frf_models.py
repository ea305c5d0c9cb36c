"""The linear models a measured frequency response is compared with (studies stage).

At an operating angle theta0 (the unbalance linearized as U cos(theta0), eq. 15; the
cogging of each motor, -A sin(N theta), as the stiffness A N cos(N theta0)):

- ``true``: the plant as built, without friction: on the bench the two-inertia model of
  :func:`marc.analysis.linear.two_inertia_plant` (each side's J, D, U, the coupling, the
  motors' torque gains), on the ideal plant the rigid body of eq. 2 with the mean torque
  gain; either with the first-order current loop when the plant has one;
- ``rigid``: the sides summed into one rigid body (the ideal plant's model, the coupling's
  mode removed), with the same gains, cogging and current loop;
- ``nominal``: the design model of the PID, 1 / (J_nom s^2 + D_nom s + U_nom cos(theta0)).

Each is sampled with a zero-order hold at Tu (:func:`marc.analysis.linear.loop`), and the
PID of a built-in controller (:func:`marc.analysis.linear.discrete_pid`) closes the loop on
``nominal`` and on ``true`` with the plant's computation delay, giving S and T. Only
Tu = Ty is modelled (the loop of :mod:`marc.analysis.linear`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from marc.analysis.linear import Loop, discrete_pid, loop, rigid_plant, two_inertia_plant
from marc.config import ControllerConfig, params_of
from marc.control.interface import Model
from marc.sim.description import PlantDescription

__all__ = ["PlantModels", "plant_models", "pid_of", "pid_loops", "response", "cogging_stiffness"]


def cogging_stiffness(desc: PlantDescription, theta0: float) -> float:
    """Linearized cogging of one motor at theta0, A N cos(N theta0) [N m/rad].

    Parameters
    ----------
    desc : PlantDescription
        The plant.
    theta0 : float
        Operating angle [rad].

    Returns
    -------
    float
    """
    cog = desc.actuator.cogging
    return cog.amplitude * cog.periods_per_rev * math.cos(cog.periods_per_rev * theta0)


@dataclass(frozen=True)
class PlantModels:
    """The continuous-time plant models at one operating angle, command to angle.

    Attributes
    ----------
    true, rigid, nominal : control.LTI
        See the module docstring [rad/(N m)].
    theta0 : float
        Operating angle [rad].
    """

    true: control.LTI
    rigid: control.LTI
    nominal: control.LTI
    theta0: float


def plant_models(desc: PlantDescription, kind: str, nominal: Model,
                 theta0: float) -> PlantModels:
    """The plant models of a plant description at theta0.

    Parameters
    ----------
    desc : PlantDescription
        The plant.
    kind : {"bench", "ideal"}
        Which plant the description is built as.
    nominal : Model
        The design model (the scenario's ``nominal``).
    theta0 : float
        Operating angle [rad].

    Returns
    -------
    PlantModels
    """
    s1, s2 = desc.sides
    k_cog = cogging_stiffness(desc, theta0)
    hz = desc.actuator.current_loop_hz
    drive = control.tf([1.0], [1.0]) if hz is None else control.tf(
        [2.0 * math.pi * hz], [1.0, 2.0 * math.pi * hz])         # first-order current loop
    gain = 0.5 * (s1.torque_gain + s2.torque_gain)
    rigid = drive * gain * rigid_plant(s1.J + s2.J, s1.D + s2.D, s1.U + s2.U, theta0,
                                       2.0 * k_cog)
    if kind == "bench":
        c = desc.coupling
        true = drive * control.tf(two_inertia_plant(
            s1.J, s2.J, s1.D, s2.D, s1.U, s2.U, c.stiffness, c.damping, s1.torque_gain,
            s2.torque_gain, theta0, k_cog))
    else:
        true = rigid
    return PlantModels(true=true, rigid=rigid,
                       nominal=rigid_plant(nominal.J, nominal.D, nominal.U, theta0),
                       theta0=theta0)


def pid_of(cfg: ControllerConfig) -> tuple[float, float] | None:
    """The PID's pole [rad/s] and derivative filter [s] of a built-in controller.

    Parameters
    ----------
    cfg : ControllerConfig
        A controller entry.

    Returns
    -------
    tuple of 2 float, or None
        None for a user's or an external controller (no model).
    """
    if cfg.kind not in ("pid", "marc"):
        return None
    params = params_of(cfg)
    return float(params["pole"]), float(params["derivative_tau"])


def pid_loops(models: PlantModels, nominal: Model, pid: tuple[float, float], Tu: float,
              delay_samples: int) -> dict[str, Loop]:
    """The sampled PID loop on the nominal and on the true plant.

    Parameters
    ----------
    models : PlantModels
        The plant models.
    nominal : Model
        The design model the PID is placed on.
    pid : tuple of 2 float
        Pole [rad/s] and derivative filter time constant [s].
    Tu : float
        Control period, = Ty [s].
    delay_samples : int
        Computation delay of the plant [samples], in both loops.

    Returns
    -------
    dict
        ``{"nominal": Loop, "true": Loop}``.
    """
    C = discrete_pid(nominal.J, nominal.D, pid[0], Tu, pid[1])
    return {name: loop(getattr(models, name), C, Tu, delay_samples, theta0=models.theta0)
            for name in ("nominal", "true")}


def response(sys: control.LTI, f_hz: np.ndarray) -> np.ndarray:
    """Frequency response of a discrete or continuous system at ``f_hz`` [Hz].

    Parameters
    ----------
    sys : control.LTI
        SISO system.
    f_hz : ndarray
        Frequencies [Hz].

    Returns
    -------
    ndarray of complex
    """
    w = 2.0 * math.pi * np.asarray(f_hz, dtype=float)
    x = np.exp(1j * w * sys.dt) if sys.isdtime(strict=True) else 1j * w
    return np.asarray(sys(x), dtype=complex).ravel()
