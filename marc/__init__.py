"""marc: a MuJoCo virtual test bench for multirate adaptive robust control (MARC) of the
tilting table of a five-axis machine tool.

Data flow: scenario (:mod:`marc.scenario`) -> plant (:mod:`marc.plant`) and controller
(:mod:`marc.control`) -> multirate loop (:mod:`marc.scheduler`) -> log (:mod:`marc.log`)
-> metrics (:mod:`marc.metrics`) -> summary (:mod:`marc.summary`). :func:`marc.runner.run`
ties them together; the ``marc`` command (:mod:`marc.cli`) and the Python API
(:mod:`marc.api`: :func:`load_scenario`, :func:`run`) call it.

A controller of your own implements the interface of :mod:`marc.control.interface`, whose
types are also here: :class:`Context`, :class:`Observation`, :class:`Reference`,
:class:`Model`, :class:`EstimatorRecord`.
"""

__version__ = "0.4.0"

from marc.control.interface import (Context, Controller, EstimatorRecord, Model,  # noqa: E402
                                    Observation, Reference)

__all__ = ["load_scenario", "run", "RunResult", "ControllerResult", "Context", "Controller",
           "EstimatorRecord", "Model", "Observation", "Reference", "__version__"]

_API = ("load_scenario", "run", "RunResult", "ControllerResult")


def __getattr__(name: str):
    """The API's names, imported on first use (``import marc`` stays free of MuJoCo)."""
    if name in _API:
        from marc import api
        return getattr(api, name)
    raise AttributeError(f"module 'marc' has no attribute {name!r}")
