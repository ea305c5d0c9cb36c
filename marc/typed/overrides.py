"""Dotted-key overrides of plain data (``--set plant.J=8e-3``, a sweep's ``set``)."""

from __future__ import annotations

from typing import Any, Mapping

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


Forms = Mapping[str, tuple[str, Mapping[str, frozenset[str]]]]
"""A schema's tagged unions: path -> (tag key, tag -> the keys of that form)."""


def apply_override(data: dict, key: str, value: Any, tagged: Forms | None = None) -> None:
    """Set the value at a dotted key of plain data, in place (``--set``).

    Missing mappings on the way are made; a mapping value merges into a mapping there (the
    other keys stay); a list item is addressed by its index or by its ``name``. When the
    override changes the tag of a mapping that chooses its form by one (``tagged``), only
    the keys the new form also has carry over: ``trajectory={profile: step}`` or
    ``trajectory.profile=step`` keeps ``start_deg`` and ``amplitude_deg`` and drops the
    S-curve's ``move_time`` and ``dwell``.

    Parameters
    ----------
    data : dict
        The data as read.
    key : str
        Dotted key, e.g. ``"plant.coupling.stiffness"`` or ``"controllers.PID.pole"``.
    value : Any
        The new value (not copied).
    tagged : mapping, optional
        The schema's tagged unions (:data:`Forms`; list items as ``[]`` in a path, e.g.
        ``"plant.disturbances[]"``), from :func:`marc.typed.tagged_fields`.

    Raises
    ------
    InputError
        If a part of the key is not a mapping or names no list item.
    """
    tagged = tagged or {}
    parts = key.split(".")
    node: Any = data
    path = ""                                       # the schema's path of node
    for depth, part in enumerate(parts):
        where = ".".join(parts[: depth + 1])
        last = depth == len(parts) - 1
        if isinstance(node, list):
            idx = _list_index(node, part, where)
            path += "[]"
            if last:
                node[idx] = value
            else:
                node = node[idx]
            continue
        if not isinstance(node, dict):
            raise InputError(f"--set {key}: {'.'.join(parts[:depth])} is not a mapping")
        child = f"{path}.{part}" if path else part
        if last:
            old = node.get(part)
            if path in tagged and tagged[path][0] == part and value != old:
                _keep(node, tagged[path][1].get(value))    # another form, by its tag
                node[part] = value
            elif isinstance(value, dict) and isinstance(old, dict):
                if child in tagged and tagged[child][0] in value:
                    tag, forms = tagged[child]
                    if value[tag] != old.get(tag):
                        _keep(old, forms.get(value[tag]))
                _merge(old, value)                 # a mapping merges: the other keys stay
            else:
                node[part] = value
        else:
            if node.get(part) is None:
                node[part] = {}
            node, path = node[part], child


def _keep(node: dict, keys: frozenset[str] | None) -> None:
    """Drop the keys of ``node`` that are not in ``keys`` (all of them for None: a form
    the schema does not know, which its validation then names)."""
    for key in [k for k in node if keys is None or k not in keys]:
        del node[key]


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


