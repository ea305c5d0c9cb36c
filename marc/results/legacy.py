"""The logs of older marc versions, read into today's vocabulary (this repository's history
wrote them; tests/data keeps one of each).

* marc 0.3 (0.3.1 - 0.3.x): a protobuf message per tick on ``/<name>/tick`` (``marc.Tick``,
  single precision, ``theta1_substeps`` a packed field), per call on ``/<name>/estimator``
  and per tick on ``/<name>/signals``;
* marc 0.3.0 and earlier: JSON messages, one channel per group: ``reference`` (theta_d,
  omega_d, alpha_d), ``measurement`` (y, theta1, theta2, error, and from 0.2 on twist and
  coupling_torque), ``command`` (u, u_ff, u_fb), ``substeps`` (theta1), ``estimates`` (J,
  D, U, Fc), ``pe`` (kappa, gate, updated) and ``signals``, in double precision.

:func:`legacy_batches` is the one entry: :class:`marc.results.log_reader.LogReader` hands
it the file when it meets one of these channels. The whole log is read and joined per
controller (these logs are short) and returned as today's ``ticks``, ``estimator`` and
``signals`` batches.
"""

from __future__ import annotations

import json
import math
from typing import Iterator, Mapping

import numpy as np
from google.protobuf import descriptor_pb2

from marc.results.log_format import read_varint
from marc.results.log_reader import Batch, Channels, LogReader, Pick
from marc.results.mcap_file import Chunk

__all__ = ["legacy_batches"]

_T = descriptor_pb2.FieldDescriptorProto
_WIRE = {_T.TYPE_FLOAT: (5, "<f4"), _T.TYPE_DOUBLE: (1, "<f8"), _T.TYPE_BOOL: (0, "u1")}
"""Protobuf field type -> (wire type, NumPy type of its value)."""

_JOIN = {"ticks": ("reference", "measurement", "command", "substeps", "tick"),
         "estimator": ("estimates", "pe", "estimator"), "signals": ("signals",)}
"""Today's channel -> the old channels (marc 0.3.0's JSON ones, marc 0.3's protobuf ones)
its fields were on."""

_JSON = ("reference", "measurement", "command", "substeps", "estimates", "pe", "signals")
"""The JSON channels of marc 0.3.0 and earlier."""


def legacy_batches(reader: LogReader, channels: Channels | None,
                   pick: Pick | None) -> Iterator[Batch]:
    """Today's batches of an older log: one per controller and channel.

    Parameters
    ----------
    reader : LogReader
        The reader that met the old channels (its ``complete`` and ``cut_at`` are set).
    channels : collection or mapping, optional
        As for :meth:`LogReader.batches`.
    pick : callable, optional
        As for :meth:`LogReader.batches`.

    Yields
    ------
    Batch

    Raises
    ------
    marc.results.mcap_file.RunFileError
        If a message does not decode as marc wrote it.
    """
    reader.counts.clear()
    groups: dict[tuple[str, str], tuple[list, dict[str, list[np.ndarray]]]] = {}
    for chunk in reader.chunks():
        for cid, (times, starts, ends) in chunk.located.items():
            controller, channel = reader.topics[cid]
            for group, values in _decoded(reader, chunk, cid, channel, starts, ends):
                t, fields = groups.setdefault((controller, group), ([], {}))
                t.append(times * 1e-9)
                for f, v in values.items():
                    fields.setdefault(f, []).append(v)
    joined = {key: (np.concatenate(t), {f: np.concatenate(v) for f, v in fields.items()})
              for key, (t, fields) in groups.items()}
    for controller in dict.fromkeys(c for c, _ in joined):
        for channel, batch in _channels(joined, controller).items():
            t, values = batch
            if channels is not None and channel not in channels:
                continue
            asked = channels.get(channel) if isinstance(channels, Mapping) else None
            if asked is not None:
                values = {f: values[f] for f in asked if f in values}
            keep = (np.asarray(pick(controller, channel, t), dtype=bool) if pick is not None
                    else slice(None))
            if len(t[keep]):
                yield Batch(controller, channel, t[keep],
                            {f: v[keep].astype(float) for f, v in values.items()})


