"""Names that become folders, log topics and table rows: scenario, variant, sweep and
controller names."""

from __future__ import annotations

from typing import Any

from marc.typed import InputError, describe

__all__ = ["check_name", "check_folder_names", "MAX_NAME", "MAX_NAME_BYTES", "MARC_FILES"]


MAX_NAME = 64
"""Longest scenario, variant, sweep or controller name [characters]."""

MAX_NAME_BYTES = 128
"""Longest name in UTF-8 bytes: a folder name is at most 255 bytes, and marc's hidden
siblings add about 25."""


MARC_FILES = frozenset({
    ".marc-run", ".marc-sweep", "summary.json", "run.mcap", "compare.json", "compare.mcap",
    "bench", "ideal", "ideal_frictionless", "points.jsonl", "results.csv", "results.parquet",
    "certificate.json", "frf.json",
    *(f"{stem}.{ext}" for stem in ("trajectory", "errors", "errors_adaptive", "estimates", "pe",
                                   "study", "compare", "sweep", "certificate", "bode")
      for ext in ("png", "svg"))})
"""Names of the files and folders marc writes beside a variant's folder: a variant may not
take one (a test keeps this equal to what :mod:`marc.runs.folders` writes)."""


def check_folder_names(names: list[str], where: str) -> None:
    """Refuse names that become sibling folders but collide: with marc's own files
    (:data:`MARC_FILES`), or with each other in case only (one folder on a file system that
    ignores case, as macOS's and Windows' do by default).

    Parameters
    ----------
    names : list of str
        The names, each already a valid name (:func:`check_name`).
    where : str
        Path of the list (``variants``), for the message: ``where[i].name``.

    Raises
    ------
    InputError
        Naming the first name that collides.
    """
    own = {f.casefold() for f in MARC_FILES}
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        key = name.casefold()
        if key in own or name.startswith("."):
            raise InputError(f"{where}[{i}].name: {name!r} is the name of a file marc writes "
                             f"beside it, or hidden (starts with '.'); choose another")
        if key in seen:
            j = seen[key]
            raise InputError(f"{where}[{i}].name: {name!r} differs from {where}[{j}].name "
                             f"{names[j]!r} in case only: one folder on a file system that "
                             f"ignores case; choose another")
        seen[key] = i


def check_name(value: Any, where: str, forbidden: str = "") -> str:
    """Validate a name that becomes a folder, a log topic or a table row.

    Parameters
    ----------
    value : Any
        The name as read.
    where : str
        Dotted path of the field, for the message.
    forbidden : str
        More characters the name may not contain (controllers: ``.`` of metric paths).

    Returns
    -------
    str
        The name.

    Raises
    ------
    InputError
        Unless it is a non-empty string of at most :data:`MAX_NAME` printable characters,
        without surrounding spaces, path separators or ``..``.
    """
    if not isinstance(value, str) or not value:
        raise InputError(f"{where}: {describe(value)} is not a non-empty name")
    if len(value) > MAX_NAME or len(value.encode("utf-8")) > MAX_NAME_BYTES:
        raise InputError(f"{where}: {describe(value)} is {len(value)} characters, "
                            f"{len(value.encode('utf-8'))} bytes long (at most {MAX_NAME} "
                            f"characters and {MAX_NAME_BYTES} bytes of UTF-8)")
    if not value.isprintable() or value != value.strip():
        raise InputError(f"{where}: {describe(value)} has control characters or "
                            f"surrounding spaces (expected a printable name)")
    for c in "/\\":
        if c in value:
            raise InputError(f"{where}: {describe(value)} contains {c!r} (a name becomes a "
                                f"folder: no path separators)")
    if ".." in value or value == ".":
        raise InputError(f"{where}: {describe(value)} is '.' or contains '..' (a name "
                            f"becomes a folder inside the output folder)")
    for c in forbidden:
        if c in value:
            raise InputError(f"{where}: {describe(value)} contains {c!r} (it separates the "
                                f"controller from the metric in expect)")
    return value
