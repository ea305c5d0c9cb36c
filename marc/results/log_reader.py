"""The MCAP run log's reader: today's messages (a packed array per field) decoded into arrays,
chunk by chunk, also from a log cut short by a crash.

:class:`LogReader` streams :class:`Batch` records, one per channel and chunk, in the
vocabulary of :mod:`marc.results.log_format` (``ticks``, ``estimator``, ``signals``,
``bench_minus_ideal`` and their fields); :func:`read_log` joins them into arrays per
controller. Logs written by marc 0.3 and earlier are read by :mod:`marc.results.legacy`,
into the same vocabulary, when the reader meets one of their channels.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Collection, Iterable, Iterator, Mapping

import numpy as np
from google.protobuf import descriptor_pb2

from marc.results.log_format import CHANNELS, ESTIMATOR_FIELDS, TIME, packed_fields
from marc.results.mcap_file import Chunk, McapFile, RunFileError

__all__ = ["Batch", "Pick", "Channels", "LogReader", "read_log", "arrays_of", "RunFileError",
           "LEGACY_CHANNELS"]

_T = descriptor_pb2.FieldDescriptorProto

LEGACY_CHANNELS = frozenset({"tick", "reference", "measurement", "command", "substeps",
                             "estimates", "pe"})
"""Channels of the logs of marc 0.3 and earlier (a message per tick; JSON before 0.3.1)."""

_SUBSTEP = re.compile(r"theta1_substep_(\d+)")


@dataclass
class Batch:
    """The messages of one channel of one controller in one MCAP chunk, as arrays.

    Attributes
    ----------
    controller : str
        Controller name (the topic's first part).
    channel : str
        One of :data:`marc.results.log_format.CHANNELS`.
    t : ndarray, shape (n,)
        Simulated time of each tick, or of each estimator call [s].
    values : dict of str to ndarray
        Field -> shape (n,) values (NaN where the log has none); in ``ticks``
        ``theta1_substeps`` has shape (n, substeps).
    """

    controller: str
    channel: str
    t: np.ndarray
    values: dict[str, np.ndarray]


Pick = Callable[[str, str, np.ndarray], np.ndarray]
"""``pick(controller, channel, t)`` -> bool mask of the ticks (times ``t`` [s]) to keep."""

Channels = Collection[str] | Mapping[str, Collection[str] | None]
"""Channels to read, or channel -> fields to read (None: all)."""


class _OlderFormat(Exception):
    """A channel of an older log: :mod:`marc.results.legacy` reads the file."""


class _Disorder(Exception):
    """A chunk whose ticks do not follow in time those read before: it is dropped."""


class LogReader(McapFile):
    """Stream a marc MCAP log chunk by chunk, also one cut short by a crash.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__(path)
        self._fields: dict[int, dict[int, tuple[str, int, bool]]] = {}
        self._t_end: dict[int, float] = {}

    def batches(self, channels: Channels | None = None,
                pick: Pick | None = None) -> Iterator[Batch]:
        """Yield the messages of the chosen channels, chunk by chunk, in file order.

        Parameters
        ----------
        channels : collection of str, or mapping of str to collection of str, optional
            Channels to decode (all when None); the others are counted and skipped. A
            mapping names the fields to decode per channel (None: all; ``Fc`` is left out
            when the log has no estimate of it).
        pick : callable, optional
            ``pick(controller, channel, t)`` -> bool mask: keep only those ticks.

        Yields
        ------
        Batch

        Raises
        ------
        RunFileError
            If the file is empty, not MCAP, corrupt, cut short before its first complete
            chunk, or holds messages marc cannot decode.
        OSError
            If the file cannot be opened or read.
        """
        self._t_end: dict[int, float] = {}
        for i, chunk in enumerate(self.chunks()):
            try:
                batches = list(self._decoded(chunk, channels, pick))
            except _Disorder as exc:
                self.notes.append(f"{self.path}: byte {chunk.offset}: a chunk dropped, {exc} "
                                  f"(its ticks disagree with its log times)")
                continue
            except _OlderFormat:
                if i:
                    raise self.error("messages of an older log after marc's own: not a log "
                                     "marc wrote", chunk.offset) from None
                from marc.results.legacy import legacy_batches
                yield from legacy_batches(self, channels, pick)
                return
            yield from batches

    def _decoded(self, chunk: Chunk, channels: Channels | None,
                 pick: Pick | None) -> Iterator[Batch]:
        ends_now = {}
        for cid, (stamps, starts, ends) in chunk.located.items():
            controller, channel = self.topics[cid]
            if channel in LEGACY_CHANNELS or self.encodings.get(cid) != "protobuf":
                raise _OlderFormat
            if channel not in CHANNELS or (channels is not None and channel not in channels):
                continue
            try:
                t, values = self._columns(chunk, cid, starts, ends, channel == "ticks")
                ends_now[cid] = self._in_order(cid, t, stamps, starts, ends)
            except (OverflowError, TypeError, ValueError, IndexError, KeyError) as exc:
                raise self.error(f"a chunk holds records marc cannot decode "
                                 f"({type(exc).__name__}): the file is corrupt",
                                 chunk.offset) from None
            asked = channels.get(channel) if isinstance(channels, Mapping) else None
            if asked is not None:
                missing = [f for f in asked if f not in values and f != "Fc"]
                if missing:
                    raise self.error(f"a {channel} message marc cannot decode (no field "
                                     f"{missing[0]!r})", chunk.offset)
                values = {f: values[f] for f in asked if f in values}
            keep = (np.asarray(pick(controller, channel, t), dtype=bool) if pick is not None
                    else slice(None))
            if len(t[keep]):
                yield Batch(controller, channel, t[keep],
                            {f: v[keep].astype(float) for f, v in values.items()})
        self._t_end.update(ends_now)

    def _in_order(self, cid: int, t: np.ndarray, stamps: np.ndarray, starts: np.ndarray,
                  ends: np.ndarray) -> float:
        """The last of ``t`` [s] if the ticks rise, each message's first at its log time and
        all after those read before; :class:`_Disorder` otherwise."""
        topic = "/".join(("",) + self.topics[cid])
        if len(t) > 1 and not (np.diff(t) > 0).all():
            raise _Disorder(f"{topic}: its ticks go back in time")
        if cid in self._t_end and t[0] <= self._t_end[cid]:
            raise _Disorder(f"{topic}: its ticks start at t = {t[0]:.4f} s, not after "
                            f"t = {self._t_end[cid]:.4f} s read before")
        if len(stamps) == 1 and round(t[0] * 1e9) != stamps[0]:
            raise _Disorder(f"{topic}: its first tick at t = {t[0]:.6f} s is not its log "
                            f"time {stamps[0] * 1e-9:.6f} s")
        return float(t[-1])

    def message_fields(self, cid: int, offset: int) -> dict[int, tuple[str, int, bool]]:
        """Field number -> (name, protobuf type, repeated) of a protobuf channel's message,
        from its schema's FileDescriptorSet.

        Parameters
        ----------
        cid : int
            Channel id.
        offset : int
            Where the chunk is, for the message [bytes].

        Returns
        -------
        dict of int to (str, int, bool)

        Raises
        ------
        RunFileError
            If the schema is not a protobuf message marc wrote.
        """
        sid = self.channel_schemas[cid]
        if sid not in self._fields:
            name, _, data = self.schemas.get(sid, ("", "", b""))
            topic = "/".join(("",) + self.topics[cid])
            try:
                files = descriptor_pb2.FileDescriptorSet.FromString(data).file
                message = next(m for f in files for m in f.message_type
                               if f"{f.package}.{m.name}".lstrip(".") == name)
            except Exception:      # protobuf's DecodeError, or no such message: not marc's
                raise self.error(f"{topic}: its schema {name!r} is not a protobuf message "
                                 f"marc wrote", offset) from None
            self._fields[sid] = {f.number: (f.name, f.type, f.label == _T.LABEL_REPEATED)
                                 for f in message.field}
        return self._fields[sid]

    def _columns(self, chunk: Chunk, cid: int, starts: np.ndarray, ends: np.ndarray,
                 ticks: bool) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times [s] and field -> values of a channel's messages in a chunk, each message a
        packed array per field as marc writes them (in ``ticks`` the substeps stacked as
        ``theta1_substeps``, shape (n, substeps); Fc left out when it holds no estimate);
        RunFileError for anything else."""
        fields = self.message_fields(cid, chunk.offset)
        if not any(name == TIME and repeated for name, _, repeated in fields.values()):
            raise _OlderFormat                      # a message per tick: marc 0.3
        topic = "/".join(("",) + self.topics[cid])
        found: dict[str, list[np.ndarray]] = {}
        for a, b in zip(starts.tolist(), ends.tolist()):
            message = packed_fields(bytes(chunk.buf[a:b]), fields)
            n = len(message.get(TIME, ())) if message is not None else 0
            if not n or any(
                    len(v) not in (n, 0) or len(v) == 0 and f != "Fc" for f, v in message.items()):
                raise self.error(f"{topic}: a message marc cannot decode (not all fields "
                                 f"packed arrays of one length)", chunk.offset)
            if found and sorted(message) != sorted(found):
                raise self.error(f"{topic}: messages with different fields in one chunk",
                                 chunk.offset)
            for f, v in message.items():
                found.setdefault(f, []).append(v)
        values = {f: np.concatenate(v) for f, v in found.items()}
        t = values.pop(TIME) * 1e-9
        if "Fc" in values and np.isnan(values["Fc"]).all():
            del values["Fc"]                                # not estimated
        sub = sorted((int(m.group(1)), f) for f in values
                     if ticks and (m := _SUBSTEP.fullmatch(f)))
        if sub:
            values["theta1_substeps"] = np.stack([values.pop(f) for _, f in sub], axis=1)
        return t, values


def _joined(batches: Iterator[Batch]) -> dict[tuple[str, str], tuple[np.ndarray, dict]]:
    """(controller, channel) -> the times and field -> values of all its batches, a field
    missing from some batches NaN there."""
    parts: dict[tuple[str, str], tuple[list, dict[str, list[np.ndarray]]]] = {}
    for batch in batches:
        times, fields = parts.setdefault((batch.controller, batch.channel), ([], {}))
        before = sum(map(len, times))
        for f, v in batch.values.items():         # a field from a later batch on: NaN before
            fields.setdefault(f, [np.full((before,) + v.shape[1:], math.nan)] if before
                              else []).append(v)
        for f, v in fields.items():
            if f not in batch.values:             # e.g. Fc in a chunk without estimates of it
                v.append(np.full((len(batch.t),) + v[0].shape[1:], math.nan))
        times.append(batch.t)
    return {key: (np.concatenate(times), {f: np.concatenate(v) for f, v in fields.items()})
            for key, (times, fields) in parts.items()}


def read_log(path: str | Path, channels: Channels | None = None,
             pick: Pick | None = None, notes: list[str] | None = None
             ) -> dict[str, dict[str, np.ndarray]]:
    """Read a marc MCAP log into arrays, also one cut short by a crash.

    A file without footer (a killed run) is read up to its last complete chunk.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.
    channels : collection of str, or mapping of str to collection of str, optional
        Channels to read (default: every one), or the fields to read per channel (see
        :meth:`LogReader.batches`).
    pick : callable, optional
        ``pick(controller, channel, t)`` -> bool mask of the ticks to keep (see
        :class:`LogReader`).
    notes : list of str, optional
        Receives one line for each thing not read: a chunk dropped out of time order or
        repeated, and where reading stopped in a file cut short (:attr:`McapFile.notes`).

    Returns
    -------
    dict
        ``{controller: {field: ndarray}}``: ``t`` [s] and the fields of ``ticks``
        (:data:`~marc.results.log_format.TICK_FIELDS`, ``theta1_substeps`` of shape
        (n, substeps) when recorded); for a controller with an estimator also
        ``t_estimator`` [s] and :data:`~marc.results.log_format.ESTIMATOR_FIELDS`; its own
        signals as ``signals.<name>``; a comparison's ``bench_minus_ideal.<field>``.

    Raises
    ------
    RunFileError
        If the file is empty, not MCAP or corrupt (see :meth:`LogReader.batches`).
    OSError
        If it cannot be read.
    """
    reader = LogReader(path)
    out = arrays_of(reader.batches(channels, pick))
    if notes is not None:
        notes.extend(reader.notes)
    return out


def arrays_of(batches: Iterable[Batch]) -> dict[str, dict[str, np.ndarray]]:
    """Join a log's batches into arrays per controller, as :func:`read_log` returns them.

    Parameters
    ----------
    batches : iterable of Batch
        As :meth:`LogReader.batches` yields them.

    Returns
    -------
    dict
        ``{controller: {field: ndarray}}`` (see :func:`read_log`).
    """
    out: dict[str, dict[str, np.ndarray]] = {}
    for (controller, channel), (t, fields) in _joined(iter(batches)).items():
        arrays = out.setdefault(controller, {})
        if channel == "ticks":
            arrays["t"] = t
            arrays.update(fields)
        elif channel == "estimator":
            arrays["t_estimator"] = t
            arrays.update({f: v for f, v in fields.items() if f in ESTIMATOR_FIELDS})
        else:
            arrays.update({f"{channel}.{f}": v for f, v in fields.items()})
    for arrays in out.values():                   # signals: the ticks of the ticks channel
        if "t" in arrays:
            n = len(arrays["t"])
            for f in [f for f in arrays if f.startswith("signals.")]:
                arrays[f] = arrays[f][:n]
    return out
