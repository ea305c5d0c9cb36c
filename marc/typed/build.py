"""Building frozen dataclasses from plain data, with one-line errors naming the path.

A schema is a tree of frozen dataclasses whose fields are declared with :func:`spec` (a
description, a unit, a value check, bounds, a default). :func:`build` makes the dataclass,
rejecting unknown keys, missing required keys, wrong types, non-finite numbers and values
that fail their check, with an :class:`InputError` such as::

    plant.J: -1.0 kg m^2 must be positive

The field types understood are ``bool``, ``int``, ``float``, ``str``, ``Any`` (taken as
read), ``Literal[...]``, ``X | None``, ``tuple[X, ...]`` (a YAML list), a nested dataclass
(a mapping) and ``Annotated[A | B | ..., TaggedUnion(key, default)]``: a mapping whose
``key`` names which dataclass it is. A field whose form no type expresses has a converter
of its own (``spec(..., convert=...)``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
import types
import typing
from dataclasses import dataclass, field
from typing import Annotated, Any, Callable, Literal, Union

__all__ = ["InputError", "Check", "CHECKS", "TaggedUnion", "spec", "describe", "build",
           "convert", "mapping"]


class InputError(ValueError):
    """Input that does not match its schema (a file, a value, an override); one line."""




def describe(value: Any) -> str:
    """A value as an error message shows it: its repr, cut to 60 characters.

    Parameters
    ----------
    value : Any
        The value as read.

    Returns
    -------
    str
    """
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _with_unit(value: Any, unit: str) -> str:
    text = describe(value)
    return f"{text} {unit}" if unit and isinstance(value, (int, float)) else text


@dataclass(frozen=True)
class Check:
    """A named constraint on a number field's value.

    Attributes
    ----------
    name : str
        Shown by :func:`schema_text` after the field's description.
    problem : callable
        ``problem(value) -> str``: "" when the value passes, else what is wrong, as the
        message says it after the value and its unit (``"must be positive"``).
    """

    name: str
    problem: Callable[[Any], str]

    def apply(self, value: Any, path: str, unit: str = "") -> None:
        """Raise unless ``value`` passes.

        Parameters
        ----------
        value : int or float
            The converted value.
        path : str
            Dotted path of the field, for the message.
        unit : str
            The field's unit, shown after the value.

        Raises
        ------
        InputError
            ``"{path}: {value} {unit} {problem}"``.
        """
        text = self.problem(value)
        if text:
            raise InputError(f"{path}: {_with_unit(value, unit)} {text}")


CHECKS: dict[str, Check] = {c.name: c for c in (
    Check("positive", lambda v: "must be positive" if not v > 0 else
          "" if v >= sys.float_info.min else
          f"is subnormal (below {sys.float_info.min:.3g}), too small to compute with"),
    Check("nonnegative", lambda v: "" if v >= 0 else "must be zero or positive"),
    Check("fraction", lambda v: "" if 0 < v < 1 else "must be strictly between 0 and 1"),
    Check("factor", lambda v: "" if 0 < v <= 1 else "must be in (0, 1]"),
)}
"""The checks :func:`spec` knows by name."""


@dataclass(frozen=True)
class TaggedUnion:
    """Marks a union of dataclasses that a mapping's ``key`` chooses between.

    Written ``Annotated[A | B, TaggedUnion("kind", default="a")]``: each member has a field
    ``key`` typed ``Literal[tag]``, and the mapping's value of ``key`` (``default`` when it
    has none) picks the member to build.

    Attributes
    ----------
    key : str
        The key that names the member.
    default : str or None
        The tag of a mapping without the key (None: the key is required).
    """

    key: str
    default: str | None = None

    def members(self, union: Any) -> dict[str, type]:
        """Tag -> member dataclass, in the union's order.

        Parameters
        ----------
        union : type
            The union of dataclasses.

        Returns
        -------
        dict of str to type
        """
        out = {}
        for cls in typing.get_args(union):
            (tag,) = typing.get_args(_type_hints(cls)[self.key])
            out[tag] = cls
        return out


def spec(doc: str, unit: str = "", check: str | Check = "", default: Any = dataclasses.MISSING,
         factory: Any = dataclasses.MISSING, bounds: tuple[float, float] | None = None,
         convert: Callable[[Any, str], Any] | None = None, caller: bool = False) -> Any:
    """Declare a schema field with its documentation, unit and value check.

    Parameters
    ----------
    doc : str
        One-line description (:func:`schema_text`; the message of a missing required key).
    unit : str
        SI unit shown in docs and error messages ("" for dimensionless).
    check : str or Check
        Constraint on a number's value: a name in :data:`CHECKS` ("positive",
        "nonnegative", "fraction", "factor"), a :class:`Check` of the schema's own, or ""
        for none.
    default, factory
        As for :func:`dataclasses.field`; a field with neither is required.
    bounds : tuple of 2 floats, optional
        Inclusive range of a number beyond which it is physically absurd or numerically
        unsafe (shown by :func:`schema_text`).
    convert : callable, optional
        ``convert(value, path) -> value`` reads the field instead of its type, for a form
        no type expresses; it raises :class:`InputError` naming ``path``.
    caller : bool
        The caller builds this field itself from the data (:func:`build` accepts the key,
        leaves the field at its default and ignores the value); :func:`schema_text` shows
        it as one row.

    Returns
    -------
    dataclasses.Field
    """
    if isinstance(check, str):
        check = CHECKS[check] if check else None
    meta = {"doc": doc, "unit": unit, "check": check, "bounds": bounds, "convert": convert,
            "caller": caller}
    if factory is not dataclasses.MISSING:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)



@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints`` of a schema class, once (it is half of the build time)."""
    return typing.get_type_hints(cls, include_extras=True)


