"""MCAP run log: publish-only writer and a reader that survives a run cut short.

One file per run. Per controller three channels, JSON messages with JSON Schemas whose
descriptions carry the units, ``log_time`` = simulated time in ns (so Foxglove plots
against simulated time):

========================  ====================================================
topic                     fields
========================  ====================================================
``/<name>/reference``     theta_d [rad], omega_d [rad/s], alpha_d [rad/s^2]
``/<name>/measurement``   y (encoder) [rad], theta1, theta2 (true) [rad],
                          error = theta_d - theta1 [rad], twist = theta2 - theta1
                          [rad], coupling_torque [N m] (older logs have the first
                          four; the reader derives twist and gives NaN torque)
``/<name>/command``       u (applied) [N m], u_ff [N m], u_fb [N m]
``/<name>/estimates``     J [kg m^2], D [N m s/rad], U [N m] (adaptive only, every T_rls)
``/<name>/pe``            kappa (eq. 8), gate (eq. 18, 0/1), updated (0/1) (adaptive only)
``/<name>/substeps``      theta1 [rad] after each physics substep of the tick (array),
                          when ``analysis.record_substeps`` is on
``/<name>/signals``       the controller's own ``signals`` (a user controller's), every
                          tick; its schema names them
========================  ====================================================

``u_ff`` and ``u_fb`` are null for a controller that does not report them.

Every chunk the scheduler hands over (0.1 s of simulated time) is closed as an MCAP chunk
and flushed to the file, so a run that dies keeps everything up to its last chunk. The
reader (:class:`LogReader`, :func:`read_log`) streams the file's records, decodes only the
channels and fields asked for, reads a file cut short up to its last complete chunk, and
refuses a corrupt one (chunk and summary CRCs, message counts against the summary).
"""

from __future__ import annotations

import json
import math
import os
import re
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Collection, Iterator, Mapping

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from mcap.writer import CompressionType, Writer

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
          "gate": ("-", "1 when the trajectory condition (18) holds"),
          "updated": ("-", "1 when the RLS updated the estimate")}

GROUPS: dict[str, tuple[str, ...]] = {
    "reference": ("theta_d", "omega_d", "alpha_d"),
    "measurement": ("y", "theta1", "theta2", "error", "twist", "coupling_torque"),
    "command": ("u", "u_ff", "u_fb"),
}
"""Channel group -> fields of the per-tick channels, in message order."""

DIFFERENCE_FIELDS = ("theta1", "error", "u")
"""Fields of ``/<name>/bench_minus_ideal`` in the log ``marc compare`` writes."""

ESTIMATOR_GROUPS: dict[str, tuple[str, ...]] = {
    "estimates": ("J", "D", "U"),
    "pe": ("kappa", "gate", "updated"),
}
"""Channel group -> fields of the channels written at every estimator call (T_rls)."""


_SUBSTEP_SCHEMA = json.dumps({
    "title": "marc.substeps", "type": "object", "required": ["theta1"],
    "properties": {"theta1": {"type": "array", "items": {"type": "number"},
                              "description": "true angle of motor 1 after each physics "
                                             "substep of this tick [rad]"}}}).encode()


def _schema(group: str) -> bytes:
    if group == "bench_minus_ideal":
        props = {f: {"type": "number",
                     "description": f"bench minus ideal: {_UNITS[f][1]} [{_UNITS[f][0]}]"}
                 for f in DIFFERENCE_FIELDS}
        return json.dumps({"title": "marc.bench_minus_ideal", "type": "object",
                           "properties": props, "required": list(props)}).encode()
    fields = GROUPS.get(group) or ESTIMATOR_GROUPS[group]
    optional = ("Fc",) if group == "estimates" else ()
    props = {f: {"type": "number", "description": f"{_UNITS[f][1]} [{_UNITS[f][0]}]"}
             for f in (*fields, *optional)}
    return json.dumps({"title": f"marc.{group}", "type": "object", "properties": props,
                       "required": list(fields)}).encode()


