"""Dotted-key overrides of plain data (``--set plant.J=8e-3``, a sweep's ``set``)."""

from __future__ import annotations

from typing import Any

from marc.typed.build import InputError
from marc.typed.reading import parse_value

__all__ = ["parse_override", "apply_override"]


def parse_override(text: str) -> tuple[str, Any]:
    """Split a ``dotted.key=value`` override and parse its value as YAML.

    Parameters
    ----------
    text : str
        For example ``"plant.coulomb=0.02"``.

    Returns
    -------
    tuple of (str, Any)
        The dotted key and the parsed value.

    Raises
    ------
    InputError
        If there is no ``=`` or the value is not valid YAML.
    """
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InputError(f"--set: {text!r} is not dotted.key=value")
    return key, parse_value(raw, where=key)


def apply_override(data: dict, key: str, value: Any) -> None:
    """Set the value at a dotted key of plain data, in place (``--set``).

    Missing mappings on the way are made; a mapping value merges into a mapping there (the
    other keys stay); a list item is addressed by its index or by its ``name``.

    Parameters
    ----------
    data : dict
        The data as read.
    key : str
        Dotted key, e.g. ``"plant.coupling.stiffness"`` or ``"controllers.PID.pole"``.
    value : Any
        The new value (not copied).

    Raises
    ------
    InputError
        If a part of the key is not a mapping or names no list item.
    """
    parts = key.split(".")
    node: Any = data
    for depth, part in enumerate(parts):
        where = ".".join(parts[: depth + 1])
        last = depth == len(parts) - 1
        if isinstance(node, list):
            idx = _list_index(node, part, where)
            if last:
                node[idx] = value
            else:
                node = node[idx]
            continue
        if not isinstance(node, dict):
            raise InputError(f"--set {key}: {'.'.join(parts[:depth])} is not a mapping")
        if last:
            if isinstance(value, dict) and isinstance(node.get(part), dict):
                _merge(node[part], value)          # a mapping merges: the other keys stay
            else:
                node[part] = value
        else:
            if node.get(part) is None:
                node[part] = {}
            node = node[part]


def _merge(node: dict, value: dict) -> None:
    """Merge ``value`` into ``node`` key by key, mappings recursively."""
    for key, item in value.items():
        if isinstance(item, dict) and isinstance(node.get(key), dict):
            _merge(node[key], item)
        else:
            node[key] = item


def _list_index(node: list, part: str, where: str) -> int:
    if part.isdigit() and int(part) < len(node):
        return int(part)
    for i, item in enumerate(node):
        if isinstance(item, dict) and item.get("name") == part:
            return i
    raise InputError(f"--set {where}: no list item with index or name {part!r}")


