"""marc: a MuJoCo virtual test bench for multirate adaptive robust control (MARC) of the
tilting table of a five-axis machine tool.

Data flow, one package a stage (each imports only the stages below it; see
docs/architecture.md): :mod:`marc.config` (the scenario) -> :mod:`marc.sim` (plants,
reference, the multirate loop) driving :mod:`marc.control` (the controllers) ->
:mod:`marc.results` (summary, log) and :mod:`marc.analysis` (metrics, expectations) ->
:mod:`marc.runs` (a run into its folder) -> :mod:`marc.sweep`, :mod:`marc.studies`,
:mod:`marc.plots`, :mod:`marc.view` -> :mod:`marc.cli` (the ``marc`` command). The Python
API (:mod:`marc.api`: :func:`load_scenario`, :func:`run`) is here.

A controller of your own implements the interface of :mod:`marc.control.interface`, whose
types are also here: :class:`Context`, :class:`Observation`, :class:`Reference`,
:class:`Model`, :class:`EstimatorRecord`. Reading a run raises :class:`RunInputError` (not
a run, an unknown controller) or :class:`RunFileError` (an unusable summary.json or log).
"""

from marc._version import __version__

__all__ = ["load_scenario", "run", "read_run", "RunResult", "ControllerResult", "Context",
           "Controller", "EstimatorRecord", "Model", "Observation", "Reference",
           "RunInputError", "RunFileError", "__version__"]

_API = ("load_scenario", "run", "read_run", "RunResult", "ControllerResult")
_INTERFACE = ("Context", "Controller", "EstimatorRecord", "Model", "Observation", "Reference")
_ERRORS = {"RunInputError": "marc.results.stored", "RunFileError": "marc.results.mcap_file"}


def __getattr__(name: str):
    """The API's, the controller interface's and the reading errors' names, imported on
    first use (``import marc`` and ``marc --version`` stay free of NumPy and MuJoCo)."""
    if name in _API:
        from marc import api
        return getattr(api, name)
    if name in _INTERFACE:
        from marc.control import interface
        return getattr(interface, name)
    if name in _ERRORS:
        import importlib
        return getattr(importlib.import_module(_ERRORS[name]), name)
    raise AttributeError(f"module 'marc' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's names with the lazy ones (``dir(marc)``, tab completion)."""
    return sorted(set(globals()) | set(__all__))