def _fields(cls: type) -> dict[str, dataclasses.Field]:
    """The fields read from data: all but those marked ``internal`` in their metadata."""
    return {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}


def build(cls: type, data: Any, path: str = "") -> Any:
    """Build a schema dataclass from plain data (as read from YAML).

    Parameters
    ----------
    cls : type
        A dataclass whose fields are declared with :func:`spec` (a field whose metadata
        says ``internal`` is not read and keeps its default).
    data : dict or None
        Its mapping; None is an empty one.
    path : str
        Dotted path of ``data`` in the file, prefixed to the messages ("" at the top).

    Returns
    -------
    object
        An instance of ``cls``.

    Raises
    ------
    InputError
        Naming the field, the value and what was expected.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"{path or 'the top level'}: {describe(data)} is not a mapping")
    hints = _type_hints(cls)
    fields = _fields(cls)
    for key in data:
        if key not in fields:
            where = f"{path}.{key}" if path else str(key)
            raise InputError(f"{where}: unknown key (expected one of {', '.join(fields)})")
    kwargs = {}
    for name, f in fields.items():
        where = f"{path}.{name}" if path else name
        if f.metadata.get("caller"):
            continue
        if name in data:
            hook = f.metadata.get("convert")
            kwargs[name] = (hook(data[name], where) if hook is not None
                            else convert(hints[name], data[name], where, f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise InputError(f"{where}: missing (required: {f.metadata.get('doc', '')})")
    return cls(**kwargs)


def convert(tp: Any, value: Any, path: str, meta: typing.Mapping[str, Any] | None = None) -> Any:
    """Read one value as the schema type ``tp``.

    Parameters
    ----------
    tp : type
        A field type (see the module docstring for those understood).
    value : Any
        The value as read.
    path : str
        Dotted path of the value, for the message.
    meta : mapping, optional
        The field's metadata (:func:`spec`): its unit, check and bounds apply to a number.

    Returns
    -------
    Any
        The value: a tuple for a list, a dataclass instance for a mapping.

    Raises
    ------
    InputError
        Naming ``path``, the value and what was expected.
    TypeError
        If ``tp`` is not a type this module understands (a bug in the schema).
    """
    meta = meta or {}
    origin = typing.get_origin(tp)
    unit = meta.get("unit", "")
    if tp is Any:
        return value
    if origin is Annotated:
        union, *marks = typing.get_args(tp)
        tagged = [m for m in marks if isinstance(m, TaggedUnion)]
        if not tagged:
            raise TypeError(f"schema type {tp!r} at {path} is not supported")
        return _build_tagged(tagged[0], union, value, path)
    if origin in (Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return convert(inner, value, path, meta)
    if origin is Literal:
        return _literal(typing.get_args(tp), value, path)
    if origin is tuple:
        item_tp = typing.get_args(tp)[0]
        if not isinstance(value, list):
            raise InputError(f"{path}: {describe(value)} is not a list")
        return tuple(convert(item_tp, v, f"{path}[{i}]") for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        if value is None:                 # `nominal: null` or `nominal:` is not the defaults
            raise InputError(f"{path}: null, not a mapping (leave the key out for the "
                             f"defaults, or write {{}})")
        return build(tp, value, path)
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"{path}: {describe(value)} is not true or false")
        return value
    if tp is int:
        if isinstance(value, float) and value.is_integer() and abs(value) <= 2.0**53:
            value = int(value)                     # 1e2, 1.31072e5: integers in paper notation
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{path}: {describe(value)} is not an integer; expected a whole "
                             f"number")
        _check(value, path, meta)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{path}: {describe(value)} is not a number"
                             + (f" in {unit}" if unit else ""))
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f"{path}: {value} is not a finite number")
        _check(value, path, meta)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise InputError(f"{path}: {describe(value)} is not a string")
        return value
    raise TypeError(f"schema type {tp!r} at {path} is not supported")  # a bug in the schema


def _check(value: float, path: str, meta: typing.Mapping[str, Any]) -> None:
    unit = meta.get("unit", "")
    if meta.get("check") is not None:
        meta["check"].apply(value, path, unit)
    bounds = meta.get("bounds")
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise InputError(f"{path}: {_with_unit(value, unit)} is outside {bounds[0]:g} .. "
                         f"{bounds[1]:g}{' ' + unit if unit else ''}")


def _literal(choices: tuple, value: Any, path: str) -> Any:
    """``value`` if it is one of ``choices`` (of the same type; an integral float counts as
    the int, as for an ``int`` field), else the one-line error."""
    if (isinstance(value, float) and value.is_integer() and abs(value) <= 2.0**53
            and all(type(c) is int for c in choices)):
        value = int(value)
    if isinstance(value, bool) or not any(value == c and type(value) is type(c)
                                          for c in choices):
        raise InputError(f"{path}: {describe(value)} is not one of "
                         f"{', '.join(map(str, choices))}")
    return value


def _build_tagged(tagged: TaggedUnion, union: Any, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        raise InputError(f"{path}: {describe(data)} is not a mapping")
    members = tagged.members(union)
    tag = data.get(tagged.key, tagged.default)
    if tag is None and tagged.key not in data:
        raise InputError(f"{path}.{tagged.key}: missing (one of {', '.join(members)})")
    if not isinstance(tag, str) or tag not in members:
        raise InputError(f"{path}.{tagged.key}: {describe(tag)} is not one of "
                         f"{', '.join(members)}")
    return build(members[tag], data, path)


def mapping(value: Any, path: str, key_ok: Callable[[Any], bool], key_is: str,
            of: str = "") -> dict:
    """A mapping as read (None: an empty one) whose every key passes ``key_ok``.

    For a field's own converter (:func:`spec`), where the keys are data, not field names.

    Parameters
    ----------
    value : Any
        The value as read.
    path : str
        Dotted path of the value, for the message.
    key_ok : callable
        ``key_ok(key) -> bool``.
    key_is : str
        What a key must be, for the message (``"a dotted key"``).
    of : str
        What the mapping maps, for the message (``"dotted keys to values"``), or "".

    Returns
    -------
    dict
        ``value`` itself (or a new empty one).

    Raises
    ------
    InputError
        If it is not a mapping or a key fails.
    """
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(f"{path}: {describe(value)} is not a mapping"
                         + (f" of {of}" if of else ""))
    for key in value:
        if not key_ok(key):
            raise InputError(f"{path}: key {describe(key)} is not {key_is}")
    return value