def _rows(fields: tuple[str, ...], columns: list[np.ndarray]) -> list[bytes]:
    """JSON objects of one row each; non-finite numbers become null (JSON has no NaN)."""
    if all(np.isfinite(c).all() for c in columns):
        template = "{" + ",".join(f'"{f}":%r' for f in fields) + "}"
        return [(template % row).encode() for row in zip(*(c.tolist() for c in columns))]
    return [json.dumps({f: (v if math.isfinite(v) else None) for f, v in zip(fields, row)}).encode()
            for row in zip(*(c.tolist() for c in columns))]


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
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="marc")
        self._schemas = {g: self._writer.register_schema(f"marc.{g}", "jsonschema", _schema(g))
                         for g in (*GROUPS, *ESTIMATOR_GROUPS, "bench_minus_ideal")}
        self._schemas["substeps"] = self._writer.register_schema("marc.substeps", "jsonschema",
                                                                 _SUBSTEP_SCHEMA)
        self._channels: dict[tuple[str, str], int] = {}
        if metadata:
            self._writer.add_metadata("marc", metadata)
        self._writer.flush()

    def _channel(self, controller: str, group: str) -> int:
        key = (controller, group)
        if key not in self._channels:
            self._channels[key] = self._writer.register_channel(
                f"/{controller}/{group}", "json", self._schemas[group])
        return self._channels[key]

    def _signals_channel(self, controller: str, names: Collection[str]) -> int:
        key = (controller, "signals")
        if key not in self._channels:
            props = {f: {"type": ["number", "null"],
                         "description": f"{controller}'s own signal {f}"} for f in names}
            schema = self._writer.register_schema(
                f"marc.signals.{controller}", "jsonschema",
                json.dumps({"title": f"marc.signals.{controller}", "type": "object",
                            "properties": props, "required": list(props)}).encode())
            self._channels[key] = self._writer.register_channel(f"/{controller}/signals",
                                                                "json", schema)
        return self._channels[key]

    def write(self, controller: str, chunk: Chunk) -> None:
        """Write one chunk of ``controller``'s run and flush it to the file."""
        k0 = chunk.k0
        cols = {f: getattr(chunk, f) for f in ("theta_d", "omega_d", "alpha_d", "y", "theta1",
                                                "theta2", "coupling_torque", "u", "u_ff", "u_fb")}
        cols["error"] = chunk.theta_d - chunk.theta1
        cols["twist"] = chunk.theta2 - chunk.theta1
        stamps = [round(t * 1e9) for t in chunk.t.tolist()]
        for group, fields in GROUPS.items():
            self._publish(self._channel(controller, group), k0, stamps,
                          _rows(fields, [cols[f] for f in fields]))
        if chunk.signals:
            names = tuple(chunk.signals)
            self._publish(self._signals_channel(controller, names), k0, stamps,
                          _rows(names, [chunk.signals[f] for f in names]))
        if chunk.theta1_substeps is not None:
            self._publish(self._channel(controller, "substeps"), k0, stamps,
                          [json.dumps({"theta1": row}).encode()
                           for row in chunk.theta1_substeps.tolist()])
        events = chunk.estimator
        if events:
            friction = events[0].record.Fc is not None
            est_fields = ("J", "D", "U", "Fc") if friction else ("J", "D", "U")
            ks = [e.k for e in events]
            stamps = [round(e.t * 1e9) for e in events]
            records = [e.record for e in events]
            for group, fields in (("estimates", est_fields), ("pe", ESTIMATOR_GROUPS["pe"])):
                columns = [np.array([math.nan if getattr(r, f) is None else float(getattr(r, f))
                                     for r in records]) for f in fields]
                channel = self._channel(controller, group)
                for k, stamp, data in zip(ks, stamps, _rows(fields, columns)):
                    self._writer.add_message(channel, log_time=stamp, data=data,
                                             publish_time=stamp, sequence=k)
        self._writer.flush()

    def _publish(self, channel: int, k0: int, stamps: list[int], rows: list[bytes]) -> None:
        """Add one message per tick from ``k0`` on (sequence = tick)."""
        add = self._writer.add_message
        for seq, (stamp, data) in enumerate(zip(stamps, rows), start=k0):
            add(channel, log_time=stamp, data=data, publish_time=stamp, sequence=seq)

    def write_difference(self, controller: str, columns: dict[str, np.ndarray]) -> None:
        """Write a bench-minus-ideal trace (:data:`DIFFERENCE_FIELDS`) from tick 0.

        Parameters
        ----------
        controller : str
            Controller name (the topic's first part).
        columns : dict of str to ndarray
            Each of :data:`DIFFERENCE_FIELDS`, one value per tick.
        """
        channel = self._channel(controller, "bench_minus_ideal")
        cols = [columns[f] for f in DIFFERENCE_FIELDS]
        for k, data in enumerate(_rows(DIFFERENCE_FIELDS, cols)):
            stamp = round(k * self.Tu * 1e9)
            self._writer.add_message(channel, log_time=stamp, data=data, publish_time=stamp,
                                     sequence=k)
        self._writer.flush()

    def close(self) -> None:
        """Write the summary and footer and close the file."""
        if not self._file.closed:
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> "McapLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------------------------
# Reading. mcap's own readers build a Python object per message; a 600 s run of five
# controllers is 30 million messages, which took minutes and gigabytes. This reader walks
# the file's records itself (the MCAP spec, https://mcap.dev/spec): it finds the messages
# of the channels it is asked for through the message index that follows each chunk (one
# NumPy gather per chunk, checked against the records it points at) and decodes only those,
# in one ``json.loads`` per channel and chunk. Corruption is detected, never read through:
# each chunk's CRC, the summary's CRC, and the per-channel message counts of the summary's
# statistics against the messages found.

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _STATISTICS, _DATA_END = (
    0x02, 0x04, 0x05, 0x06, 0x07, 0x0B, 0x0F)
