"""A schema of frozen dataclasses rendered as a Markdown table (``marc schema``)."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Annotated, Any, Literal, Union

from marc.typed.build import TaggedUnion, _fields, _type_hints

__all__ = ["schema_text", "tagged_fields"]


def schema_text(root: type) -> str:
    """Render a schema as a Markdown table.

    Parameters
    ----------
    root : type
        The dataclass of the whole file.

    Returns
    -------
    str
        One row per dotted key: type, default, unit and description with its check and
        bounds. A list's items are ``key[].field``, a tagged union's ``key[kind=tag].field``
        (a single value or a list's items).
    """
    rows = ["| key | type | default | unit | description |", "|---|---|---|---|---|"]

    def walk(cls: type, prefix: str) -> None:
        hints = _type_hints(cls)
        for f in _fields(cls).values():
            key = f"{prefix}{f.name}"
            tp = hints[f.name]
            if typing.get_origin(tp) is tuple and _holds_records(tp):
                rows.append(f"| `{key}` | list | [] | | {f.metadata['doc']} |")
                if not f.metadata.get("caller"):
                    for tag, item_cls in _list_items(typing.get_args(tp)[0]):
                        walk(item_cls, f"{key}[{tag}].")
                continue
            if dataclasses.is_dataclass(tp):
                walk(tp, key + ".")
                continue
            if typing.get_origin(tp) is Annotated:
                rows.append(f"| `{key}` | mapping | {_list_items(tp)[0][0]} | | "
                            f"{f.metadata['doc']} |")
                for tag, item_cls in _list_items(tp):
                    walk(item_cls, f"{key}[{tag}].")
                continue
            value = (f.default if f.default is not dataclasses.MISSING
                     else f.default_factory() if f.default_factory is not dataclasses.MISSING
                     else dataclasses.MISSING)
            default = ("required" if value is dataclasses.MISSING
                       else repr(list(value) if isinstance(value, tuple) else value))
            doc = f.metadata.get("doc", "")
            if f.metadata.get("check") is not None:
                doc += f" ({f.metadata['check'].name})"
            if f.metadata.get("bounds"):
                lo, hi = f.metadata["bounds"]
                doc += f" ({lo:g} .. {hi:g})"
            rows.append(f"| `{key}` | {_type_name(tp)} | {default} | {f.metadata.get('unit', '')} "
                        f"| {doc} |")

    walk(root, "")
    return "\n".join(rows) + "\n"


def tagged_fields(root: type) -> dict[str, tuple[str, dict[str, frozenset[str]]]]:
    """The schema's tagged unions: where each is and the key that names its form.

    Parameters
    ----------
    root : type
        The dataclass of the whole file.

    Returns
    -------
    dict of str to (str, dict of str to frozenset of str)
        Path (dotted, a list's items as ``key[]``) -> (tag key, tag -> that form's keys), for
        :func:`marc.typed.apply_override`.
    """
    found: dict[str, tuple[str, dict[str, frozenset[str]]]] = {}

    def walk(cls: type, prefix: str) -> None:
        hints = _type_hints(cls)
        for f in _fields(cls).values():
            tp, key = hints[f.name], f"{prefix}{f.name}"
            if f.metadata.get("caller"):
                continue                       # built by the caller (e.g. variants), not here
            if typing.get_origin(tp) is tuple and _holds_records(tp):
                tp, key = typing.get_args(tp)[0], key + "[]"
            if typing.get_origin(tp) is Annotated:
                union, *marks = typing.get_args(tp)
                for mark in marks:
                    if isinstance(mark, TaggedUnion):
                        members = mark.members(union)
                        found[key] = (mark.key, {tag: frozenset(_fields(member))
                                                 for tag, member in members.items()})
                        for member in members.values():
                            walk(member, key + ".")
            elif dataclasses.is_dataclass(tp):
                walk(tp, key + ".")

    walk(root, "")
    return found


def _holds_records(tp: Any) -> bool:
    """Whether a ``tuple[X, ...]`` field is a list of mappings (dataclasses, tagged
    unions) rather than of plain values."""
    item = typing.get_args(tp)[0]
    return typing.get_origin(item) is Annotated or dataclasses.is_dataclass(item)


def _list_items(item: Any) -> list[tuple[str, type]]:
    """(tag, dataclass) of a list's items: ``kind=tag`` per member of a tagged union."""
    if typing.get_origin(item) is Annotated:
        union, *marks = typing.get_args(item)
        (tagged,) = [m for m in marks if isinstance(m, TaggedUnion)]
        return [(f"{tagged.key}={tag}", cls) for tag, cls in tagged.members(union).items()]
    return [("", item)]


def _type_name(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return f"list of {_type_name(typing.get_args(tp)[0])}"
    if typing.get_origin(tp) is Literal:
        return " \\| ".join(map(str, typing.get_args(tp)))
    if typing.get_origin(tp) in (Union, types.UnionType):
        return _type_name([a for a in typing.get_args(tp) if a is not type(None)][0]) + " or null"
    return getattr(tp, "__name__", str(tp))
