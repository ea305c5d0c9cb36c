"""Loading a scenario: a YAML file (or plain data) read, overridden and validated.

:func:`load` reads a YAML file, applies ``--set`` overrides and builds a
:class:`~marc.config.schema.Scenario`, rejecting unknown keys, wrong types, non-finite
numbers, non-positive physical quantities and periods that are not integer multiples of each
other. Every error is a :class:`ScenarioError` whose one-line message names the dotted path
of the field, the value and what was expected, e.g.::

    timing.Tr: 0.0007 s is not an integer multiple of timing.Ty = 0.0004 s

Numbers may be written as the paper writes them (``20e-4``). Loading runs none of the user's
code: a ``kind: python`` entry's source is read, a ``kind: external`` command found.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from pathlib import Path
from typing import Any

from marc.config.checks import check_expectations_form, check_scenario
from marc.config.controllers import ExternalConfig, PythonConfig
from marc.config.disturbance import CsvTorqueConfig
from marc.config.reference import CsvConfig, read_table
from marc.config.names import check_folder_names, check_name
from marc.config.schema import Scenario, Variant
from marc.registry.entries import EntryError, ProgramError, resolve_command, resolve_entry
from marc.typed import (InputError, apply_override, build, describe, parse_override,
                        read_yaml_mapping, tagged_fields)
from marc.typed import schema_text as typed_schema_text

__all__ = ["ScenarioError", "from_dict", "load", "validate", "override", "schema_text"]

ScenarioError = InputError
"""A scenario (or sweep file) that does not match the schema; the message is one line. The
same class as :class:`marc.typed.InputError`, which the generic loader raises, so that
``except ScenarioError`` catches a file that cannot be read as well as a wrong field."""


def validate(sc: Scenario) -> None:
    """Check a scenario built or changed in code as :func:`load` checks a file.

    Parameters
    ----------
    sc : Scenario
        The scenario (e.g. after :func:`dataclasses.replace`).

    Raises
    ------
    ScenarioError
        Naming the field, the value and what was expected.
    """
    check_scenario(sc)
    check_expectations_form(sc)


def from_dict(data: Any, base: str | Path | None = None) -> Scenario:
    """Build and validate a scenario from plain data (as read from YAML).

    Parameters
    ----------
    data : dict
        The scenario mapping.
    base : str or Path, optional
        Folder that a ``kind: python`` controller's relative ``entry`` path is relative to
        (the scenario file's); the current folder when None.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        Naming the field, the value and what was expected.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: {describe(data)} is not a mapping")
    data = dict(data)
    raw_variants = data.pop("variants", None) or []
    sc = build(Scenario, data)
    check_scenario(sc)
    folder = Path(base) if base is not None else None
    sc = _resolve_tables(_resolve_user_controllers(sc, folder), folder)
    if not isinstance(raw_variants, list):
        raise ScenarioError(f"variants: {describe(raw_variants)} is not a list")
    variants = []
    for i, v in enumerate(raw_variants):
        where = f"variants[{i}]"
        if not isinstance(v, dict) or set(v) - {"name", "set"} or "name" not in v:
            raise ScenarioError(f"{where}: {describe(v)} is not {{name: ..., set: {{...}}}}")
        name, overrides = v["name"], v.get("set") or {}
        check_name(name, f"{where}.name")
        if name in {w.name for w in variants}:
            raise ScenarioError(f"{where}.name: {name!r} is used twice (names must be unique)")
        if not isinstance(overrides, dict):
            raise ScenarioError(f"{where}.set: {describe(overrides)} is not a mapping")
        variant_data = copy.deepcopy(data)
        variant_data.pop("expect", None)             # the expectations belong to the parent
        for key, value in overrides.items():
            override(variant_data, str(key), copy.deepcopy(value))
        try:
            variant_sc = from_dict(variant_data, base)
        except ScenarioError as exc:
            raise ScenarioError(f"{where} ({name}): {exc}") from None
        variants.append(Variant(name, variant_sc, copy.deepcopy(overrides)))
    check_folder_names([v.name for v in variants], "variants")
    sc = dataclasses.replace(sc, variants=tuple(variants))
    check_expectations_form(sc)
    return sc


def _resolve_user_controllers(sc: Scenario, base: Path | None) -> Scenario:
    """Read each ``kind: python`` entry's source and find each ``kind: external`` command's
    executable (neither runs: the classes are constructed when the run is built)."""
    controllers = list(sc.controllers)
    for i, c in enumerate(controllers):
        where = f"controllers[{i}]"
        if isinstance(c, ExternalConfig):
            try:
                controllers[i] = dataclasses.replace(c, program=resolve_command(c.command, base))
            except ProgramError as exc:
                raise ScenarioError(f"{where}.command: {exc}") from None
        elif isinstance(c, PythonConfig):
            try:
                controllers[i] = dataclasses.replace(c, source=resolve_entry(c.entry, base))
            except EntryError as exc:
                raise ScenarioError(f"{where}.entry: {exc}") from None
    return dataclasses.replace(sc, controllers=tuple(controllers))


def _resolve_tables(sc: Scenario, base: Path | None) -> Scenario:
    """Read the CSV files the reference and the disturbances name (they travel with the
    scenario)."""
    tr = sc.trajectory
    if isinstance(tr, CsvConfig):
        sc = dataclasses.replace(sc, trajectory=dataclasses.replace(
            tr, table=read_table(tr.file, base, "trajectory.file")))
    disturbances = list(sc.plant.disturbances)
    for i, d in enumerate(disturbances):
        if isinstance(d, CsvTorqueConfig):
            disturbances[i] = dataclasses.replace(
                d, table=read_table(d.file, base, f"plant.disturbances[{i}].file"))
    if disturbances != list(sc.plant.disturbances):
        sc = dataclasses.replace(sc, plant=dataclasses.replace(
            sc.plant, disturbances=tuple(disturbances)))
    return sc


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = (),
         set_values: dict[str, Any] | None = None) -> Scenario:
    """Read, override and validate a scenario YAML file.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    overrides : list of str
        ``dotted.key=value`` strings applied before validation (``--set``); list items are
        addressed by index or by ``name`` (``controllers.PID.pole=40``).
    set_values : dict, optional
        Dotted key -> value overrides applied after ``overrides`` (sweeps).

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        If the file cannot be read or any field is wrong.
    """
    data = read_yaml_mapping(path)
    for text_override in overrides:
        key, value = parse_override(text_override)
        override(data, key, value)
    for key, value in (set_values or {}).items():
        override(data, str(key), copy.deepcopy(value))
    return from_dict(data, Path(path).parent)


def override(data: dict, key: str, value: object) -> None:
    """Set a dotted key of a scenario's plain data in place (``--set``, a variant's or a
    sweep's ``set``), replacing a section whose form the value changes (a trajectory of
    another ``profile``, a disturbance of another ``kind``).

    Parameters
    ----------
    data : dict
        The scenario as read.
    key : str
        Dotted key.
    value : object
        The new value (not copied).
    """
    apply_override(data, key, value, _tagged())


@functools.cache
def _tagged() -> dict:
    """The scenario's tagged unions (:data:`marc.typed.overrides.Forms`)."""
    return tagged_fields(Scenario)


def schema_text() -> str:
    """Render the scenario schema as a Markdown table (``marc schema``).

    Returns
    -------
    str
        One row per dotted key: type, default, unit, check and description.
    """
    return typed_schema_text(Scenario)
