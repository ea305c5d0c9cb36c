"""Building a run: the one path from a loaded scenario to a plant description and
constructed controllers, checked before anything runs.

Every controller, built-in or a user's, is constructed ``Class(**params)`` here, once per
run (:func:`construct`): a built-in's class is named by the registry
(:data:`marc.registry.controllers.KINDS`), a ``kind: python`` entry's class is its file's
(executed here, the first of the user's code to run), a ``kind: external`` controller is
the program's :class:`~marc.control.external.ExternalController`. The plant is built here
too, once. Building also checks what loading cannot: the plant's physics
(:func:`marc.sim.description.describe_plant`, and the bench's model of it), each
controller's timing needs, and the metric names of ``expect``. Each failure is one line
naming the field, raised as :class:`~marc.config.ScenarioError` or
:class:`~marc.sim.plant.PlantError` (bad input: exit 2).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from marc.analysis.expect import check_metric_names
from marc.config import (ControllerConfig, ExternalConfig, PythonConfig, Scenario, ScenarioError,
                         params_of)
from marc.control import user
from marc.control.external import ExternalController
from marc.control.interface import Context, Controller, Model
from marc.registry.controllers import KINDS, check_timing, load_class
from marc.sim.description import PlantDescription, describe_plant
from marc.sim.plant import Plant, make_plant
from marc.sim.trajectory import Reference, make_reference
from marc.system.supervise import activity, guard

__all__ = ["BuiltController", "BuiltRun", "build_run", "controller_class", "construct",
           "context_for", "with_plant"]


@dataclass(frozen=True)
class BuiltController:
    """A controller ready to run.

    Attributes
    ----------
    config : ControllerConfig
        Its entry in the scenario.
    controller : Controller
        The object, constructed (not yet reset).
    """

    config: ControllerConfig
    controller: Controller


@dataclass(frozen=True)
class BuiltRun:
    """One run of a scenario (or of one variant), built and checked.

    Attributes
    ----------
    scenario : Scenario
        The scenario (a variant's own), with ``plant.kind`` the plant it runs on.
    description : PlantDescription
        Its plant, resolved.
    plant : Plant
        The plant itself, built from the description.
    reference : Reference
        The reference of the ``trajectory`` section.
    controllers : tuple of BuiltController
        Its controllers, in the scenario's order.
    """

    scenario: Scenario
    description: PlantDescription
    plant: Plant
    reference: Reference
    controllers: tuple[BuiltController, ...]

    @property
    def initial(self) -> tuple[float, float]:
        """The plant's angle [rad] and velocity [rad/s] at t = 0 (``plant.initial``: the
        reference's theta_d(0) when the angle is null)."""
        d = self.description
        angle = d.initial_angle
        if angle is None:
            angle = float(self.reference.sample(np.zeros(1))[0][0])
        return angle, d.initial_velocity


def with_plant(scenario: Scenario, kind: str | None) -> Scenario:
    """The scenario with ``plant.kind`` replaced (``--plant``); unchanged for None.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    kind : {"bench", "ideal"} or None
        The plant to run on.

    Returns
    -------
    Scenario
    """
    if kind is None or kind == scenario.plant.kind:
        return scenario
    return dataclasses.replace(scenario, plant=dataclasses.replace(scenario.plant, kind=kind))


def controller_class(cfg: ControllerConfig, where: str) -> type:
    """The class of a controller entry (a ``kind: python`` file is executed here).

    Parameters
    ----------
    cfg : ControllerConfig
        The entry.
    where : str
        Its dotted path (``controllers[1]``), for the message.

    Returns
    -------
    type

    Raises
    ------
    ScenarioError
        ``controllers[1].entry: ...`` if a user's entry cannot be run or has no such class.
    """
    if isinstance(cfg, ExternalConfig):
        return ExternalController
    if isinstance(cfg, PythonConfig):
        try:
            return user.load_class(cfg.source)
        except user.EntryError as exc:
            raise ScenarioError(f"{where}.entry: {exc}") from None
    return load_class(KINDS[cfg.kind].entry)


def construct(cfg: ControllerConfig, cls: type, where: str) -> Controller:
    """``cls(**params)`` of a controller entry.

    Parameters
    ----------
    cfg : ControllerConfig
        The entry.
    cls : type
        Its class (:func:`controller_class`).
    where : str
        Its dotted path, for the message.

    Returns
    -------
    Controller

    Raises
    ------
    ScenarioError
        ``controllers[1].params: ...`` if the constructor raises (parameters it does not
        take among the causes); ``controllers[1]: its constructor ...`` if it raises
        without any.
    """
    if isinstance(cfg, ExternalConfig):
        return ExternalController(cfg.program, cfg.timeout, f"{cfg.name}.stderr")
    params: dict[str, Any] = params_of(cfg)
    name = cfg.source.cls if isinstance(cfg, PythonConfig) else cls.__name__
    try:
        return cls(**params)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:                    # noqa: BLE001 - the user's code failed
        text = " ".join(str(exc).split())
        text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
        if not params:                              # its params are not the cause
            raise ScenarioError(f"{where}: its constructor {name}() raised {text} (it was "
                                f"given no params)") from None
        raise ScenarioError(f"{where}.params: {name}(**params) raised {text}") from None


def build_run(scenario: Scenario, plant_kind: str | None = None,
              plant_for: Callable[[str, PlantDescription, float, int], Plant] = make_plant
              ) -> BuiltRun:
    """Build the plant and construct every controller of one run, checking both.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario without variants (or one variant's).
    plant_kind : {"bench", "ideal"}, optional
        Replaces ``plant.kind``.
    plant_for : callable, optional
        ``plant_for(kind, description, Tu, seed)`` -> the plant (a sweep worker's reuses its
        compiled bench); :func:`marc.sim.plant.make_plant` by default.

    Returns
    -------
    BuiltRun

    Raises
    ------
    ScenarioError
        If a controller cannot be constructed, or its timing needs or an expectation's
        metric cannot be met.
    marc.sim.plant.PlantError
        If the plant's physics cannot be realized.
    """
    scenario = with_plant(scenario, plant_kind)
    description = describe_plant(scenario.plant, scenario.timing.Tu)
    try:
        reference = make_reference(scenario.trajectory)
    except ValueError as exc:
        raise ScenarioError(f"trajectory: {exc}") from None
    plant = plant_for(scenario.plant.kind, description, scenario.timing.Tu, scenario.seed)
    rates = scenario.rates
    built, classes = [], {}
    for i, cfg in enumerate(scenario.controllers):
        where = f"controllers[{i}]"
        activity(f"loading {where} ({cfg.name}) of {scenario.name}")
        cls = controller_class(cfg, where)
        check_timing(cls, rates, cfg.kind, where)
        classes[cfg.name] = cls
        activity(f"constructing {where} ({cfg.name}) of {scenario.name}")
        built.append(BuiltController(cfg, construct(cfg, cls, where)))
        guard()                                     # a copy the constructor forked ends here
    activity("")
    check_metric_names(scenario, lambda cfg: callable(getattr(classes[cfg.name], "estimate",
                                                              None)))
    return BuiltRun(scenario, description, plant, reference, tuple(built))


def context_for(scenario: Scenario, torque_limit: float, folder: str | None = None) -> Context:
    """The :class:`Context` of a scenario's runs.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    torque_limit : float
        Total torque limit of the plant [N m] (``plant.u_max``).
    folder : str, optional
        The run's folder (None: a run without one).

    Returns
    -------
    Context
    """
    t, n = scenario.timing, scenario.nominal
    return Context(Tu=t.Tu, Ty=t.Ty, Tr=t.Tr, T_rls=t.T_rls, nominal=Model(n.J, n.D, n.U),
                   torque_limit=torque_limit, seed=scenario.seed, folder=folder)
