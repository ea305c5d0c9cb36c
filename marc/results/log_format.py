"""The MCAP log's format: its channels, their fields with units, and the encoding of a
message (a packed array per field, doubles rounded to :data:`SIGNIFICANT_BITS`).

Per controller and chunk of the run (at most 250 ticks and 0.1 s of simulated time: 250 at the
default Tu = 0.4 ms, 100 at Tu = 1 ms) one
message on ``/<name>/ticks``: an array per signal, one value per tick, and ``t_ns``, the
simulated time of each tick [ns]; the message's ``log_time`` is that of its first tick. The
estimator's calls of the chunk go to one message on ``/<name>/estimator`` the same way.
Messages are protobuf (proto3) whose schemas (FileDescriptorSets built with ``protobuf``)
carry the units as field comments.

============================  ==================================================
topic and message             fields (each an array, ``t_ns`` [ns] first)
============================  ==================================================
``/<name>/ticks``             :data:`TICK_FIELDS`: the signals of
``marc.Ticks``                :class:`~marc.sim.chunks.Series` and the derived error and
                              twist; theta1_substep_1 .. _<substeps> [rad] after each
                              physics substep of the tick, when recorded
``/<name>/estimator``         :data:`ESTIMATOR_FIELDS`, of
``marc.Estimator``            :class:`~marc.control.interface.EstimatorRecord` (Fc empty
                              without friction estimation), every T_rls
``/<name>/signals``           the controller's own ``signals``, every tick; its schema
``marc.Signals``              names them
``/<name>/bench_minus_ideal`` :data:`DIFFERENCE_FIELDS`: bench minus ideal, every tick
``marc.Difference``           (the log ``marc compare`` writes)
============================  ==================================================

The units of every field come from the records' field metadata (:data:`UNITS`).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np
from google.protobuf import descriptor_pb2

from marc.control.interface import LOG_TIME, EstimatorRecord
from marc.sim.chunks import Series

__all__ = ["TIME", "CHANNELS", "TICK_FIELDS", "ESTIMATOR_FIELDS", "DIFFERENCE_FIELDS",
           "UNITS", "MESSAGES", "SIGNIFICANT_BITS", "FLOOR", "rounded", "descriptor",
           "packed_fields", "read_varint", "varint", "substep_field"]

TIME = LOG_TIME
"""The time field of every message: each tick's (or estimator call's) simulated time [ns]."""

_DERIVED = {"error": ("tracking error theta_d - theta1", "rad"),
            "twist": ("coupling twist theta2 - theta1", "rad")}
"""Signals of the log computed from the chunk's: (meaning, unit)."""

TICK_FIELDS: tuple[str, ...] = (
    "theta_d", "omega_d", "alpha_d", "y", "theta1", "theta2", "error", "twist",
    "coupling_torque", "u", "u_ff", "u_fb", "disturbance")
"""Fields of ``/<name>/ticks`` after ``t_ns``, in message order (before the substeps)."""

ESTIMATOR_FIELDS: tuple[str, ...] = ("J", "D", "U", "Fc", "kappa", "gate", "updated")
"""Fields of ``/<name>/estimator`` after ``t_ns``."""

DIFFERENCE_FIELDS: tuple[str, ...] = ("theta1", "error", "u")
"""Fields of ``/<name>/bench_minus_ideal`` in the log ``marc compare`` writes."""

CHANNELS: tuple[str, ...] = ("ticks", "estimator", "signals", "bench_minus_ideal")
"""The channels of a controller: ``/<name>/<channel>``."""


def _units() -> dict[str, tuple[str, str]]:
    """Field -> (unit, meaning), from the records' field metadata."""
    out = {f.name: (f.metadata["unit"], f.metadata["doc"])
           for record in (Series, EstimatorRecord) for f in dataclasses.fields(record)}
    out.update({name: (unit, doc) for name, (doc, unit) in _DERIVED.items()})
    return out


UNITS: dict[str, tuple[str, str]] = _units()
"""Field -> (unit, meaning) of every field the log names."""

SIGNIFICANT_BITS = 21
"""Significant bits kept of each of marc's own signals (a double's 53): a relative error of at
most 2**-21 = 4.8e-7, an angle of 1.6 rad to 7.6e-7 rad (1/64 of a count of the 17-bit
encoder). The low 32 bits of every double are then zero, which zstd packs."""

FLOOR = 2.0**-50
"""Values of marc's own signals smaller in magnitude than this (8.9e-16 in their SI unit) are
written as 0: roundoff, such as the coupling torque of a symmetric bench whose coupling does
not twist (1e-17 N m), which would otherwise cost as much as a signal."""

MESSAGES: dict[str, tuple[str, tuple[str, ...], tuple[str, ...]]] = {
    "ticks": ("Ticks", TICK_FIELDS, ()),
    "estimator": ("Estimator", ("J", "D", "U", "Fc", "kappa"), ("gate", "updated")),
    "bench_minus_ideal": ("Difference", DIFFERENCE_FIELDS, ()),
}
"""Channel -> (message name, its rounded double fields, its bool fields), after ``t_ns``; the
ticks message also has ``theta1_substep_1`` .. ``_<substeps>`` when substeps are recorded."""

