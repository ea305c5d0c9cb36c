"""An MCAP file read record by record: its channels and schemas, and its messages chunk by
chunk, checked and located (the container of marc's log; :mod:`marc.results.log_reader`
decodes the messages).

mcap's own readers build a Python object per message. This module walks the file's records
itself (the MCAP spec, https://mcap.dev/spec): it finds the messages of each chunk through
the message index that follows it (one NumPy gather per chunk, checked against the records
it points at) or, failing that, by walking the chunk's records. Corruption is detected,
never read through: each chunk's CRC, the summary's CRC, and the per-channel message counts
of the summary's statistics against the messages found. A file cut short (a run that was
killed) is read up to its last complete chunk.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

__all__ = ["McapFile", "Chunk", "RunFileError", "MAX_CHUNK", "MAX_RATIO"]


class RunFileError(Exception):
    """A file of a run that cannot be used: a log that is empty, not MCAP, corrupt or not
    marc's, a ``summary.json`` that is not JSON or not a summary, or a run with nothing to
    show.

    The message is ``PATH: cause`` (with the byte offset where it applies).
    """


_MAGIC = b"\x89MCAP0\r\n"
_FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _STATISTICS, _DATA_END = (
    0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x0B, 0x0F)
_FOOTER_SIZE = 1 + 8 + 20                   # opcode, length, summary_start, offset, crc
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8     # opcode, length, channel, sequence, 2 times
_CHUNK_INDEX, _METADATA = 0x08, 0x0C
_IN_CHUNK = (_SCHEMA, _CHANNEL, _MESSAGE)   # the records a chunk may hold (the MCAP spec)
MAX_CHUNK = 64 << 20
"""Largest uncompressed chunk read [bytes]. marc's largest is a few MB: a chunk holds at
most 250 ticks, 14 doubles and 1000 substeps a tick in ``ticks`` (2 MB), and a controller's
own signals (at most :data:`marc.sim.hooks.MAX_SIGNALS`, 8 MB)."""
MAX_RATIO = 4096
"""Largest ratio of a chunk's uncompressed to its stored bytes. Every field of a marc
message is a packed array of at most 250 values behind its own tag, which zstd stores in a
few bytes at best: a chunk of nothing but zeros reaches about 700 (3000 signals that
never change); a compressed bomb (1 GiB of zeros in 40 kB) reaches 25,000."""



@dataclass(frozen=True)
class Chunk:
    """One MCAP chunk, decompressed, its messages located.

    Attributes
    ----------
    offset : int
        Where the chunk record starts in the file [bytes].
    buf : bytes
        Its records, decompressed.
    located : dict of int to (ndarray, ndarray, ndarray)
        Channel id -> the log times [ns], and the start and end in ``buf`` of each of its
        messages' data.
    """

    offset: int
    buf: bytes
    located: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]


class McapFile:
    """The records of an MCAP file, also one cut short by a crash.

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
        its last complete chunk ends (or, if ``ended``, where its data end).
    ended : bool
        After reading a file without a footer at its end: its data end record was found
        before the file's end (bytes added after the log, e.g. a file extended).
    size : int
        File size [bytes].
    topics : dict of int to (str, str)
        Channel id -> (controller, channel) of its topic ``/<controller>/<channel>``.
    encodings : dict of int to str
        Channel id -> its message encoding.
    channel_schemas : dict of int to int
        Channel id -> its schema id.
    schemas : dict of int to (str, str, bytes)
        Schema id -> (name, encoding, data).
    metadata : dict of str to dict of str to str
        The metadata records outside chunks read so far, by name (marc's: ``marc``, with
        ``scenario``, ``plant``, ``Tu``, ``ticks``, ``controllers``).
    counts : dict of int to int
        Channel id -> messages found so far (also those of chunks dropped).
    notes : list of str
        After reading: what was dropped and where (a chunk out of time order or repeated,
        a chunk index that disagrees), and where reading stopped in a file cut short, each
        one line naming the byte.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.complete = False
        self.cut_at: int | None = None
        self.ended = False
        self.size = 0
        self.topics: dict[int, tuple[str, str]] = {}
        self.encodings: dict[int, str] = {}
        self.channel_schemas: dict[int, int] = {}
        self.schemas: dict[int, tuple[str, str, bytes]] = {}
        self.counts: dict[int, int] = {}
        self.notes: list[str] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self._last: dict[int, int] = {}             # channel -> its last log time read [ns]
        self._index: dict[int, tuple[int, int]] = {}  # chunk offset -> (start, end) [ns]
        self._moved = False
        self._zstd = None

    def error(self, cause: str, offset: int | None = None) -> RunFileError:
        """A :class:`RunFileError` naming the file (and the byte) and the cause.

        Parameters
        ----------
        cause : str
            What is wrong.
        offset : int, optional
            Where [bytes].

        Returns
        -------
        RunFileError
        """
        where = f"byte {offset}: " if offset is not None else ""
        return RunFileError(f"{self.path}: {where}{cause}")

    def chunks(self) -> Iterator[Chunk]:
        """Yield the file's chunks in file order, each checked and its messages located.

        Yields
        ------
        Chunk

        Raises
        ------
        RunFileError
            If the file is empty, not MCAP, corrupt (a CRC, a record running past the end
            of a finished file, a message count that differs from the summary's), or cut
            short before its first complete chunk.
        OSError
            If the file cannot be opened or read.
        """
        from marc.system.files import FileRefused, open_regular
        self.notes, self._last, self._index, self._moved = [], {}, {}, False
        try:
            f = open_regular(self.path)
        except FileRefused as exc:
            raise RunFileError(str(exc)) from None
        with f:
            self.size = os.fstat(f.fileno()).st_size
            head = f.read(len(_MAGIC))
            if self.size == 0:
                raise self.error("empty file (0 bytes), not an MCAP log")
            if head != _MAGIC:
                raise self.error(f"not an MCAP file (it begins {head!r})")
            expected = self._read_summary(f)
            f.seek(len(_MAGIC))
            yield from self._data_section(f, finished=expected is not None)
        if self.cut_at is not None and self.cut_at < self.size:
            self.notes.append(f"{self.path}: reading stopped at byte {self.cut_at} of "
                              f"{self.size} (a run that did not finish, or a damaged record "
                              f"there): the last {self.size - self.cut_at} bytes are not "
                              f"read")
        if expected is not None:
            for channel, count in expected.items():
                found = self.counts.get(channel, 0)
                if found != count:
                    topic = "/".join(("",) + self.topics.get(channel, ("?", "?")))
                    raise self.error(f"{topic} has {found} messages where the summary "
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
            raise self.error("the footer is corrupt", footer)
        if start == 0:
            return None                                  # a file without summary
        f.seek(start)
        summary = f.read(footer - start)
        if crc and zlib.crc32(tail[:_FOOTER_SIZE - 4], zlib.crc32(summary)) != crc:
            raise self.error("the summary fails its CRC: the file is corrupt", start)
        counts: dict[int, int] | None = None
        pos = 0
        try:
            while pos + 9 <= len(summary):
                op, n = struct.unpack_from("<BQ", summary, pos)
                if op == _STATISTICS:
                    (size,) = struct.unpack_from("<I", summary, pos + 9 + 42)
                    entries = summary[pos + 9 + 46:pos + 9 + 46 + size]
                    counts = {c: m for c, m in struct.iter_unpack("<HQ", entries)}
                elif op == _CHUNK_INDEX:
                    begin, end, at = struct.unpack_from("<QQQ", summary, pos + 9)
                    self._index[at] = (begin, end)
                pos += 9 + n
        except struct.error:
            raise self.error("the summary's statistics are corrupt", start) from None
        return counts

    def _data_section(self, f, finished: bool) -> Iterator[Chunk]:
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
                    raise self.error(f"a record of {length} bytes runs past the end of the "
                                      f"file: the file is corrupt", pos)
                break
            body = f.read(length)
            if op == _MESSAGE_INDEX and pending is not None:
                if length >= 6:
                    # channel id, then the (log time, offset) pairs after their length
                    indexes[struct.unpack_from("<H", body)[0]] = body[6:]
            elif op in (_CHUNK, _DATA_END, _FOOTER):
                if pending is not None and (chunk := self._chunk(*pending, indexes)):
                    yield chunk
                pending, indexes = None, {}
                if op == _CHUNK:
                    pending = (pos, body)
                elif finished:
                    return
                else:                                 # the log's end, but not the file's
                    self.cut_at, self.ended = pos, True
                    return
            elif op == _CHANNEL:
                self._channel(body, 0, pos)
            elif op == _SCHEMA:
                self._schema(body, 0, pos)
            elif op == _METADATA:
                self._metadata(body)
            elif op == _MESSAGE:
                raise self.error("a message outside a chunk: not a log written by marc", pos)
            pos += 9 + length
        if pending is not None and (chunk := self._chunk(*pending, indexes)):
            yield chunk                          # the last chunk is whole; its index may not be
        self.cut_at = pos
        if not self.counts:
            raise self.error(f"the log ends at byte {pos} of {self.size}, before its first "
                              f"complete chunk (a run stopped as it began?)")

    def _channel(self, buf: bytes, at: int, offset: int) -> None:
        try:
            cid, sid = struct.unpack_from("<HH", buf, at)
            topic, at = _string(buf, at + 4)
            encoding, _ = _string(buf, at)
        except (struct.error, UnicodeDecodeError):
            raise self.error("a channel record is corrupt", offset) from None
        controller, _, channel = topic[1:].rpartition("/")
        self.topics[cid] = (controller, channel)
        self.encodings[cid] = encoding
        self.channel_schemas[cid] = sid

    def _metadata(self, buf: bytes) -> None:
        """A metadata record: its name and string map (a corrupt one is left out)."""
        try:
            name, at = _string(buf, 0)
            (n,) = struct.unpack_from("<I", buf, at)
            at, end, pairs = at + 4, at + 4 + n, {}
            while at < end:
                key, at = _string(buf, at)
                pairs[key], at = _string(buf, at)
        except (struct.error, UnicodeDecodeError):
            return
        self.metadata[name] = pairs

    def _schema(self, buf: bytes, at: int, offset: int) -> None:
        try:
            (sid,) = struct.unpack_from("<H", buf, at)
            name, at = _string(buf, at + 2)
            encoding, at = _string(buf, at)
            (n,) = struct.unpack_from("<I", buf, at)
        except (struct.error, UnicodeDecodeError):
            raise self.error("a schema record is corrupt", offset) from None
        self.schemas[sid] = (name, encoding, bytes(buf[at + 4:at + 4 + n]))

    def _chunk(self, offset: int, body: bytes, indexes: dict[int, bytes]) -> Chunk | None:
        """The chunk, checked and located; None (and a note) for one out of time order."""
        buf = self._decompress(offset, body)
        located = self._indexed(buf, indexes) if indexes else None
        if located is None:
            located = self._walk(buf, offset)
        for cid, (times, _, _) in located.items():
            self.counts[cid] = self.counts.get(cid, 0) + len(times)
        if not located:
            return Chunk(offset, buf, located)
        stated = struct.unpack_from("<QQ", body)             # its message start and end time
        found = (min(int(t[0]) for t, _, _ in located.values()),
                 max(int(t[-1]) for t, _, _ in located.values()))
        if self._index and self._index.get(offset) != stated and not self._moved:
            self._moved = True
            self.notes.append(f"{self.path}: byte {offset}: the summary's chunk index does "
                              f"not list this chunk at its times (chunks moved)")
        why = self._out_of_order(located)
        if why is None and stated != found:
            why = (f"its header states log times {stated[0] * 1e-9:.4f} .. "
                   f"{stated[1] * 1e-9:.4f} s, its messages {found[0] * 1e-9:.4f} .. "
                   f"{found[1] * 1e-9:.4f} s")
        if why is not None:
            n = sum(len(t) for t, _, _ in located.values())
            self.notes.append(f"{self.path}: byte {offset}: a chunk dropped, {why} (chunks "
                              f"out of order or repeated); its {n} messages are not read")
            return None
        self._last.update({cid: int(t[-1]) for cid, (t, _, _) in located.items()})
        return Chunk(offset, buf, located)

    def _out_of_order(self, located) -> str | None:
        """Why a chunk's messages do not follow those read before, per channel; None if
        they do."""
        for cid, (times, _, _) in located.items():
            topic = "/".join(("",) + self.topics.get(cid, ("?", "?")))
            if len(times) > 1 and (np.diff(times) <= 0).any():
                return f"{topic} goes back in time within it"
            if cid in self._last and times[0] <= self._last[cid]:
                return (f"{topic} starts at t = {times[0] * 1e-9:.4f} s, not after "
                        f"t = {self._last[cid] * 1e-9:.4f} s read before")
        return None

    def _note_once(self, text: str) -> None:
        if not any(n.endswith(text[-40:]) for n in self.notes):
            self.notes.append(f"{self.path}: {text}")

    def _decompress(self, offset: int, body: bytes) -> bytes:
        try:
            _, _, size, crc, n = struct.unpack_from("<QQQII", body)
            compression = body[32:32 + n].decode("ascii")
            (length,) = struct.unpack_from("<Q", body, 32 + n)
        except (struct.error, UnicodeDecodeError):
            raise self.error("a chunk header is corrupt", offset) from None
        data = body[40 + n:40 + n + length]
        if len(data) != length:
            raise self.error("a chunk header is corrupt", offset)
        if size > MAX_CHUNK:
            raise self.error(f"a chunk states {size} bytes uncompressed, more than marc "
                             f"writes ({MAX_CHUNK >> 20} MiB): not a log marc wrote", offset)
        if size > MAX_RATIO * max(length, 1):
            raise self.error(f"a chunk states {size} bytes uncompressed from {length} "
                             f"stored, a ratio beyond {MAX_RATIO} (a compression bomb, not a "
                             f"log marc wrote)", offset)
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
                buf = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
            elif compression == "":
                buf = data
            else:
                raise self.error(f"unknown chunk compression {compression!r}", offset)
        except ImportError as exc:
            raise self.error(f"{compression} chunks need the {exc.name} module", offset) from None
        except RunFileError:
            raise
        except Exception as exc:                  # zstd and lz4 raise their own error types
            raise self.error(f"a chunk does not decompress ({exc}): the file is corrupt",
                              offset) from None
        if len(buf) != size or (crc and zlib.crc32(buf) != crc):
            raise self.error("a chunk fails its CRC: the file is corrupt", offset)
        return buf

    def _indexed(self, buf: bytes, indexes: dict[int, bytes]):
        """Messages located through the chunk's message indexes; None if they do not check
        out against the records (then the chunk is walked)."""
        if (any(c not in self.topics for c in indexes)      # first seen here: walk it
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
                if op not in _IN_CHUNK or op == _MESSAGE and length < _MESSAGE_HEADER - 9:
                    raise self.error(f"record {op:#04x} of {length} bytes inside a chunk, at "
                                     f"byte {pos} of its {n}: the file is corrupt", offset)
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
            raise self.error("a record inside a chunk is cut: the file is corrupt", offset) \
                from None
        if pos != n or any(c not in self.topics for c in found):
            raise self.error("the records inside a chunk do not add up: the file is corrupt",
                              offset)
        return {c: (np.array(t, dtype=np.int64), np.array(s, dtype=np.int64),
                    np.array(e, dtype=np.int64)) for c, (t, s, e) in found.items()}


def _string(buf: bytes, at: int) -> tuple[str, int]:
    """An MCAP string (uint32 length, UTF-8) at ``at``, and the offset after it."""
    (n,) = struct.unpack_from("<I", buf, at)
    text = bytes(buf[at + 4:at + 4 + n])
    if len(text) != n:
        raise struct.error("string past the end of the record")
    return text.decode("utf-8"), at + 4 + n
