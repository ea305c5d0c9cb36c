"""Controller blocks (pure NumPy/Python, no MuJoCo): PID feedback and the controllers the
scheduler drives. See :class:`marc.control.base.Controller` for the interface."""

from marc.control.base import Controller
from marc.control.marc import MarcController
from marc.control.pid import Pid, PidController, pid_gains
from marc.control.rls import ConditionalRls, RlsConfig, TriangularRegressor

__all__ = ["Controller", "Pid", "PidController", "MarcController", "pid_gains",
           "build_controller", "rls_config"]


def rls_config(est) -> RlsConfig:
    """RLS settings from a :class:`marc.scenario.EstimatorConfig`.

    Parameters
    ----------
    est : marc.scenario.EstimatorConfig
        The ``estimator`` block of a marc controller.

    Returns
    -------
    RlsConfig
    """
    return RlsConfig(forgetting=est.forgetting, lambdas=(est.lambda_J, est.lambda_D, est.lambda_U),
                     lam=est.lambda_scalar, p0=(est.p0_J, est.p0_D, est.p0_U),
                     inflation=est.inflation,
                     lower=(est.J_min, est.D_min, est.U_min),
                     upper=(est.J_max, est.D_max, est.U_max), kappa_min=est.kappa_min,
                     window=est.pe_window, theta_min=est.theta_min, omega_min=est.omega_min,
                     alpha_min=est.alpha_min)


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
    pid = Pid.from_poles(nominal.J, nominal.D, cfg.pole, timing.Ty, cfg.derivative_tau, u_max)
    if cfg.kind == "pid":
        return PidController(cfg.name, pid)
    if cfg.kind == "marc":
        model = (nominal.J, nominal.D, nominal.U)
        rls = regressor = None
        if cfg.adaptive:
            rls = ConditionalRls(rls_config(cfg.estimator), model)
            regressor = TriangularRegressor(round(cfg.estimator.span / timing.Ty), timing.Ty)
        return MarcController(cfg.name, cfg.algorithm, pid, model, timing.Tu,
                              cfg.mnc_second_sample, rls, regressor)
    raise ValueError(f"unknown controller kind {cfg.kind!r}")  # the schema rejects it first