def _channels(joined: dict, controller: str) -> dict[str, tuple[np.ndarray, dict]]:
    """Today's channels of one controller from its old groups, each truncated to the ticks
    (or calls) every group has."""
    out = {}
    for channel, names in _JOIN.items():
        parts = [joined[(controller, g)] for g in names if (controller, g) in joined]
        if not parts:
            continue
        n = min(len(t) for t, _ in parts)
        values = {f: v[:n] for _, fields in parts for f, v in fields.items()}
        if channel == "ticks" and "twist" not in values and "theta2" in values:
            values["twist"] = values["theta2"] - values["theta1"]
        out[channel] = (parts[0][0][:n], values)
    return out


def _decoded(reader: LogReader, chunk: Chunk, cid: int, channel: str, starts: np.ndarray,
             ends: np.ndarray) -> list[tuple[str, dict[str, np.ndarray]]]:
    """The group (an old channel) and its fields in one channel's messages of a chunk."""
    if reader.encodings.get(cid) == "json":
        if channel not in _JSON:
            return []
        return [(channel, _json(reader, chunk, channel, starts, ends))]
    if channel not in ("tick", "estimator", "signals"):
        return []
    rows = _records(reader, chunk, cid, starts, ends)
    return [(channel, {n: rows[n] for n in rows.dtype.names if not n.endswith(".")})]


def _json(reader: LogReader, chunk: Chunk, group: str, starts: np.ndarray,
          ends: np.ndarray) -> dict[str, np.ndarray]:
    """The fields of a JSON channel's messages in a chunk (marc 0.3.0 and earlier)."""
    parts = [chunk.buf[a:b] for a, b in zip(starts.tolist(), ends.tolist())]
    try:
        rows = json.loads(b"[" + b",".join(parts) + b"]")
        if group == "substeps":
            return {"theta1_substeps": np.array([r["theta1"] for r in rows], dtype=float)}
        return {f: np.array([math.nan if r[f] is None else r[f] for r in rows], dtype=float)
                for f in rows[0]}
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        detail = (f"no field {exc}" if isinstance(exc, KeyError)
                  else f"{type(exc).__name__}: {exc}")
        raise reader.error(f"a {group} message marc cannot decode ({detail})",
                           chunk.offset) from None


def _records(reader: LogReader, chunk: Chunk, cid: int, starts: np.ndarray,
             ends: np.ndarray) -> np.ndarray:
    """A channel's messages in a chunk as one record array of their fields (and the tag
    bytes, named ``field.``), when they share the layout of the first; else RunFileError."""
    fields = reader.message_fields(cid, chunk.offset)
    buf = chunk.buf
    dtype = _layout(bytes(buf[starts[0]:ends[0]]), fields)
    size = dtype.itemsize if dtype is not None else -1
    rows = None
    if dtype is not None and ((ends - starts) == size).all():
        data = np.frombuffer(buf, dtype=np.uint8)
        rows = data[starts[:, None] + np.arange(size)].view(dtype)[:, 0]
        heads = [n for n in dtype.names if n.endswith(".")]
        bools = [n for n in dtype.names if not n.endswith(".") and dtype[n] == np.uint8]
        if not (all((rows[n] == rows[n][0]).all() for n in heads)
                and all((rows[n] <= 1).all() for n in bools)):
            rows = None
    if rows is None:
        topic = "/".join(("",) + reader.topics[cid])
        raise reader.error(f"{topic}: messages marc cannot decode (not all in the layout "
                           f"marc writes)", chunk.offset)
    return rows


def _layout(message: bytes, fields: Mapping[int, tuple[str, int, bool]]) -> np.dtype | None:
    """The record layout of a protobuf message as marc 0.3 wrote it: each field once, its
    tag (and for a packed repeated field its length) then its value; None for any other."""
    parts, pos = [], 0
    try:
        while pos < len(message):
            tag, at = read_varint(message, pos)
            name, kind, repeated = fields[tag >> 3]
            wire, value = _WIRE[kind]
            if repeated:
                size, at = read_varint(message, at)
                count, rest = divmod(size, np.dtype(value).itemsize)
                if tag & 7 != 2 or rest:
                    return None
                parts += [(f"{name}.", "u1", (at - pos,)), (name, value, (count,))]
                pos = at + size
            else:
                if tag & 7 != wire:
                    return None
                parts += [(f"{name}.", "u1", (at - pos,)), (name, value)]
                pos = at + np.dtype(value).itemsize
        return np.dtype(parts) if parts and pos == len(message) else None
    except (KeyError, IndexError, ValueError):       # unknown field or type, cut, repeated
        return None