_FOOTER_SIZE = 1 + 8 + 20                   # opcode, length, summary_start, offset, crc
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8     # opcode, length, channel, sequence, 2 times
_MAX_CHUNK = 1 << 30                        # bound on a chunk's uncompressed size [bytes]

_FIELDS: dict[str, tuple[str, ...]] = {**GROUPS, **ESTIMATOR_GROUPS,
                                       "bench_minus_ideal": DIFFERENCE_FIELDS}
_OPTIONAL = {"estimates": ("Fc",), "measurement": ("twist", "coupling_torque")}
"""Fields a message may lack: Fc without friction estimation, the coupling fields in logs
written before they were added."""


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
        Channel group: a key of :data:`GROUPS` or :data:`ESTIMATOR_GROUPS`, ``substeps``
        or ``bench_minus_ideal``.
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
            cid, _, n = struct.unpack_from("<HHI", buf, at)
            topic = bytes(buf[at + 8:at + 8 + n]).decode("utf-8")
        except (struct.error, UnicodeDecodeError):
            raise self._error("a channel record is corrupt", offset) from None
        controller, _, group = topic[1:].rpartition("/")
        self._topics[cid] = (controller, group)

    def _chunk(self, offset: int, body: bytes, indexes: dict[int, bytes], groups, pick
               ) -> Iterator[Batch]:
        buf = self._decompress(offset, body)
        located = self._indexed(buf, indexes) if indexes else None
        if located is None:
            located = self._walk(buf, offset)
        for cid, (times, starts, ends) in located.items():
            self._counts[cid] = self._counts.get(cid, 0) + len(times)
            controller, group = self._topics[cid]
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
        offs = pairs[order, 1].astype(np.int64)
        if len(offs) == 0 or offs[0] != 0 or offs[-1] > len(buf) - _MESSAGE_HEADER:
            return None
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
        rec = parts.setdefault((batch.controller, batch.group), {})
        rec.setdefault("t", []).append(batch.t)
        for f, v in batch.values.items():
            rec.setdefault(f, []).append(v)
    joined = {key: {f: np.concatenate(v) for f, v in rec.items()} for key, rec in parts.items()}
    tick_groups = [g for g in GROUPS if groups is None or g in groups]
    out: dict[str, dict[str, np.ndarray]] = {}
    for controller in dict.fromkeys(c for c, g in joined if g in GROUPS):
        recs = [joined.get((controller, g), {}) for g in tick_groups]
        n = min(len(r.get("t", ())) for r in recs)
        arrays = {"t": recs[0]["t"][:n] if n else np.zeros(0)}
        for g, r in zip(tick_groups, recs):
            for f in GROUPS[g]:
                if f in r or not n:
                    arrays[f] = r[f][:n] if n else np.zeros(0)
        if "twist" not in arrays and "theta1" in arrays and "theta2" in arrays:
            arrays["twist"] = arrays["theta2"] - arrays["theta1"]      # an older log
        sub = joined.get((controller, "substeps"))
        if sub is not None:
            arrays["theta1_substeps"] = sub["theta1"][:n]
        own = joined.get((controller, "signals"))
        if own is not None:
            arrays.update({f"signals.{f}": v[:n] for f, v in own.items() if f != "t"})
        est = [joined.get((controller, g)) for g in ESTIMATOR_GROUPS]
        if all(e is not None for e in est):
            m = min(len(e["t"]) for e in est)
            arrays["t_estimator"] = est[0]["t"][:m]
            for e in est:
                for f, v in e.items():
                    if f != "t":
                        arrays[f] = v[:m]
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
