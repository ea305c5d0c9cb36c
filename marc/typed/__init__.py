"""Typed input: YAML files read into frozen dataclasses, with one-line errors that name the
dotted path of the field (``plant.J: -1.0 kg m^2 must be positive``).

Below config and control; it imports only :mod:`marc.system` (bounded file reads).
:mod:`~marc.typed.reading` reads files, :mod:`~marc.typed.overrides` applies ``--set``,
:mod:`~marc.typed.build` builds dataclasses declared with :func:`spec`, and
:mod:`~marc.typed.table` renders a schema as a table.
"""

from marc.typed.build import (CHECKS, Check, InputError, TaggedUnion, build, convert, describe,
                              mapping, spec)
from marc.typed.overrides import apply_override, parse_override
from marc.typed.reading import (MAX_FILE_BYTES, MAX_YAML_NODES, parse_value, read_text,
                                read_yaml_mapping)
from marc.typed.table import schema_text, tagged_fields

__all__ = ["InputError", "Check", "CHECKS", "TaggedUnion", "spec", "describe", "build",
           "convert", "mapping", "read_yaml_mapping", "parse_value", "parse_override",
           "apply_override", "schema_text", "tagged_fields", "read_text", "MAX_FILE_BYTES",
           "MAX_YAML_NODES"]
