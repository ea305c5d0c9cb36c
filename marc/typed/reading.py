"""Reading input files: YAML with paper-style numbers, a size limit and one-line errors.

Numbers may be written as a paper writes them (``20e-4``): YAML 1.1 would read that as a
string; this loader reads it as a float, in files and in :func:`parse_value`.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import yaml

from marc.system.files import FileRefused, read_regular
from marc.typed.build import InputError, describe

__all__ = ["MAX_FILE_BYTES", "MAX_YAML_NODES", "read_text", "read_yaml_mapping", "parse_value"]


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
# Booleans as YAML 1.2 has them, true and false only: YAML 1.1 also read yes, no, on and off
# as booleans, so a variant named off became False.
_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
for _first, _resolvers in _Loader.yaml_implicit_resolvers.items():
    _resolvers[:] = [(tag, _BOOL if tag == "tag:yaml.org,2002:bool" else regexp)
                     for tag, regexp in _resolvers
                     if tag != "tag:yaml.org,2002:bool" or _first in "tTfF"]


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
        data = loader.construct_document(node)
        _no_surrogates(data, "")
        return data
    except RecursionError:
        raise InputError("nested deeper than marc reads (an input file is a few levels "
                         "deep)") from None
    except ValueError as exc:            # Python's limit on integer digits (4300)
        if "digits" not in str(exc):
            raise
        raise InputError(f"an integer of more digits than marc reads "
                         f"({sys.get_int_max_str_digits()})") from None
    finally:
        loader.dispose()


def _no_surrogates(data: Any, path: str) -> None:
    """Refuse a string (a key or a value) holding a lone surrogate (YAML's ``"\\ud800"``):
    no file name, log topic or table can carry it."""
    items = (data.items() if isinstance(data, dict) else enumerate(data)
             if isinstance(data, list) else ())
    if isinstance(data, str):
        items = ()
        if any("\ud800" <= c <= "\udfff" for c in data):
            where = f"{path.lstrip('.')}: " if path else ""
            shown = data.encode("utf-8", "backslashreplace").decode()
            raise InputError(f"{where}'{shown}' holds a lone surrogate, not text")
    for key, value in items:
        _no_surrogates(key, path)
        _no_surrogates(value, f"{path}.{key}" if isinstance(key, str) else f"{path}[{key}]")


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
        raw = read_regular(path, limit, hint)
    except FileRefused as exc:
        raise InputError(str(exc)) from None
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
        Its contents.

    Raises
    ------
    InputError
        If the file cannot be read, is larger than :data:`MAX_FILE_BYTES`, is not UTF-8,
        is not valid YAML, is empty or is not a mapping.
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
        raise InputError(f"{path}: is empty (or only comments); expected a YAML mapping")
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


