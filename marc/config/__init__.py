"""Config stage: the scenario schema (frozen dataclasses), reading YAML, overrides and the
checks across fields.

Imports :mod:`marc.typed` and :mod:`marc.registry`; no controller, no MuJoCo, no user code.
:mod:`~marc.config.schema` (the scenario), :mod:`~marc.config.plant` (the true plant and
the design model) and :mod:`~marc.config.controllers` (the controller entries) are the
schema; :mod:`~marc.config.loading` reads a file into it.
"""

from marc.config.controllers import (ControllerConfig, ExternalConfig, MarcConfig, PidConfig,
                                     PythonConfig, params_of)
from marc.config.disturbance import (CsvTorqueConfig, DisturbanceConfig, NoiseTorqueConfig,
                                     SineTorqueConfig, StepTorqueConfig)
from marc.config.loading import ScenarioError, from_dict, load, override, schema_text, validate
from marc.config.names import check_name
from marc.config.plant import (Actuator, Cogging, Coupling, Encoder, Initial, LoadChange,
                               Nominal, PlantConfig, Side)
from marc.config.reference import (ChirpConfig, CsvConfig, MultisineConfig, QuinticConfig,
                                   RampConfig, ReferenceConfig, SineConfig, StepConfig,
                                   TrajectoryConfig)
from marc.config.schema import AnalysisConfig, Expectation, Scenario, Timing, Variant
from marc.registry.controllers import EstimatorParams, MarcParams, PidParams

__all__ = ["ScenarioError", "Scenario", "load", "from_dict", "validate", "override", "schema_text",
           "check_name", "Timing", "TrajectoryConfig", "AnalysisConfig", "Expectation",
           "Variant", "PlantConfig", "Initial", "ReferenceConfig", "QuinticConfig", "StepConfig",
           "RampConfig", "SineConfig", "ChirpConfig", "MultisineConfig", "CsvConfig",
           "DisturbanceConfig", "StepTorqueConfig", "SineTorqueConfig", "NoiseTorqueConfig",
           "CsvTorqueConfig", "Side", "Coupling", "Encoder", "LoadChange", "Cogging",
           "Actuator", "Nominal", "ControllerConfig", "PidConfig", "MarcConfig", "PythonConfig",
           "ExternalConfig", "params_of", "PidParams", "MarcParams", "EstimatorParams"]
