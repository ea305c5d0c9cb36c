"""Control stage: the controller blocks (pure NumPy and Python, no MuJoCo, no schema types)
and the controllers the scheduler drives, all behind the public interface of
:mod:`marc.control.interface`.

Imports :mod:`marc.registry` (the parameter records the built-ins take) and
:mod:`marc.system`; never :mod:`marc.config`.
"""

from marc.control.interface import (Context, Controller, ControllerError, EstimatorRecord, Model,
                                    Observation, Reference, Trajectory)
from marc.control.pid import Pid, PidController, pid_gains
from marc.control.two_dof import MarcController, rls_config

__all__ = ["Context", "Controller", "ControllerError", "EstimatorRecord", "Model", "Observation",
           "Reference", "Trajectory", "Pid", "PidController", "MarcController", "pid_gains",
           "rls_config"]
