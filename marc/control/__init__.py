"""Controller blocks (pure NumPy/Python, no MuJoCo): PID feedback and the controllers the
scheduler drives. See :class:`marc.control.base.Controller` for the interface."""

from marc.control.base import Controller
from marc.control.marc import MarcController
from marc.control.pid import Pid, PidController, pid_gains
from marc.control.rls import ConditionalRls, RlsConfig, TriangularRegressor

__all__ = ["Controller", "Pid", "PidController", "MarcController", "pid_gains",
           "build_controller", "rls_config"]


KAPPA_MIN_DEFAULT = {3: 0.0, 4: 1e-5}
"""Default PE threshold by number of parameters: the paper's kappa > 0 (eq. 8) for J, D, U;
for the friction extension's 4x4 PE matrix (median kappa near 2e-4 along the paper's
trajectory, where the 3x3 one has 2e-3; measured) 1e-5, without which Fc drifts."""


def rls_config(est, friction: bool = False) -> RlsConfig:
    """RLS settings from a :class:`marc.scenario.EstimatorConfig`.

    Parameters
    ----------
    est : marc.scenario.EstimatorConfig
        The ``estimator`` block of a marc controller.
    friction : bool
        Add the fourth parameter Fc.

    Returns
    -------
    RlsConfig
    """
    names = ("J", "D", "U", "Fc") if friction else ("J", "D", "U")
    return RlsConfig(forgetting=est.forgetting,
                     lambdas=tuple(getattr(est, f"lambda_{n}") for n in names),
                     lam=est.lambda_scalar, p0=tuple(getattr(est, f"p0_{n}") for n in names),
                     inflation=est.inflation,
                     lower=tuple(getattr(est, f"{n}_min") for n in names),
                     upper=tuple(getattr(est, f"{n}_max") for n in names),
                     kappa_min=(est.kappa_min if est.kappa_min is not None
                                else KAPPA_MIN_DEFAULT[len(names)]),
                     window=est.pe_window, theta_min=est.theta_min,
                     omega_min=est.omega_min, alpha_min=est.alpha_min)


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
            est = cfg.estimator
            initial = (*model, 0.0) if cfg.friction else model            # Fc starts at 0
            rls = ConditionalRls(rls_config(est, cfg.friction), initial)
            regressor = TriangularRegressor(round(est.span / timing.Ty), timing.Ty,
                                            est.friction_velocity if cfg.friction else 0.0,
                                            max(1, round(2e-3 / timing.Ty)))
        max_step = (None if not cfg.adaptive or cfg.estimator.max_rate is None
                    else cfg.estimator.max_rate * timing.T_rls)
        return MarcController(cfg.name, cfg.algorithm, pid, model, timing.Tu,
                              cfg.mnc_second_sample, rls, regressor, max_step)
    raise ValueError(f"unknown controller kind {cfg.kind!r}")  # the schema rejects it first
