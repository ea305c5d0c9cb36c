"""The ``controllers`` entries of a scenario: a name, a kind and the kind's keys.

A built-in kind's keys are its parameters record in :mod:`marc.registry.controllers` (one
source for the scenario schema and the controller's keyword arguments); ``kind: python``
names a class of the user's (``entry`` and ``params``), ``kind: external`` a program
(``command``). :func:`params_of` gives the keyword arguments a controller class is
constructed with.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from marc.registry.controllers import KINDS, MarcParams, PidParams
from marc.registry.entries import Program, UserEntry
from marc.typed import InputError, TaggedUnion, describe, mapping
from marc.typed import spec as _spec

__all__ = ["PidConfig", "MarcConfig", "PythonConfig", "ExternalConfig", "ControllerConfig",
           "ControllerEntry", "params_of"]


@dataclass(frozen=True, kw_only=True)
class _Entry:
    """What every controller entry has: its name and its kind (first in the schema)."""

    name: str = _spec("unique controller name, used in tables, logs and `expect`")
    kind: str = _spec("controller kind")


@dataclass(frozen=True, kw_only=True)
class PidConfig(PidParams, _Entry):
    """PID feedback by pole placement on the nominal model (paper section 4.1).

    Every controller kind has this PID as its feedback part.
    """

    kind: Literal["pid"] = _spec("controller kind", default="pid")


@dataclass(frozen=True, kw_only=True)
class MarcConfig(MarcParams, _Entry):
    """MARC: PTC + MNC (Algorithm I or II) + PID, optionally adaptive (Fig. 3, Table 1)."""

    kind: Literal["marc"] = _spec("controller kind", default="marc")


def _keyword_arguments(value: Any, path: str) -> dict[str, Any]:
    """A mapping (None: empty) whose keys are Python identifiers, copied."""
    return copy.deepcopy(mapping(value, path, lambda k: isinstance(k, str) and k.isidentifier(),
                                 "a Python identifier (the keys are keyword arguments)"))


@dataclass(frozen=True, kw_only=True)
class PythonConfig(_Entry):
    """A controller of your own (``kind: python``): ``Class(**params)``, then the public
    interface of :mod:`marc.control.interface` (``reset(context)``, ``update(obs)``)."""

    kind: Literal["python"] = _spec("controller kind", default="python")
    entry: str = _spec("module:Class (importable) or path.py:Class (relative to the scenario "
                       "file)")
    params: dict[str, Any] = _spec("keyword arguments of the class's constructor",
                                   factory=dict, convert=_keyword_arguments)
    timeout: float | None = _spec("longest reset(), tick (its estimate(), frame() and "
                                  "update()) or close(); one that takes longer stops the "
                                  "controller's run, naming the call (null: no limit)", "s",
                                  "positive", None, bounds=(1e-3, 3600.0))
    source: UserEntry | None = dataclasses.field(default=None, metadata={"internal": True})
    """The resolved entry (its file's source), filled in at load."""


def _command(value: Any, path: str) -> tuple[str, ...]:
    """A non-empty list of strings, the first non-empty, none with a NUL (argv)."""
    if (not isinstance(value, (list, tuple)) or not value
            or not all(isinstance(v, str) and "\0" not in v for v in value) or not value[0]):
        raise InputError(f"{path}: {describe(value)} is not a list of strings, the program "
                         f"and its arguments (e.g. [./build/pid_ctrl, --pole, '31.4'])")
    return tuple(value)


@dataclass(frozen=True, kw_only=True)
class ExternalConfig(_Entry):
    """A program of your own in the loop (``kind: external``, software in the loop): marc
    starts ``command`` and exchanges the binary messages of ``docs/reference/sil.md`` with it over
    its stdin and stdout every Ty (:mod:`marc.control.external`)."""

    kind: Literal["external"] = _spec("controller kind", default="external")
    command: tuple[str, ...] = _spec("the program and its arguments; a first item with a / is "
                                     "relative to the scenario file, a bare name is looked "
                                     "up in PATH; it runs in the scenario file's folder",
                                     convert=_command)
    timeout: float = _spec("longest wait for the program's hello, each of its answers and "
                           "its exit at the end", "s", "positive", 1.0, bounds=(1e-3, 3600.0))
    program: Program | None = dataclasses.field(default=None, metadata={"internal": True})
    """The resolved command (absolute executable, folder, digest), filled in at load."""


ControllerConfig = PidConfig | MarcConfig | PythonConfig | ExternalConfig

ControllerEntry = Annotated[ControllerConfig, TaggedUnion("kind", default="pid")]
"""A controller as read: its ``kind`` (pid when left out) says which of the four it is."""


def params_of(cfg: PidConfig | MarcConfig | PythonConfig) -> dict[str, Any]:
    """The keyword arguments the controller's class is constructed with.

    Parameters
    ----------
    cfg : PidConfig, MarcConfig or PythonConfig
        The controller's entry.

    Returns
    -------
    dict
        A built-in's parameters (its record's fields, nested records as records), or a
        ``kind: python`` entry's ``params`` (a copy).
    """
    if isinstance(cfg, PythonConfig):
        return copy.deepcopy(cfg.params)
    return {f.name: getattr(cfg, f.name) for f in dataclasses.fields(KINDS[cfg.kind].params)}
