"""Controller blocks (pure NumPy/Python, no MuJoCo) and the controllers the scheduler
drives, all behind the public interface of :mod:`marc.control.interface`."""

from pathlib import Path

from marc.control.interface import Context, Controller, EstimatorRecord, Model, Observation, Reference
from marc.control.pid import Pid, PidController, pid_gains
from marc.control.two_dof import MarcController, rls_config
from marc.control import external, user

__all__ = ["Context", "Controller", "EstimatorRecord", "Model", "Observation", "Reference",
           "Pid", "PidController", "MarcController", "pid_gains", "build_controller",
           "rls_config", "context_for"]


def build_controller(cfg, folder: Path | None = None):
    """Construct the controller a scenario entry describes (before :meth:`reset`).

    Parameters
    ----------
    cfg : marc.scenario.PidConfig, MarcConfig, PythonConfig or ExternalConfig
        The controller's entry in ``controllers``.
    folder : Path, optional
        The run folder: an external program's stderr goes to ``<folder>/<name>.stderr``
        (None: to a temporary file).

    Returns
    -------
    Controller

    Raises
    ------
    marc.control.external.ProgramError
        If an external command not resolved at load cannot be found.
    """
    if cfg.kind == "pid":
        return PidController(pole=cfg.pole, derivative_tau=cfg.derivative_tau)
    if cfg.kind == "marc":
        return MarcController(algorithm=cfg.algorithm, pole=cfg.pole,
                              derivative_tau=cfg.derivative_tau,
                              mnc_second_sample=cfg.mnc_second_sample,
                              estimator=cfg.estimator if cfg.adaptive else None,
                              friction=cfg.friction)
    if cfg.kind == "python":
        return user.construct(cfg.source, cfg.params)
    if cfg.kind == "external":
        program = cfg.program if cfg.program is not None else external.resolve(cfg.command, None)
        return external.ExternalController(
            program, cfg.timeout, None if folder is None else Path(folder) / f"{cfg.name}.stderr")
    raise ValueError(f"unknown controller kind {cfg.kind!r}")  # the schema rejects it first


def context_for(scenario, torque_limit: float) -> Context:
    """The :class:`Context` of a scenario's runs.

    Parameters
    ----------
    scenario : marc.scenario.Scenario
        Validated scenario.
    torque_limit : float
        Total torque limit of the plant [N m] (``plant.u_max``).

    Returns
    -------
    Context
    """
    t, n = scenario.timing, scenario.nominal
    return Context(Tu=t.Tu, Ty=t.Ty, Tr=t.Tr, T_rls=t.T_rls, nominal=Model(n.J, n.D, n.U),
                   torque_limit=torque_limit, seed=scenario.seed)
