"""Controller blocks (pure NumPy/Python, no MuJoCo): PID feedback and the controllers the
scheduler drives. See :class:`marc.control.base.Controller` for the interface."""

from marc.control.base import Controller
from marc.control.pid import Pid, PidController, pid_gains

__all__ = ["Controller", "Pid", "PidController", "pid_gains", "build_controller"]


def build_controller(cfg, nominal, timing, u_max: float) -> Controller:
    """Build the controller a scenario entry describes.

    Parameters
    ----------
    cfg : marc.scenario.ControllerConfig
        The controller's entry in ``controllers``.
    nominal : marc.scenario.Nominal
        Design model (J, D, U).
    timing : marc.scenario.Timing
        Sampling periods [s].
    u_max : float
        Total torque limit [N m] for anti-windup.

    Returns
    -------
    Controller
    """
    if cfg.kind == "pid":
        return PidController(cfg.name, Pid.from_poles(nominal.J, nominal.D, cfg.pole, timing.Ty,
                                                      cfg.derivative_tau, u_max))
    raise ValueError(f"unknown controller kind {cfg.kind!r}")  # the schema rejects it first
