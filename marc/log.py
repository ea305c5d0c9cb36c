"""MCAP run log: publish-only writer and a reader that survives a run cut short.

One file per run, written by the Foxglove SDK (``foxglove-sdk``). Per controller and chunk of
the run (250 ticks: 0.1 s of simulated time at the default Tu = 0.4 ms) one message on
``/<name>/ticks``: a packed array per signal, one value per tick, and ``t_ns``, the
simulated time of each tick [ns]; the message's ``log_time`` is that of its first tick. The
estimator's calls of the chunk go to one message on ``/<name>/estimator`` the same way.
Messages are protobuf (proto3) whose schemas (FileDescriptorSets built with ``protobuf``)
carry the units as field comments. In Foxglove, a Plot panel with the x-axis set to a
message path (an XY plot over the whole log) plots ``/<name>/ticks.error[:]`` against
``/<name>/ticks.t_ns[:]``.

============================  ==================================================
topic and message             fields (each an array, ``t_ns`` [ns] first)
============================  ==================================================
``/<name>/ticks``             theta_d [rad], omega_d [rad/s], alpha_d [rad/s^2];
``marc.Ticks``                y (encoder) [rad], theta1, theta2 (true) [rad],
                              error = theta_d - theta1 [rad], twist = theta2 - theta1
                              [rad], coupling_torque [N m]; u (applied), u_ff, u_fb
                              [N m] (NaN for a controller that does not report them);
                              theta1_substep_1 .. _<substeps> [rad] after each physics
                              substep of the tick, when ``analysis.record_substeps`` is on
``/<name>/estimator``         J [kg m^2], D [N m s/rad], U [N m], Fc [N m] (with friction
``marc.Estimator``            estimation only, else empty), kappa (eq. 8), gate (eq. 18),
                              updated (adaptive only, every T_rls)
``/<name>/signals``           the controller's own ``signals`` (a user controller's), every
``marc.Signals``              tick; its schema names them
``/<name>/bench_minus_ideal`` theta1, error, u: bench minus ideal, every tick (the log
``marc.Difference``           ``marc compare`` writes)
============================  ==================================================

Numbers are doubles rounded to 21 significant bits (:data:`SIGNIFICANT_BITS`; 6 decimal
digits: an angle of 1.6 rad to 7.6e-7 rad, 1/64 of a count of the 17-bit encoder; an error
of 1e-9 rad to 5e-16 rad) and written as 0 below 2**-50 (:data:`FLOOR`, roundoff); a
controller's own signals unrounded (marc does not know what they hold). The rounding leaves
the low 32 bits of every double zero, and one array per signal puts each tick's value beside
the last: zstd then keeps about 2.3 bytes of a value (3.6 of a single-precision float in a
message per tick). ``summary.json``'s metrics are computed in the loop from the unrounded
signals, not from the log.

Every chunk the scheduler hands over (250 ticks, 0.1 s at Tu = 0.4 ms) is closed as an MCAP chunk
and flushed to the file, so a run that dies keeps everything up to its last chunk. The
reader (:class:`LogReader`, :func:`read_log`) streams the file's records, decodes only the
channels and fields asked for, reads a file cut short up to its last complete chunk, and
refuses a corrupt one (chunk and summary CRCs, message counts against the summary).

It also reads the logs of marc 0.3: a protobuf message per tick on ``/<name>/tick``
(``marc.Tick``, single precision, theta1_substeps a packed field) and per call on
``/<name>/estimator`` (at its end); and those of marc 0.3.0 and earlier, JSON messages on
the channels ``reference`` (theta_d, omega_d, alpha_d), ``measurement`` (y, theta1, theta2,
error, and from 0.2 on twist and coupling_torque), ``command`` (u, u_ff, u_fb),
``substeps`` (theta1), ``estimates`` (J, D, U, Fc), ``pe`` (kappa, gate, updated) and
``signals``, in double precision.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import shutil
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Collection, Iterator, Mapping, Sequence

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from google.protobuf import descriptor_pb2
from numpy.lib.stride_tricks import sliding_window_view

from marc.control.interface import LOG_TIME
from marc.summary import RunSummary, StudySummary, from_json

if TYPE_CHECKING:
    from marc.scheduler import Chunk

__all__ = ["GROUPS", "ESTIMATOR_GROUPS", "DIFFERENCE_FIELDS", "McapLog", "RunFileError", "Batch",
           "LogReader", "read_log", "read_summary"]

_UNITS = {"theta_d": ("rad", "desired angle"), "omega_d": ("rad/s", "desired velocity"),
          "alpha_d": ("rad/s^2", "desired acceleration"),
          "y": ("rad", "encoder reading of motor 1 (quantized, noisy)"),
          "theta1": ("rad", "true angle of motor 1"), "theta2": ("rad", "true angle of motor 2"),
          "error": ("rad", "tracking error theta_d - theta1"),
          "twist": ("rad", "coupling twist theta2 - theta1"),
          "coupling_torque": ("N m", "torque the coupling exerts on motor 1's side, "
                                     "k twist + c twist'"),
          "u": ("N m", "total torque command applied (after the limit and the computation delay)"),
          "u_ff": ("N m", "feedforward torque"), "u_fb": ("N m", "feedback torque"),
          "J": ("kg m^2", "RLS estimate of the inertia"),
          "D": ("N m s/rad", "RLS estimate of the damping"),
          "U": ("N m", "RLS estimate of the unbalance torque"),
          "Fc": ("N m", "RLS estimate of the Coulomb torque (friction: true only)"),
          "kappa": ("-", "smallest eigenvalue of the PE matrix (eq. 8)"),
          "gate": ("-", "true when the trajectory condition (18) holds"),
          "updated": ("-", "true when the RLS updated the estimate")}

GROUPS: dict[str, tuple[str, ...]] = {
    "reference": ("theta_d", "omega_d", "alpha_d"),
    "measurement": ("y", "theta1", "theta2", "error", "twist", "coupling_torque"),
    "command": ("u", "u_ff", "u_fb"),
}
"""Group -> per-tick fields, in message order (the reader's groups; in marc 0.3 and earlier
logs, one channel each)."""

DIFFERENCE_FIELDS = ("theta1", "error", "u")
"""Fields of ``/<name>/bench_minus_ideal`` in the log ``marc compare`` writes."""

ESTIMATOR_GROUPS: dict[str, tuple[str, ...]] = {
    "estimates": ("J", "D", "U"),
    "pe": ("kappa", "gate", "updated"),
}
"""Group -> fields written at every estimator call (T_rls), besides the optional Fc."""

_T = descriptor_pb2.FieldDescriptorProto
_WIRE = {_T.TYPE_FLOAT: (5, "<f4"), _T.TYPE_DOUBLE: (1, "<f8"), _T.TYPE_BOOL: (0, "u1")}
"""Protobuf field type -> (wire type, NumPy type of its value)."""

TIME = LOG_TIME
"""The time field of every message: each tick's (or estimator call's) simulated time [ns]."""

SIGNIFICANT_BITS = 21
"""Significant bits kept of each of marc's own signals (a double's 53): a relative error of at
most 2**-21 = 4.8e-7, an angle of 1.6 rad to 7.6e-7 rad (1/64 of a count of the 17-bit
encoder). The low 32 bits of every double are then zero, which zstd packs."""

FLOOR = 2.0**-50
"""Values of marc's own signals smaller in magnitude than this (8.9e-16 in their SI unit) are
written as 0: roundoff, such as the coupling torque of a symmetric bench whose coupling does
not twist (1e-17 N m), which would otherwise cost as much as a signal."""


_MESSAGES: dict[str, tuple[str, tuple[str, ...], tuple[str, ...]]] = {
    "ticks": ("Ticks", tuple(f for g in GROUPS.values() for f in g), ()),
    "estimator": ("Estimator", ("J", "D", "U", "Fc", "kappa"), ("gate", "updated")),
    "bench_minus_ideal": ("Difference", DIFFERENCE_FIELDS, ()),
}
"""Channel -> (message name, its rounded double fields, its bool fields), after ``t_ns``; the
ticks message also has ``theta1_substep_1`` .. ``_<substeps>`` when substeps are recorded."""


def _rounded(x: np.ndarray, bits: int = SIGNIFICANT_BITS, floor: float = FLOOR) -> np.ndarray:
    """``x`` rounded to ``bits`` significant bits (of a double's 53), to nearest, and 0
    below ``floor`` (NaN kept)."""
    x = np.ascontiguousarray(x, dtype="<f8")
    drop = 53 - bits                                   # low mantissa bits cleared
    half, keep = np.uint64(1 << (drop - 1)), np.uint64((2**64 - 1) ^ ((1 << drop) - 1))
    out = ((x.view(np.uint64) + half) & keep).view("<f8")
    out = np.where(np.isinf(out), x, out)              # NaN, inf, and the largest doubles
    return np.where(np.isnan(out), x, np.where(np.abs(x) < floor, 0.0, out))


def _descriptor(name: str, fields: Sequence[tuple[str, int]], comments: Mapping[str, str]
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


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        out.append(value & 0x7F | (0x80 if value > 0x7F else 0))
        value >>= 7
        if not value:
            return bytes(out)


@dataclass
class _Channel:
    """A channel of the log: the SDK's log call, and the fields of its message in number
    order (from 1) with their NumPy types."""

    log: Callable
    fields: tuple[tuple[str, str], ...]

    def message(self, columns: Mapping[str, np.ndarray]) -> bytes:
        """The protobuf message of ``columns`` (every field, one packed array each)."""
        parts = []
        for number, (name, dtype) in enumerate(self.fields, start=1):
            data = np.ascontiguousarray(columns[name], dtype=dtype).tobytes()
            parts += [_varint(number << 3 | 2), _varint(len(data)), data]
        return b"".join(parts)


class McapLog:
    """Write a run's signals to an MCAP file; a :class:`marc.scheduler.Sink`.

    Parameters
    ----------
    path : str or Path
        Output file (its folder is created).
    Tu : float
        Tick period [s], to stamp messages with simulated time.
    metadata : dict of str to str, optional
        Stored as the MCAP metadata record ``marc`` (scenario name, plant, ...).
    """

    def __init__(self, path: str | Path, Tu: float, metadata: dict[str, str] | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.Tu = Tu
        # A context of its own: its channels log to this file only. One thread (no zstd
        # workers): the log shares the core with the loop and the chunks are small.
        self._context = foxglove.Context()
        self._writer = foxglove.open_mcap(
            self.path, allow_overwrite=True, context=self._context,
            writer_options=MCAPWriteOptions(compression=MCAPCompression.Zstd,
                                            compression_threads=0))
        self._channels: dict[tuple[str, str], _Channel] = {}
        self._failed = self._closed = False
        try:
            if metadata:
                self._sdk(self._writer.write_metadata, "marc", metadata)
            self._sdk(self._writer.flush)
        except OSError:
            self.close()
            raise

    def _channel(self, controller: str, kind: str, extra: Sequence[str] = (),
                 own: Sequence[str] | None = None) -> _Channel:
        """``/<controller>/<kind>``, made on first use: :data:`TIME`, then the fields of
        :data:`_MESSAGES` (or a controller's ``own`` signals, unrounded), then ``extra``
        double fields."""
        key = (controller, kind)
        if key not in self._channels:
            if own is not None:
                name, doubles, bools = "Signals", tuple(own), ()
            else:
                name, doubles, bools = _MESSAGES[kind]
            declared = ([(TIME, _T.TYPE_DOUBLE)] + [(f, _T.TYPE_DOUBLE) for f in doubles]
                        + [(f, _T.TYPE_BOOL) for f in bools]
                        + [(f, _T.TYPE_DOUBLE) for f in extra])
            units = {f: f"{_UNITS[f][1]} [{_UNITS[f][0]}]" for f, _ in declared if f in _UNITS}
            units[TIME] = ("simulated time of each tick [ns] (the message's log time is its "
                           "first)" if kind != "estimator" else
                           "simulated time of each estimator call [ns]")
            for i, f in enumerate(extra, start=1):
                units[f] = (f"true angle of motor 1 after physics substep {i} of the tick "
                            f"[rad]")
            if kind == "bench_minus_ideal":
                units.update({f: f"bench minus ideal: {units[f]}" for f in DIFFERENCE_FIELDS})
            schema = foxglove.Schema(name=f"marc.{name}", encoding="protobuf",
                                     data=_descriptor(name, declared, units))
            channel = foxglove.Channel(f"/{controller}/{kind}", schema=schema,
                                       message_encoding="protobuf", context=self._context)
            self._channels[key] = _Channel(
                channel.base.log,      # the SDK's own call, without the wrapper's checks
                tuple((f, "u1" if t == _T.TYPE_BOOL else "<f8") for f, t in declared))
        return self._channels[key]

    def _publish(self, channel: _Channel, times: np.ndarray,
                 columns: Mapping[str, np.ndarray]) -> None:
        """One message of ``columns`` at ``times`` [s], logged at the first."""
        stamps = np.round(times * 1e9)
        channel.log(channel.message({TIME: stamps, **columns}), int(stamps[0]))

    def write(self, controller: str, chunk: Chunk) -> None:
        """Write one chunk of ``controller``'s run and flush it to the file.

        Parameters
        ----------
        controller : str
            Controller name (the topic's first part).
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        sub = chunk.theta1_substeps
        # One field per substep: the last one repeats theta1 of the next tick, which zstd
        # finds as one match; each plots against t_ns in Foxglove.
        extra = [f"theta1_substep_{j + 1}" for j in range(sub.shape[1])] if sub is not None \
            else []
        signals = _MESSAGES["ticks"][1]
        derived = {"error": chunk.theta_d - chunk.theta1, "twist": chunk.theta2 - chunk.theta1}
        table = np.empty((len(signals) + len(extra), len(chunk)))
        for i, f in enumerate(signals):
            table[i] = derived[f] if f in derived else getattr(chunk, f)
        if sub is not None:
            table[len(signals):] = sub.T
        names = signals + tuple(extra)
        cols = dict(zip(names, _rounded(table)))            # rounded at once: 0.1 us a tick
        self._publish(self._channel(controller, "ticks", extra), chunk.t, cols)
        if chunk.signals:
            self._publish(self._channel(controller, "signals", own=tuple(chunk.signals)),
                          chunk.t, chunk.signals)
        events = chunk.estimator
        if events:
            records = [e.record for e in events]
            columns = {f: np.array([getattr(r, f) for r in records], dtype=float)
                       for f in ("J", "D", "U", "kappa", "gate", "updated")}
            columns = {f: v if f in ("gate", "updated") else _rounded(v)
                       for f, v in columns.items()}
            fc = [math.nan if r.Fc is None else r.Fc for r in records]
            columns["Fc"] = _rounded(np.array(fc)) if any(r.Fc is not None for r in records) \
                else np.zeros(0)                            # NaN: a record without Fc
            self._publish(self._channel(controller, "estimator"),
                          np.array([e.t for e in events]), columns)
        self._sdk(self._writer.flush)

    def write_difference(self, controller: str, columns: dict[str, np.ndarray],
                         chunk_ticks: int = 250) -> None:
        """Write a bench-minus-ideal trace (:data:`DIFFERENCE_FIELDS`) from tick 0.

        Parameters
        ----------
        controller : str
            Controller name (the topic's first part).
        columns : dict of str to ndarray
            Each of :data:`DIFFERENCE_FIELDS`, one value per tick.
        chunk_ticks : int
            Ticks per message.
        """
        n = len(columns[DIFFERENCE_FIELDS[0]])
        channel = self._channel(controller, "bench_minus_ideal")
        for k0 in range(0, n, chunk_ticks):
            part = slice(k0, k0 + chunk_ticks)
            self._publish(channel, self.Tu * np.arange(k0, min(n, k0 + chunk_ticks)),
                          {f: _rounded(columns[f][part]) for f in DIFFERENCE_FIELDS})
            self._sdk(self._writer.flush)

    def _sdk(self, call: Callable, *args) -> None:
        """``call(*args)`` of the SDK's writer; its error (a FoxgloveError, a RuntimeError) as
        the OSError of a failed write, naming the file and the free space there (the SDK does
        not pass the system's cause on)."""
        try:
            call(*args)
        except RuntimeError as exc:
            self._failed = True
            free = shutil.disk_usage(self.path.parent).free
            raise OSError(errno.EIO, f"the log cannot be written ({exc}; {free / 1e6:.0f} MB "
                                     f"free on its file system)", str(self.path)) from None

    def close(self) -> None:
        """Write the summary and footer and close the file (once; after a failed write,
        without raising again)."""
        if self._closed:
            return
        self._closed = True
        if self._failed:
            try:
                self._writer.close()
            except RuntimeError:                     # the same failure, raised already
                pass
        else:
            self._sdk(self._writer.close)

    def __enter__(self) -> "McapLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------------------------
# Reading. mcap's own readers build a Python object per message; a 600 s run of five
# controllers is 30 million messages, which took minutes and gigabytes. This reader walks
# the file's records itself (the MCAP spec, https://mcap.dev/spec): it finds the messages
# of the channels it is asked for through the message index that follows each chunk (one
# NumPy gather per chunk, checked against the records it points at) and decodes only those:
# marc's protobuf messages, all of one length per channel, as one NumPy record array per
# channel and chunk (their layout taken from the first and checked on every one), the JSON
# of older logs in one ``json.loads`` per channel and chunk. Corruption is detected, never
# read through: each chunk's CRC, the summary's CRC, and the per-channel message counts of
# the summary's statistics against the messages found.

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _STATISTICS, _DATA_END = (
    0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x0B, 0x0F)
_FOOTER_SIZE = 1 + 8 + 20                   # opcode, length, summary_start, offset, crc
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8     # opcode, length, channel, sequence, 2 times
_MAX_CHUNK = 1 << 30                        # bound on a chunk's uncompressed size [bytes]

_FIELDS: dict[str, tuple[str, ...]] = {**GROUPS, **ESTIMATOR_GROUPS,
                                       "bench_minus_ideal": DIFFERENCE_FIELDS}
_OPTIONAL = {"estimates": ("Fc",), "measurement": ("twist", "coupling_torque")}
"""Fields a message may lack: Fc without friction estimation, the coupling fields in logs
written before they were added."""

_TICK_GROUPS = {**{g: {f: f for f in fields} for g, fields in GROUPS.items()},
                "substeps": {"theta1": "theta1_substeps"}}
_SPLIT: dict[str, dict[str, dict[str, str]]] = {
    "ticks": _TICK_GROUPS,
    "tick": _TICK_GROUPS,                   # a message per tick (marc 0.3, after its JSON)
    "estimator": {"estimates": {f: f for f in ("J", "D", "U", "Fc")},
                  "pe": {f: f for f in ESTIMATOR_GROUPS["pe"]}},
}
"""Protobuf channel -> the reader's groups it holds -> field -> message field (the groups
of marc 0.3's channels); the other channels are one group each, of their own fields."""


class RunFileError(Exception):
    """A file of a run that cannot be used: a log that is empty, not MCAP, corrupt or not
    marc's, a ``summary.json`` that is not JSON or not a summary, or a run with nothing to
    show.

    The message is ``PATH: cause`` (with the byte offset where it applies).
    """


@dataclass
class Batch:
    """The messages of one channel in one MCAP chunk, as arrays.

    Attributes
    ----------
    controller : str
        Controller name (the topic's first part).
    group : str
        Group: a key of :data:`GROUPS` or :data:`ESTIMATOR_GROUPS`, ``substeps``,
        ``signals`` or ``bench_minus_ideal`` (the channel of a marc 0.3 log; of a newer
        one, a part of ``tick`` or ``estimator``).
    t : ndarray, shape (n,)
        Log times [s] (simulated time).
    values : dict of str to ndarray
        Field -> shape (n,) values (NaN where the log has null), ``theta1`` of
        ``substeps`` shape (n, substeps).
    """

    controller: str
    group: str
    t: np.ndarray
    values: dict[str, np.ndarray]


Pick = Callable[[str, str, np.ndarray], np.ndarray]
"""``pick(controller, group, t)`` -> bool mask of the messages (times ``t`` [s]) to decode."""

Groups = Collection[str] | Mapping[str, Collection[str] | None]
"""Channel groups to read, or group -> fields to read (None: all)."""

_NUMBER = rb"(-?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|null|NaN|-?Infinity)"


def _scan(text: bytes, n: int, fields: Collection[str], optional: tuple[str, ...]
          ) -> dict[str, np.ndarray] | None:
    """The named number fields of ``n`` JSON objects joined in ``text``, by a regular
    expression: three times faster than ``json.loads`` for one field of four. None when
    any field is not found exactly once per object (then the caller decodes the JSON)."""
    out = {}
    for f in fields:
        found = re.findall(b'"' + re.escape(f.encode()) + rb'"\s*:\s*' + _NUMBER, text)
        if len(found) == n:
            out[f] = np.array([math.nan if v == b"null" else float(v) for v in found])
        elif not (found == [] and f in optional):
            return None
    return out


class LogReader:
    """Stream a marc MCAP log chunk by chunk, also one cut short by a crash.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.

    Attributes
    ----------
    complete : bool
        After reading: the file ends with an intact footer and summary (a run that
        finished), and every channel has the message count the summary states.
    cut_at : int or None
        After reading a file without a footer (a run that did not finish): the byte where
        its last complete chunk ends.
    size : int
        File size [bytes].
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.complete = False
        self.cut_at: int | None = None
        self.size = 0
        self._topics: dict[int, tuple[str, str]] = {}
        self._counts: dict[int, int] = {}
        self._schemas: dict[int, tuple[str, str, bytes]] = {}
        self._protobuf: dict[int, int] = {}              # channel -> its schema, if protobuf
        self._fields: dict[int, dict[int, tuple[str, int, bool]]] = {}
        self._zstd = None

    def _error(self, cause: str, offset: int | None = None) -> RunFileError:
        where = f"byte {offset}: " if offset is not None else ""
        return RunFileError(f"{self.path}: {where}{cause}")

    def batches(self, groups: Groups | None = None,
                pick: Pick | None = None) -> Iterator[Batch]:
        """Yield the messages of the chosen channel groups, chunk by chunk, in file order.

        Parameters
        ----------
        groups : collection of str, or mapping of str to collection of str, optional
            Channel groups to decode (all marc groups when None); the others are counted
            and skipped. A mapping names the fields to decode per group (None: all; an
            optional field such as ``Fc`` is left out when the log does not have it).
        pick : callable, optional
            ``pick(controller, group, t)`` -> bool mask: decode only those messages.

        Yields
        ------
        Batch

        Raises
        ------
        RunFileError
            If the file is empty, not MCAP, corrupt (a CRC, a record running past the end
            of a finished file, a message count that differs from the summary's), cut short
            before its first complete chunk, or holds messages marc cannot decode.
        OSError
            If the file cannot be opened or read.
        """
        with open(self.path, "rb") as f:
            self.size = os.fstat(f.fileno()).st_size
            head = f.read(len(_MAGIC))
            if self.size == 0:
                raise self._error("empty file (0 bytes), not an MCAP log")
            if head != _MAGIC:
                raise self._error(f"not an MCAP file (it begins {head!r})")
            expected = self._read_summary(f)
            f.seek(len(_MAGIC))
            yield from self._data_section(f, groups, pick, finished=expected is not None)
        if expected is not None:
            for channel, count in expected.items():
                found = self._counts.get(channel, 0)
                if found != count:
                    topic = "/".join(("",) + self._topics.get(channel, ("?", "?")))
                    raise self._error(f"{topic} has {found} messages where the summary "
                                      f"counts {count}: the file is corrupt")
            self.complete = True

    def _read_summary(self, f) -> dict[int, int] | None:
        """Per-channel message counts from an intact summary; None without a footer."""
        end = self.size - len(_MAGIC)
        if end - _FOOTER_SIZE < len(_MAGIC):
            return None
        f.seek(end - _FOOTER_SIZE)
        tail = f.read(_FOOTER_SIZE + len(_MAGIC))
        if tail[-len(_MAGIC):] != _MAGIC or tail[0] != _FOOTER:
            return None                                  # cut short: no footer
        length, start, _, crc = struct.unpack_from("<QQQI", tail, 1)
        footer = end - _FOOTER_SIZE
        if length != 20 or start > footer or (start and start < len(_MAGIC)):
            raise self._error("the footer is corrupt", footer)
        if start == 0:
            return None                                  # a file without summary
        f.seek(start)
        summary = f.read(footer - start)
        if crc and zlib.crc32(tail[:_FOOTER_SIZE - 4], zlib.crc32(summary)) != crc:
            raise self._error("the summary fails its CRC: the file is corrupt", start)
        counts: dict[int, int] | None = None
        pos = 0
        try:
            while pos + 9 <= len(summary):
                op, n = struct.unpack_from("<BQ", summary, pos)
                if op == _STATISTICS:
                    (size,) = struct.unpack_from("<I", summary, pos + 9 + 42)
                    entries = summary[pos + 9 + 46:pos + 9 + 46 + size]
                    counts = {c: m for c, m in struct.iter_unpack("<HQ", entries)}
                pos += 9 + n
        except struct.error:
            raise self._error("the summary's statistics are corrupt", start) from None
        return counts

    def _data_section(self, f, groups, pick, finished: bool) -> Iterator[Batch]:
        pending: tuple[int, bytes] | None = None      # a chunk waiting for its indexes
        indexes: dict[int, bytes] = {}
        pos = len(_MAGIC)
        while True:
            header = f.read(9)
            if len(header) < 9:
                break
            op, length = struct.unpack("<BQ", header)
            if length > self.size - pos - 9:
                if finished:
                    raise self._error(f"a record of {length} bytes runs past the end of the "
                                      f"file: the file is corrupt", pos)
                break
            body = f.read(length)
            if op == _MESSAGE_INDEX and pending is not None:
                if length >= 6:
                    # channel id, then the (log time, offset) pairs after their length
                    indexes[struct.unpack_from("<H", body)[0]] = body[6:]
            elif op in (_CHUNK, _DATA_END, _FOOTER):
                if pending is not None:
                    yield from self._chunk(*pending, indexes, groups, pick)
                pending, indexes = None, {}
                if op == _CHUNK:
                    pending = (pos, body)
                else:
                    return
            elif op == _CHANNEL:
                self._channel(body, 0, pos)
            elif op == _SCHEMA:
                self._schema(body, 0, pos)
            elif op == _MESSAGE:
                raise self._error("a message outside a chunk: not a log written by marc", pos)
            pos += 9 + length
        if pending is not None:                  # the last chunk is whole; its index may not be
            yield from self._chunk(*pending, indexes, groups, pick)
        self.cut_at = pos
        if not self._counts:
            raise self._error(f"the log ends at byte {pos} of {self.size}, before its first "
                              f"complete chunk (a run stopped as it began?)")

    def _channel(self, buf: bytes, at: int, offset: int) -> None:
        try:
            cid, sid = struct.unpack_from("<HH", buf, at)
            topic, at = _string(buf, at + 4)
            encoding, _ = _string(buf, at)
        except (struct.error, UnicodeDecodeError):
            raise self._error("a channel record is corrupt", offset) from None
        controller, _, group = topic[1:].rpartition("/")
        self._topics[cid] = (controller, group)
        if encoding == "protobuf":
            self._protobuf[cid] = sid

    def _schema(self, buf: bytes, at: int, offset: int) -> None:
        try:
            (sid,) = struct.unpack_from("<H", buf, at)
            name, at = _string(buf, at + 2)
            encoding, at = _string(buf, at)
            (n,) = struct.unpack_from("<I", buf, at)
        except (struct.error, UnicodeDecodeError):
            raise self._error("a schema record is corrupt", offset) from None
        self._schemas[sid] = (name, encoding, bytes(buf[at + 4:at + 4 + n]))

    def _message_fields(self, cid: int, offset: int) -> dict[int, tuple[str, int, bool]]:
        """Field number -> (name, protobuf type, repeated) of a protobuf channel's message,
        from its schema's FileDescriptorSet."""
        sid = self._protobuf[cid]
        if sid not in self._fields:
            name, encoding, data = self._schemas.get(sid, ("", "", b""))
            topic = "/".join(("",) + self._topics[cid])
            try:
                files = descriptor_pb2.FileDescriptorSet.FromString(data).file
                message = next(m for f in files for m in f.message_type
                               if f"{f.package}.{m.name}".lstrip(".") == name)
            except Exception:      # protobuf's DecodeError, or no such message: not marc's
                raise self._error(f"{topic}: its schema {name!r} is not a protobuf message "
                                  f"marc wrote", offset) from None
            self._fields[sid] = {f.number: (f.name, f.type, f.label == _T.LABEL_REPEATED)
                                 for f in message.field}
        return self._fields[sid]

    def _chunk(self, offset: int, body: bytes, indexes: dict[int, bytes], groups, pick
               ) -> Iterator[Batch]:
        buf = self._decompress(offset, body)
        try:
            batches = list(self._chunk_batches(offset, buf, indexes, groups, pick))
        except (OverflowError, TypeError, ValueError, IndexError, KeyError,
                struct.error) as exc:         # a record the checks above did not catch
            raise self._error(f"a chunk holds records marc cannot decode ({type(exc).__name__}"
                              f"): the file is corrupt", offset) from None
        yield from batches

    def _chunk_batches(self, offset: int, buf: bytes, indexes: dict[int, bytes], groups,
                       pick) -> Iterator[Batch]:
        located = self._indexed(buf, indexes) if indexes else None
        if located is None:
            located = self._walk(buf, offset)
        for cid, (times, starts, ends) in located.items():
            self._counts[cid] = self._counts.get(cid, 0) + len(times)
            controller, group = self._topics[cid]
            if cid in self._protobuf:
                yield from self._protobuf_batches(buf, cid, times, starts, ends, groups, pick,
                                                  offset)
                continue
            known = group in _FIELDS or group in ("substeps", "signals")
            if not known or (groups is not None and group not in groups):
                continue
            t = times * 1e-9
            if pick is not None:
                keep = np.asarray(pick(controller, group, t), dtype=bool)
                t, starts, ends = t[keep], starts[keep], ends[keep]
            if len(t):
                fields = groups.get(group) if isinstance(groups, Mapping) else None
                yield Batch(controller, group, t,
                            self._decode(buf, group, starts, ends, fields, offset))

    def _protobuf_batches(self, buf: bytes, cid: int, times: np.ndarray, starts: np.ndarray,
                          ends: np.ndarray, groups, pick, offset: int) -> Iterator[Batch]:
        """The reader's groups in one protobuf channel's messages of a chunk."""
        controller, channel = self._topics[cid]
        if channel in _SPLIT:
            parts = _SPLIT[channel]
        elif channel in ("signals", "bench_minus_ideal"):
            parts = {channel: None}                      # every field of the message
        else:
            return
        wanted = [g for g in parts if groups is None or g in groups]
        if not wanted or not len(times):
            return
        fields = self._message_fields(cid, offset)
        if any(name == TIME and repeated for name, _, repeated in fields.values()):
            t, values = self._columns(buf, cid, starts, ends, offset, channel == "ticks")
        else:                                  # a message per tick (marc 0.3, after its JSON)
            rows = self._records(buf, cid, starts, ends, offset)
            t = times * 1e-9
            values = {n: rows[n] for n in rows.dtype.names if not n.endswith(".")}
        names = list(values)
        for group in wanted:
            fields = parts[group] or {n: n for n in names}
            if not any(m in names for m in fields.values()):
                continue                                 # e.g. substeps, not recorded
            asked = groups.get(group) if isinstance(groups, Mapping) else None
            if asked is not None:
                missing = [f for f in asked if fields.get(f) not in names
                           and f not in _OPTIONAL.get(group, ())]
                if missing:
                    raise self._error(f"a {channel} message marc cannot decode (no field "
                                      f"{missing[0]!r})", offset)
                fields = {f: fields[f] for f in asked if fields.get(f) in names}
            keep = (np.asarray(pick(controller, group, t), dtype=bool) if pick is not None
                    else slice(None))
            tk = t[keep]
            if len(tk):
                yield Batch(controller, group, tk,
                            {f: values[m][keep].astype(float) for f, m in fields.items()
                             if m in names})

    def _columns(self, buf: bytes, cid: int, starts: np.ndarray, ends: np.ndarray,
                 offset: int, ticks: bool) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times [s] and field -> values of a channel's messages in a chunk, each message a
        packed array per field as marc writes them (in the ``ticks`` channel the substeps
        stacked as ``theta1_substeps``, shape (n, substeps); Fc left out when it holds no
        estimate); RunFileError for anything else."""
        fields = self._message_fields(cid, offset)
        topic = "/".join(("",) + self._topics[cid])
        found: dict[str, list[np.ndarray]] = {}
        for a, b in zip(starts.tolist(), ends.tolist()):
            message = _packed_fields(bytes(buf[a:b]), fields)
            n = len(message.get(TIME, ())) if message is not None else 0
            if not n or any(
                    len(v) not in (n, 0) or len(v) == 0 and f != "Fc" for f, v in message.items()):
                raise self._error(f"{topic}: a message marc cannot decode (not all fields "
                                  f"packed arrays of one length)", offset)
            if found and sorted(message) != sorted(found):
                raise self._error(f"{topic}: messages with different fields in one chunk",
                                  offset)
            for f, v in message.items():
                found.setdefault(f, []).append(v)
        values = {f: np.concatenate(v) for f, v in found.items()}
        t = values.pop(TIME) * 1e-9
        if "Fc" in values and np.isnan(values["Fc"]).all():
            del values["Fc"]                                # not estimated
        sub = sorted((int(f.rpartition("_")[2]), f) for f in values
                     if ticks and re.fullmatch(r"theta1_substep_\d+", f))
        if sub:
            values["theta1_substeps"] = np.stack([values.pop(f) for _, f in sub], axis=1)
        return t, values

    def _records(self, buf: bytes, cid: int, starts: np.ndarray, ends: np.ndarray,
                 offset: int) -> np.ndarray:
        """A channel's messages in a chunk as one record array of their fields (and the tag
        bytes, named ``field.``), when they share the layout of the first; else
        RunFileError."""
        fields = self._message_fields(cid, offset)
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
            topic = "/".join(("",) + self._topics[cid])
            raise self._error(f"{topic}: messages marc cannot decode (not all in the layout "
                              f"marc writes)", offset)
        return rows

    def _decompress(self, offset: int, body: bytes) -> bytes:
        try:
            _, _, size, crc, n = struct.unpack_from("<QQQII", body)
            compression = body[32:32 + n].decode("ascii")
            (length,) = struct.unpack_from("<Q", body, 32 + n)
        except (struct.error, UnicodeDecodeError):
            raise self._error("a chunk header is corrupt", offset) from None
        data = body[40 + n:40 + n + length]
        if len(data) != length or size > _MAX_CHUNK:
            raise self._error("a chunk header is corrupt", offset)
        try:
            if compression == "zstd":
                import zstandard
                if zstandard.frame_content_size(data) not in (size, -1):
                    raise zstandard.ZstdError("frame size differs from the chunk's")
                if self._zstd is None:
                    self._zstd = zstandard.ZstdDecompressor()
                buf = self._zstd.decompress(data, max_output_size=size)
            elif compression == "lz4":
                import lz4.frame
                buf = lz4.frame.decompress(data)
            elif compression == "":
                buf = data
            else:
                raise self._error(f"unknown chunk compression {compression!r}", offset)
        except ImportError as exc:
            raise self._error(f"{compression} chunks need the {exc.name} module", offset) from None
        except RunFileError:
            raise
        except Exception as exc:                  # zstd and lz4 raise their own error types
            raise self._error(f"a chunk does not decompress ({exc}): the file is corrupt",
                              offset) from None
        if len(buf) != size or (crc and zlib.crc32(buf) != crc):
            raise self._error("a chunk fails its CRC: the file is corrupt", offset)
        return buf

    def _indexed(self, buf: bytes, indexes: dict[int, bytes]):
        """Messages located through the chunk's message indexes; None if they do not check
        out against the records (then the chunk is walked)."""
        if (any(c not in self._topics for c in indexes)      # first seen here: walk it
                or any(len(v) % 16 for v in indexes.values())):
            return None
        pairs = np.frombuffer(b"".join(indexes.values()), dtype="<u8").reshape(-1, 2)
        channel_of = np.repeat(np.fromiter(indexes, dtype=np.uint16, count=len(indexes)),
                               [len(v) // 16 for v in indexes.values()])
        order = np.argsort(pairs[:, 1], kind="stable")
        offs = pairs[order, 1]
        if len(offs) == 0 or offs[0] != 0 or offs[-1] > len(buf) - _MESSAGE_HEADER:
            return None                        # compared unsigned: a flipped top bit too
        offs = offs.astype(np.int64)
        head = sliding_window_view(np.frombuffer(buf, dtype=np.uint8), _MESSAGE_HEADER)[offs]
        ends = offs + 9 + head[:, 1:9].copy().view("<u8")[:, 0].astype(np.int64)
        cid = head[:, 9:11].copy().view("<u2")[:, 0]
        stamp = head[:, 15:23].copy().view("<u8")[:, 0]
        channel_of = channel_of[order]
        # Each indexed record must be a message of its channel at its time, and the messages
        # must tile the chunk: then none is missing from the index. A chunk that also holds
        # channel or schema records, or whose index is cut short or corrupt, is walked.
        if not ((head[:, 0] == _MESSAGE).all() and (cid == channel_of).all()
                and (stamp == pairs[order, 0]).all() and ends[-1] == len(buf)
                and (offs[1:] == ends[:-1]).all()):
            return None
        stamp = stamp.astype(np.int64)
        located = {}
        for c in indexes:
            mine = channel_of == c
            located[c] = (stamp[mine], offs[mine] + _MESSAGE_HEADER, ends[mine])
        return located

    def _walk(self, buf: bytes, offset: int):
        """Messages located by walking every record of the chunk."""
        found: dict[int, tuple[list, list, list]] = {}
        pos, n = 0, len(buf)
        unpack = struct.unpack_from
        try:
            while pos < n:
                op, length = unpack("<BQ", buf, pos)
                if op == _MESSAGE:
                    cid, _, stamp = unpack("<HIQ", buf, pos + 9)
                    times, starts, ends = found.setdefault(cid, ([], [], []))
                    times.append(stamp)
                    starts.append(pos + _MESSAGE_HEADER)
                    ends.append(pos + 9 + length)
                elif op == _CHANNEL:
                    self._channel(buf, pos + 9, offset)
                elif op == _SCHEMA:
                    self._schema(buf, pos + 9, offset)
                pos += 9 + length
        except struct.error:
            raise self._error("a record inside a chunk is cut: the file is corrupt", offset) \
                from None
        if pos != n or any(c not in self._topics for c in found):
            raise self._error("the records inside a chunk do not add up: the file is corrupt",
                              offset)
        return {c: (np.array(t, dtype=np.int64), np.array(s, dtype=np.int64),
                    np.array(e, dtype=np.int64)) for c, (t, s, e) in found.items()}

    def _decode(self, buf: bytes, group: str, starts: np.ndarray, ends: np.ndarray,
                fields: Collection[str] | None, offset: int) -> dict[str, np.ndarray]:
        parts = [buf[a:b] for a, b in zip(starts.tolist(), ends.tolist())]
        if fields is not None and group != "substeps":
            values = _scan(b",".join(parts), len(parts), fields, _OPTIONAL.get(group, ()))
            if values is not None:
                return values
        try:
            rows = json.loads(b"[" + b",".join(parts) + b"]")
            if group == "substeps":
                return {"theta1": np.array([r["theta1"] for r in rows], dtype=float)}
            if group == "signals":
                return {f: np.array([math.nan if r[f] is None else r[f] for r in rows],
                                    dtype=float) for f in (fields or rows[0])}
            optional = _OPTIONAL.get(group, ())
            if fields is None:
                fields = _FIELDS[group] + optional
            fields = [f for f in fields if f not in optional or f in rows[0]]
            return {f: np.array([r[f] for r in rows], dtype=float) for f in fields}
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            detail = f"{type(exc).__name__}: {exc}" if not isinstance(exc, KeyError) \
                else f"no field {exc}"
            raise self._error(f"a {group} message marc cannot decode ({detail})",
                              offset) from None


def _string(buf: bytes, at: int) -> tuple[str, int]:
    """An MCAP string (uint32 length, UTF-8) at ``at``, and the offset after it."""
    (n,) = struct.unpack_from("<I", buf, at)
    text = bytes(buf[at + 4:at + 4 + n])
    if len(text) != n:
        raise struct.error("string past the end of the record")
    return text.decode("utf-8"), at + 4 + n


def _layout(message: bytes, fields: Mapping[int, tuple[str, int, bool]]) -> np.dtype | None:
    """The record layout of a protobuf message as marc writes it: each field once, its tag
    (and for a packed repeated field its length) then its value; None for any other."""
    parts, pos = [], 0
    try:
        while pos < len(message):
            tag, at = _read_varint(message, pos)
            name, kind, repeated = fields[tag >> 3]
            wire, value = _WIRE[kind]
            if repeated:
                size, at = _read_varint(message, at)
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


def _packed_fields(message: bytes, fields: Mapping[int, tuple[str, int, bool]]
                   ) -> dict[str, np.ndarray] | None:
    """Field -> values of a protobuf message whose fields are each one packed array of
    doubles or bools (0 or 1), as marc writes them; None for any other message."""
    out: dict[str, np.ndarray] = {}
    pos = 0
    try:
        while pos < len(message):
            tag, pos = _read_varint(message, pos)
            name, kind, repeated = fields[tag >> 3]
            size, pos = _read_varint(message, pos)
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


def _read_varint(data: bytes, pos: int) -> tuple[int, int]:
    """A protobuf varint at ``pos`` and the offset after it (IndexError past the end)."""
    value = shift = 0
    while True:
        byte = data[pos]
        value |= (byte & 0x7F) << shift
        pos += 1
        if byte < 0x80:
            return value, pos
        shift += 7


def read_log(path: str | Path, groups: Groups | None = None,
             pick: Pick | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Read a marc MCAP log into arrays, also one cut short by a crash.

    A file without footer (a killed run) is read up to its last complete chunk.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.
    groups : collection of str, or mapping of str to collection of str, optional
        Channel groups to read (default: every one), or the fields to read per group (see
        :meth:`LogReader.batches`); per-tick fields come from the per-tick groups read.
    pick : callable, optional
        ``pick(controller, group, t)`` -> bool mask of the messages to keep (see
        :class:`LogReader`); it must keep the same ticks in every per-tick group.

    Returns
    -------
    dict
        ``{controller: {field: ndarray}}``: ``t`` [s] and the per-tick fields of
        :data:`GROUPS`, truncated to the ticks every group has; ``theta1_substeps``, shape
        (n, substeps), when recorded; for adaptive controllers also ``t_estimator`` [s] and
        the fields of :data:`ESTIMATOR_GROUPS`; a controller's own signals as
        ``signals.<name>``.

    Raises
    ------
    RunFileError
        If the file is empty, not MCAP or corrupt (see :meth:`LogReader.batches`).
    OSError
        If it cannot be read.
    """
    parts: dict[tuple[str, str], dict[str, list[np.ndarray]]] = {}
    for batch in LogReader(path).batches(groups, pick):
        times, fields = parts.setdefault((batch.controller, batch.group), ([], {}))
        before = sum(map(len, times))
        for f, v in batch.values.items():         # a field from a later batch on: NaN before
            fields.setdefault(f, [np.full(before, math.nan)] if before else []).append(v)
        for f, v in fields.items():
            if f not in batch.values:             # e.g. Fc in a chunk without estimates of it
                v.append(np.full(len(batch.t), math.nan))
        times.append(batch.t)
    joined = {key: (np.concatenate(times), {f: np.concatenate(v) for f, v in fields.items()})
              for key, (times, fields) in parts.items()}
    none = (np.zeros(0), {})
    tick_groups = [g for g in GROUPS if groups is None or g in groups]
    out: dict[str, dict[str, np.ndarray]] = {}
    for controller in dict.fromkeys(c for c, g in joined if g in GROUPS):
        recs = [joined.get((controller, g), none) for g in tick_groups]
        n = min(len(t) for t, _ in recs)
        arrays = {"t": recs[0][0][:n]}
        for g, (_, r) in zip(tick_groups, recs):
            for f in GROUPS[g]:
                if f in r or not n:
                    arrays[f] = r[f][:n] if n else np.zeros(0)
        if "twist" not in arrays and "theta1" in arrays and "theta2" in arrays:
            arrays["twist"] = arrays["theta2"] - arrays["theta1"]      # an older log
        if (controller, "substeps") in joined:
            arrays["theta1_substeps"] = joined[(controller, "substeps")][1]["theta1"][:n]
        if (controller, "signals") in joined:
            arrays.update({f"signals.{f}": v[:n]
                           for f, v in joined[(controller, "signals")][1].items()})
        est = [joined.get((controller, g)) for g in ESTIMATOR_GROUPS]
        if all(e is not None for e in est):
            m = min(len(t) for t, _ in est)
            arrays["t_estimator"] = est[0][0][:m]
            for _, e in est:
                arrays.update({f: v[:m] for f, v in e.items()})
        out[controller] = arrays
    return out


def _check(value, kind: type | tuple[type, ...], where: str, path: Path, what: str) -> None:
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        got = "null" if value is None else type(value).__name__
        raise RunFileError(f"{path}: {where}: expected {what}, got {got} (not a summary "
                           f"written by marc run)")


def _check_run(summary, path: Path, where: str = "") -> None:
    _check(summary, dict, where or "the top level", path, "an object")
    for key in ("scenario", "plant"):
        _check(summary.get(key), str, f"{where}{key}", path, "a string")
    _check(summary.get("controllers"), dict, f"{where}controllers", path, "an object")
    for name, result in summary["controllers"].items():
        _check(result, dict, f"{where}controllers.{name}", path, "an object")
        if "error" not in result and result.get("estimates") is not None:
            _check(result["estimates"], dict, f"{where}controllers.{name}.estimates", path,
                   "an object or null")
    _check(summary.get("reversals", []), list, f"{where}reversals", path, "a list")
    for t in summary.get("reversals", []):
        _check(t, (int, float), f"{where}reversals[]", path, "numbers")
    params = summary.get("plant_params")
    _check(params, dict, f"{where}plant_params", path, "an object")
    for key in ("J", "D", "U", "coulomb"):
        _check(params.get(key), (int, float), f"{where}plant_params.{key}", path, "a number")


def read_summary(path: str | Path) -> RunSummary | StudySummary:
    """Read and check a run's ``summary.json`` (as written by :func:`marc.runner.run`).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    RunSummary or StudySummary
        The summary: one run's, or one per variant.

    Raises
    ------
    RunFileError
        If it is empty, not UTF-8 JSON, or lacks what a summary has (the message names the
        key).
    OSError
        If it cannot be read.
    """
    path = Path(path)
    data = path.read_bytes()
    if not data.strip():
        raise RunFileError(f"{path}: empty file, not a summary written by marc run")
    try:
        text = data.decode("utf-8")
        summary = json.loads(text)
    except UnicodeDecodeError as exc:
        raise RunFileError(f"{path}: byte {exc.start} is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        early = "; the file ends early" if exc.pos >= len(text.rstrip()) else ""
        raise RunFileError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno} column "
                           f"{exc.colno}{early})") from None
    _check(summary, dict, "the top level", path, "an object")
    if "variants" in summary:
        _check(summary["variants"], dict, "variants", path, "an object")
        for name, variant in summary["variants"].items():
            _check_run(variant, path, f"variants.{name}.")
    else:
        _check_run(summary, path)
    return from_json(summary)
