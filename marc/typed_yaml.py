"""Typed YAML: reading YAML files into frozen dataclasses, with one-line errors that name
the dotted path of the field.

A schema is a tree of frozen dataclasses whose fields are declared with :func:`spec` (a
description, a unit, a value check, bounds, a default). :func:`read_yaml_mapping` reads a
file; :func:`apply_override` changes the data at a dotted key (``plant.J``, list items by
index or by ``name``: ``controllers.PID.pole``); :func:`build` makes the dataclass,
rejecting unknown keys, missing required keys, wrong types, non-finite numbers and values
that fail their check, with an :class:`InputError` such as::

    plant.J: -1.0 kg m^2 must be positive

The field types understood are ``bool``, ``int``, ``float``, ``str``, ``Any`` (taken as
read), ``Literal[...]``, ``X | None``, ``tuple[X, ...]`` (a YAML list), a nested dataclass
(a mapping) and ``Annotated[A | B | ..., TaggedUnion(key, default)]``: a mapping whose
``key`` names which dataclass it is. A field whose form no type expresses has a converter
of its own (``spec(..., convert=...)``). :func:`schema_text` renders a schema as a table.

Numbers may be written as a paper writes them (``20e-4``): YAML 1.1 would read that as a
string; this loader reads it as a float, in files and in :func:`parse_value`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Callable, Literal, Union

import yaml

__all__ = ["InputError", "Check", "CHECKS", "TaggedUnion", "spec", "describe", "build",
           "convert", "mapping", "read_yaml_mapping", "parse_value", "parse_override",
           "apply_override", "schema_text", "read_text", "MAX_FILE_BYTES", "MAX_YAML_NODES"]


class InputError(ValueError):
    """Input that does not match its schema (a file, a value, an override); one line."""


# --------------------------------------------------------------------------------------
# YAML with paper-style numbers
# --------------------------------------------------------------------------------------

MAX_FILE_BYTES = 1 << 20
"""Largest file read [bytes] (1 MiB; marc's scenario and sweep files are under 4 KiB)."""

MAX_YAML_NODES = 100_000
"""Most YAML nodes a document may expand to, aliases counted at every use: a few kilobytes
of nested aliases ("billion laughs") would otherwise expand to gigabytes."""


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads every decimal notation of a paper or a Python literal as a
    float (``20e-4``, ``1.5e3``, ``1.5E+3``, ``.5``; YAML 1.1 reads the first two as
    strings) and refuses a key that appears twice in one mapping."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        """A mapping whose keys are unique (YAML says they must be; PyYAML keeps the last)."""
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, f"a key must be a name, not {type(key).__name__} "
                    f"{describe(key)}", key_node.start_mark) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} appears twice in one mapping", key_node.start_mark)
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


_FLOAT = re.compile(r"""^[-+]?(?:(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?
                        |[0-9][0-9_]*[eE][-+]?[0-9]+)$""", re.X)
_BASE_60 = re.compile(r"^[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?$")
_Loader.yaml_implicit_resolvers = {k: list(v) for k, v
                                   in yaml.SafeLoader.yaml_implicit_resolvers.items()}
for _first in "-+0123456789.":
    resolvers = _Loader.yaml_implicit_resolvers.setdefault(_first, [])
    resolvers.insert(0, ("tag:yaml.org,2002:float", _FLOAT))
    resolvers.insert(0, ("tag:yaml.org,2002:str", _BASE_60))   # YAML 1.1 read 1:30 as 90


def _expanded_size(node: yaml.Node, memo: dict[int, int], open_: set[int]) -> int:
    """Nodes of ``node`` with every alias expanded (memoized, so linear in the file)."""
    key = id(node)
    if key in memo:
        return memo[key]
    if key in open_:
        raise InputError("an alias refers to the node that contains it (a recursive "
                         "structure is not an input file)")
    open_.add(key)
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(_expanded_size(n, memo, open_) for n in node.value)
    elif isinstance(node, yaml.MappingNode):
        size += sum(_expanded_size(k, memo, open_) + _expanded_size(v, memo, open_)
                    for k, v in node.value)
    open_.discard(key)
    memo[key] = min(size, MAX_YAML_NODES + 1)
    return memo[key]


def _load_yaml(text: str) -> Any:
    """Parse YAML with :class:`_Loader`, refusing more than :data:`MAX_YAML_NODES` nodes."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_size(node, {}, set()) > MAX_YAML_NODES:
            raise InputError(f"aliases expand to more than {MAX_YAML_NODES} YAML nodes "
                             f"(an input file has a few hundred)")
        return loader.construct_document(node)
    except RecursionError:
        raise InputError("nested deeper than marc reads (an input file is a few levels "
                         "deep)") from None
    finally:
        loader.dispose()


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def read_text(path: Path, limit: int, hint: str = "") -> str:
    """A UTF-8 text file (a byte-order mark allowed) of at most ``limit`` bytes.

    Parameters
    ----------
    path : Path
        The file.
    limit : int
        Largest size read [bytes].
    hint : str
        Appended to the message of a file that is too large.

    Returns
    -------
    str

    Raises
    ------
    InputError
        ``PATH: cause`` if it cannot be read, is larger than ``limit`` or is not UTF-8.
    """
    try:
        with open(path, "rb") as f:
            raw = f.read(limit + 1)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    except ValueError as exc:                       # a NUL in the path
        raise InputError(f"{str(path)!r}: not a usable path ({exc})") from None
    if len(raw) > limit:
        raise InputError(f"{path}: larger than {limit >> 20} MiB{hint}")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: byte {exc.start} is not UTF-8 text") from None


def read_yaml_mapping(path: str | Path) -> dict:
    """Read a YAML file whose top level is a mapping, with paper-style numbers.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    dict
        Its contents (empty for an empty file).

    Raises
    ------
    InputError
        If the file cannot be read, is larger than :data:`MAX_FILE_BYTES`, is not UTF-8,
        is not valid YAML or is not a mapping.
    """
    path = Path(path)
    text = read_text(path, MAX_FILE_BYTES, " (an input file is a few kilobytes of YAML)")
    try:
        data = _load_yaml(text)
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML ({_one_line(exc)})") from None
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"{path}: the top level is not a mapping")
    return data


def parse_value(text: str, where: str = "value") -> Any:
    """Parse one YAML scalar or flow value the way files are read.

    Parameters
    ----------
    text : str
        YAML text, e.g. ``"20e-4"`` or ``"[1, 2]"``.
    where : str
        Name used in the error message.

    Returns
    -------
    Any
        The parsed value.

    Raises
    ------
    InputError
        If the text is not valid YAML.
    """
    try:
        return _load_yaml(text)
    except yaml.YAMLError as exc:
        raise InputError(f"{where}: {text!r} is not valid YAML ({_one_line(exc)})") from None
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


# --------------------------------------------------------------------------------------
# Dotted-key overrides
# --------------------------------------------------------------------------------------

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


# --------------------------------------------------------------------------------------
# Field declarations
# --------------------------------------------------------------------------------------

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
    Check("positive", lambda v: "" if v > 0 else "must be positive"),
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
    default : str
        The tag of a mapping without the key.
    """

    key: str
    default: str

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


# --------------------------------------------------------------------------------------
# Building dataclasses from plain data, with errors that name the path
# --------------------------------------------------------------------------------------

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
        choices = typing.get_args(tp)
        if isinstance(value, bool) or not any(value == c and type(value) is type(c)
                                              for c in choices):
            raise InputError(f"{path}: {describe(value)} is not one of "
                             f"{', '.join(map(str, choices))}")
        return value
    if origin is tuple:
        item_tp = typing.get_args(tp)[0]
        if not isinstance(value, list):
            raise InputError(f"{path}: {describe(value)} is not a list")
        return tuple(convert(item_tp, v, f"{path}[{i}]") for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        return build(tp, value, path)
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"{path}: {describe(value)} is not true or false")
        return value
    if tp is int:
        if isinstance(value, float) and value.is_integer() and abs(value) <= 2.0**53:
            value = int(value)                     # 1e2, 1.31072e5: integers in paper notation
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{path}: {describe(value)} is not an integer")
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


def _build_tagged(tagged: TaggedUnion, union: Any, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        raise InputError(f"{path}: {describe(data)} is not a mapping")
    members = tagged.members(union)
    tag = data.get(tagged.key, tagged.default)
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


# --------------------------------------------------------------------------------------
# The schema as a table
# --------------------------------------------------------------------------------------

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
        bounds. A list's items are ``key[].field``, a tagged union's ``key[kind=tag].field``.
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