_T = descriptor_pb2.FieldDescriptorProto


def substep_field(i: int) -> str:
    """The field of motor 1's angle after physics substep ``i`` (from 1) of a tick.

    Parameters
    ----------
    i : int
        Substep, from 1.

    Returns
    -------
    str
    """
    return f"theta1_substep_{i}"


def rounded(x: np.ndarray, bits: int = SIGNIFICANT_BITS, floor: float = FLOOR) -> np.ndarray:
    """``x`` rounded to ``bits`` significant bits (of a double's 53), to nearest, and 0
    below ``floor`` (NaN kept).

    Parameters
    ----------
    x : ndarray
        Values.
    bits : int
        Significant bits kept.
    floor : float
        Magnitude below which a value is written as 0.

    Returns
    -------
    ndarray
    """
    x = np.ascontiguousarray(x, dtype="<f8")
    drop = 53 - bits                                   # low mantissa bits cleared
    half, keep = np.uint64(1 << (drop - 1)), np.uint64((2**64 - 1) ^ ((1 << drop) - 1))
    out = ((x.view(np.uint64) + half) & keep).view("<f8")
    out = np.where(np.isinf(out), x, out)              # NaN, inf, and the largest doubles
    return np.where(np.isnan(out), x, np.where(np.abs(x) < floor, 0.0, out))


def descriptor(name: str, fields: Sequence[tuple[str, int]], comments: Mapping[str, str]
               ) -> bytes:
    """The serialized FileDescriptorSet of the proto3 message ``marc.<name>``, whose fields
    are all repeated (packed) scalars.

    Parameters
    ----------
    name : str
        Message name.
    fields : sequence of (str, int)
        Field names and protobuf types, numbered from 1.
    comments : mapping of str to str
        Field -> comment (its unit), in the descriptor's source info.

    Returns
    -------
    bytes
    """
    file = descriptor_pb2.FileDescriptorProto(name=f"marc/{name}.proto", package="marc",
                                              syntax="proto3")
    message = file.message_type.add(name=name)
    for i, (field, kind) in enumerate(fields):
        message.field.add(name=field, number=i + 1, type=kind, label=_T.LABEL_REPEATED)
        if field in comments:
            # path: FileDescriptorProto.message_type (4) 0, DescriptorProto.field (2) i
            file.source_code_info.location.add(path=[4, 0, 2, i], span=[0, 0, 0],
                                               leading_comments=f" {comments[field]}\n")
    return descriptor_pb2.FileDescriptorSet(file=[file]).SerializeToString()


def varint(value: int) -> bytes:
    """A protobuf varint.

    Parameters
    ----------
    value : int
        Nonnegative.

    Returns
    -------
    bytes
    """
    out = bytearray()
    while True:
        out.append(value & 0x7F | (0x80 if value > 0x7F else 0))
        value >>= 7
        if not value:
            return bytes(out)


def read_varint(data: bytes, pos: int) -> tuple[int, int]:
    """A protobuf varint at ``pos`` and the offset after it (IndexError past the end).

    Parameters
    ----------
    data : bytes
        The message.
    pos : int
        Where the varint starts.

    Returns
    -------
    value, end : int
    """
    value = shift = 0
    while True:
        byte = data[pos]
        value |= (byte & 0x7F) << shift
        pos += 1
        if byte < 0x80:
            return value, pos
        shift += 7


def packed_fields(message: bytes, fields: Mapping[int, tuple[str, int, bool]]
                  ) -> dict[str, np.ndarray] | None:
    """Field -> values of a protobuf message whose fields are each one packed array of
    doubles or bools (0 or 1), as marc writes them; None for any other message.

    Parameters
    ----------
    message : bytes
        The serialized message.
    fields : mapping of int to (str, int, bool)
        Field number -> (name, protobuf type, repeated), from the message's schema.

    Returns
    -------
    dict of str to ndarray, or None
    """
    out: dict[str, np.ndarray] = {}
    pos = 0
    try:
        while pos < len(message):
            tag, pos = read_varint(message, pos)
            name, kind, repeated = fields[tag >> 3]
            size, pos = read_varint(message, pos)
            if tag & 7 != 2 or not repeated or name in out or pos + size > len(message):
                return None
            data = message[pos:pos + size]
            pos += size
            if kind == _T.TYPE_DOUBLE and size % 8 == 0:
                out[name] = np.frombuffer(data, dtype="<f8")
            elif kind == _T.TYPE_BOOL:
                out[name] = np.frombuffer(data, dtype=np.uint8)
                if (out[name] > 1).any():               # a varint other than 0 or 1
                    return None
            else:
                return None
    except (KeyError, IndexError):                  # unknown field, cut varint
        return None
    return out
