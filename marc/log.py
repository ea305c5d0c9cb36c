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
========================  ====================================================

Every chunk the scheduler hands over (0.1 s of simulated time) is closed as an MCAP chunk
and flushed to the file, so a run that dies keeps everything up to its last chunk; the
reader falls back to streaming when the file has no footer or summary.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer

__all__ = ["GROUPS", "ESTIMATOR_GROUPS", "DIFFERENCE_FIELDS", "McapLog", "read_log"]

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

    def write(self, controller: str, k0: int, chunk: dict[str, np.ndarray]) -> None:
        """Write ticks ``k0 ..`` of one controller and flush them to the file."""
        n = len(chunk["theta1"])
        cols = dict(chunk, error=chunk["theta_d"] - chunk["theta1"],
                    twist=chunk["theta2"] - chunk["theta1"])
        stamps = [round(k * self.Tu * 1e9) for k in range(k0, k0 + n)]
        for group, fields in GROUPS.items():
            channel = self._channel(controller, group)
            for seq, (stamp, data) in enumerate(zip(stamps, _rows(fields, [cols[f] for f in fields]))):
                self._writer.add_message(channel, log_time=stamp, data=data, publish_time=stamp,
                                         sequence=k0 + seq)
        if "theta1_substeps" in chunk:
            channel = self._channel(controller, "substeps")
            for seq, (stamp, row) in enumerate(zip(stamps, chunk["theta1_substeps"].tolist())):
                self._writer.add_message(channel, log_time=stamp, publish_time=stamp,
                                         sequence=k0 + seq,
                                         data=json.dumps({"theta1": row}).encode())
        records = chunk.get("estimator") or []
        if records:
            table = np.array(records, dtype=float)      # k, J, D, U[, Fc], kappa, gate, updated
            stamps = [round(k * self.Tu * 1e9) for k in table[:, 0].astype(int).tolist()]
            n_est = table.shape[1] - 4
            est_fields = ("J", "D", "U", "Fc")[:n_est]
            for group, fields, columns in (("estimates", est_fields, range(1, 1 + n_est)),
                                           ("pe", ESTIMATOR_GROUPS["pe"], range(1 + n_est, 4 + n_est))):
                channel = self._channel(controller, group)
                rows = _rows(fields, [table[:, c] for c in columns])
                for k, stamp, data in zip(table[:, 0].astype(int).tolist(), stamps, rows):
                    self._writer.add_message(channel, log_time=stamp, data=data,
                                             publish_time=stamp, sequence=k)
        self._writer.flush()

    def write_difference(self, controller: str, columns: dict[str, np.ndarray]) -> None:
        """Write a bench-minus-ideal trace (:data:`DIFFERENCE_FIELDS`) from tick 0."""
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


_TRUNCATED = (McapError, EOFError, ValueError, struct.error)
"""What mcap's readers raise on a file cut short (no footer, or a partial record)."""


def read_log(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Read a marc MCAP log into arrays, also one cut short by a crash.

    A complete file is read with the indexed reader; a file without footer (a killed run)
    is streamed up to its last complete record.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.

    Returns
    -------
    dict
        ``{controller: {field: ndarray}}``: ``t`` [s] and the per-tick fields of
        :data:`GROUPS`, truncated to the ticks every group has; ``theta1_substeps``, shape
        (n, substeps), when recorded; for adaptive controllers also ``t_estimator`` [s] and
        the fields of :data:`ESTIMATOR_GROUPS`.
    """
    records: dict[str, dict[str, list]] = {}

    estimator: dict[str, dict[str, list]] = {}
    substeps: dict[str, list[list[float]]] = {}

    def take(channel, message) -> None:
        _, controller, group = channel.topic.split("/", 2)
        if group in GROUPS:
            rec, fields = records.setdefault(controller, {}), GROUPS[group]
        elif group == "substeps":
            substeps.setdefault(controller, []).append(json.loads(message.data)["theta1"])
            return
        elif group in ESTIMATOR_GROUPS:
            rec, fields = estimator.setdefault(controller, {}), ESTIMATOR_GROUPS[group]
        else:
            return
        rec.setdefault(f"t_{group}", []).append(message.log_time * 1e-9)
        values = json.loads(message.data)
        for f in (*fields, "Fc") if "Fc" in values else fields:
            v = values.get(f)                     # None: null, or a field older logs lack
            rec.setdefault(f, []).append(math.nan if v is None else v)

    with open(path, "rb") as stream:
        try:
            reader = make_reader(stream)
            summary = reader.get_summary()
        except _TRUNCATED:
            summary = None
        if summary is not None and summary.chunk_indexes:
            for _, channel, message in reader.iter_messages(log_time_order=False):
                take(channel, message)
        else:
            stream.seek(0)
            try:
                for _, channel, message in NonSeekingReader(stream).iter_messages(
                        log_time_order=False):
                    take(channel, message)
            except _TRUNCATED:
                pass                                  # truncated tail: keep what was read
    out: dict[str, dict[str, np.ndarray]] = {}
    for controller, rec in records.items():
        n = min(len(rec.get(f"t_{g}", [])) for g in GROUPS)
        arrays = {"t": np.asarray(rec["t_reference"][:n])}
        for fields in GROUPS.values():
            for f in fields:
                arrays[f] = np.asarray(rec[f][:n], dtype=float)
        if np.isnan(arrays["twist"]).all():        # a log written before the coupling fields
            arrays["twist"] = arrays["theta2"] - arrays["theta1"]
        if substeps.get(controller):
            arrays["theta1_substeps"] = np.asarray(substeps[controller][:n], dtype=float)
        rec = estimator.get(controller)
        if rec:
            m = min(len(rec.get(f"t_{g}", [])) for g in ESTIMATOR_GROUPS)
            arrays["t_estimator"] = np.asarray(rec["t_estimates"][:m])
            for fields in (*ESTIMATOR_GROUPS.values(), ("Fc",)):
                for f in fields:
                    if f in rec:
                        arrays[f] = np.asarray(rec[f][:m], dtype=float)
        out[controller] = arrays
    return out
