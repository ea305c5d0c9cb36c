"""Dotted scenario keys (``plant.coupling.stiffness``, ``controllers.PID.pole``) looked up in
the schema: their field and its unit."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any

from marc.config.schema import Scenario

__all__ = ["schema_unit"]


def _dataclass_of(tp: Any) -> list[type]:
    """The schema classes a field of type ``tp`` holds (the non-None member of an Optional,
    every controller class for a controller)."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return [c for a in typing.get_args(tp) if a is not type(None) for c in _dataclass_of(a)]
    return [tp] if dataclasses.is_dataclass(tp) else []


def schema_unit(key: str) -> str | None:
    """The unit of a dotted scenario key, from the schema's field metadata.

    ``controllers.NAME.KEY`` (or ``controllers.INDEX.KEY``) looks ``KEY`` up in the
    controller kinds, the first that has it.

    Parameters
    ----------
    key : str
        Dotted key as ``--set`` and sweep axes write it, e.g. ``plant.coupling.stiffness``.

    Returns
    -------
    str or None
        The unit ("" for a dimensionless number), or None if the key is not a field of the
        schema.
    """
    classes: list[type] = [Scenario]
    parts = key.split(".")
    i = 0
    while i < len(parts):
        found = None
        for cls in classes:
            fields = {f.name: f for f in dataclasses.fields(cls)}
            if parts[i] in fields:
                found = fields[parts[i]], typing.get_type_hints(cls)[parts[i]]
                break
        if found is None:
            return None
        f, tp = found
        if i == len(parts) - 1:
            return f.metadata.get("unit", "")
        if typing.get_origin(tp) is tuple:               # controllers: skip the name or index
            tp = typing.get_args(tp)[0]
            i += 1
        classes = _dataclass_of(tp)
        i += 1
    return None
