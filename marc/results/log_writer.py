"""The MCAP run log's writer: a publish-only sink of the loop (:mod:`marc.results.log_format`
says what it writes).

One file per run, written by the Foxglove SDK (``foxglove-sdk``). Every chunk the scheduler
hands over is closed as an MCAP chunk and flushed to the file, so a run that dies keeps
everything up to its last chunk. ``summary.json``'s metrics are computed in the loop from
the unrounded signals, not from the log.
"""

from __future__ import annotations

import errno
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from google.protobuf import descriptor_pb2

from marc.results.log_format import (DIFFERENCE_FIELDS, MESSAGES, TIME, UNITS, descriptor, rounded,
                                     substep_field, varint)
from marc.sim.chunks import Chunk
from marc.sim.scheduler import chunk_ticks_for

__all__ = ["McapLog"]

_T = descriptor_pb2.FieldDescriptorProto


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
            parts += [varint(number << 3 | 2), varint(len(data)), data]
        return b"".join(parts)


class McapLog:
    """Write a run's signals to an MCAP file; a :class:`marc.sim.chunks.Sink`.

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
                name, doubles, bools = MESSAGES[kind]
            declared = ([(TIME, _T.TYPE_DOUBLE)] + [(f, _T.TYPE_DOUBLE) for f in doubles]
                        + [(f, _T.TYPE_BOOL) for f in bools]
                        + [(f, _T.TYPE_DOUBLE) for f in extra])
            units = {f: f"{UNITS[f][1]} [{UNITS[f][0]}]" for f, _ in declared if f in UNITS}
            units[TIME] = ("simulated time of each tick [ns] (the message's log time is its "
                           "first)" if kind != "estimator" else
                           "simulated time of each estimator call [ns]")
            for i, f in enumerate(extra, start=1):
                units[f] = (f"true angle of motor 1 after physics substep {i} of the tick "
                            f"[rad]")
            if kind == "bench_minus_ideal":
                units.update({f: f"bench minus ideal: {units[f]}" for f in DIFFERENCE_FIELDS})
            schema = foxglove.Schema(name=f"marc.{name}", encoding="protobuf",
                                     data=descriptor(name, declared, units))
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
        chunk : marc.sim.chunks.Chunk
            Its next ticks.
        """
        sub = chunk.theta1_substeps
        # One field per substep: the last one repeats theta1 of the next tick, which zstd
        # finds as one match; each plots against t_ns in Foxglove.
        extra = [substep_field(j + 1) for j in range(sub.shape[1])] if sub is not None else []
        signals = MESSAGES["ticks"][1]
        derived = {"error": chunk.theta_d - chunk.theta1, "twist": chunk.theta2 - chunk.theta1}
        table = np.empty((len(signals) + len(extra), len(chunk)))
        for i, f in enumerate(signals):
            table[i] = derived[f] if f in derived else getattr(chunk, f)
        if sub is not None:
            table[len(signals):] = sub.T
        names = signals + tuple(extra)
        cols = dict(zip(names, rounded(table)))            # the whole chunk rounded at once
        self._publish(self._channel(controller, "ticks", extra), chunk.t, cols)
        if chunk.signals:
            self._publish(self._channel(controller, "signals", own=tuple(chunk.signals)),
                          chunk.t, chunk.signals)
        events = chunk.estimator
        if events:
            records = [e.record for e in events]
            columns = {f: np.array([getattr(r, f) for r in records], dtype=float)
                       for f in ("J", "D", "U", "kappa", "gate", "updated")}
            columns = {f: v if f in ("gate", "updated") else rounded(v)
                       for f, v in columns.items()}
            fc = [math.nan if r.Fc is None else r.Fc for r in records]
            columns["Fc"] = rounded(np.array(fc)) if any(r.Fc is not None for r in records) \
                else np.zeros(0)                            # NaN: a record without Fc
            self._publish(self._channel(controller, "estimator"),
                          np.array([e.t for e in events]), columns)
        self._sdk(self._writer.flush)

    def write_difference(self, controller: str, columns: dict[str, np.ndarray],
                         chunk_ticks: int | None = None) -> None:
        """Write a bench-minus-ideal trace (:data:`DIFFERENCE_FIELDS`) from tick 0.

        Parameters
        ----------
        controller : str
            Controller name (the topic's first part).
        columns : dict of str to ndarray
            Each of :data:`DIFFERENCE_FIELDS`, one value per tick.
        chunk_ticks : int, optional
            Ticks per message (default: at most 0.1 s of them, as the run's chunks).
        """
        n = len(columns[DIFFERENCE_FIELDS[0]])
        chunk_ticks = chunk_ticks or chunk_ticks_for(self.Tu)
        channel = self._channel(controller, "bench_minus_ideal")
        for k0 in range(0, n, chunk_ticks):
            part = slice(k0, k0 + chunk_ticks)
            self._publish(channel, self.Tu * np.arange(k0, min(n, k0 + chunk_ticks)),
                          {f: rounded(columns[f][part]) for f in DIFFERENCE_FIELDS})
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
