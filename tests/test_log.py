"""MCAP logs: channels and schemas, decoding as Foxglove decodes them, the logs of marc 0.3,
and readability after a crash or a truncation."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory

from conftest import REPO, make, make_scenario, marc_main, run, simulate_scenario
from marc.control import PidController
from marc.results import McapLog, read_log
from marc.results.log_format import TICK_FIELDS
from marc.sim.scheduler import simulate
from marc.sim.trajectory import SCurve

OLD_RUN = REPO / "tests" / "data" / "run_v0.3.0"
"""A run written by marc 0.3.0 (JSON messages, a channel per group): PID, adaptive
Algorithm II with friction estimation and a user controller with two signals, 0.04 s."""
TICK_RUN = REPO / "tests" / "data" / "run_tick_protobuf"
"""The same run written in the protobuf format of a message per tick (commit 43cf66d)."""


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = make_scenario(duration=0.4, controllers=[{"name": "A"}, {"name": "B", "pole": 40.0}])
    return out, run(sc, out).to_json()


def test_channels_schemas_and_time_stamps(logged_run):
    """One protobuf channel per controller, a message per 0.1 s chunk stamped with the
    simulated time of its first tick, every tick's time in it; every schema field has its
    unit; message indexes (for Foxglove's indexed reader)."""
    out, summary = logged_run
    with open(out / "run.mcap", "rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        assert sorted(c.topic for c in s.channels.values()) == ["/A/ticks", "/B/ticks"]
        for ch in s.channels.values():
            assert ch.message_encoding == "protobuf"
            schema = s.schemas[ch.schema_id]
            assert (schema.name, schema.encoding) == ("marc.Ticks", "protobuf")
            file, = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
            fields = [f.name for f in file.message_type[0].field]
            assert fields == ["t_ns", *TICK_FIELDS,
                              *(f"theta1_substep_{j}" for j in (1, 2, 3, 4))]
            assert all(f.label == f.LABEL_REPEATED for f in file.message_type[0].field)
            comments = [loc.leading_comments for loc in file.source_code_info.location]
            assert len(comments) == len(fields) and all("[" in c for c in comments)   # units
        substeps = read_log(out / "run.mcap")["A"]["theta1_substeps"]
        assert substeps.shape == (1000, 4)
        assert summary["ticks"] == 1000
        assert set(s.statistics.channel_message_counts.values()) == {4}      # 4 x 250 ticks
        assert all(c.message_index_offsets for c in s.chunk_indexes)
        stamps = [m.log_time for _, ch, m in reader.iter_messages(topics=["/A/ticks"])]
    assert stamps == [0, 100_000_000, 200_000_000, 300_000_000]     # simulated time [ns]
    ticks = _decoded(out / "run.mcap")["/A/ticks"]
    assert ticks["t_ns"].tolist() == [round(k * 4e-4 * 1e9) for k in range(1000)]


def test_reader_returns_signals_that_reproduce_the_summary(logged_run):
    """21 significant bits: the logged error gives the summary's RMSD and maximum to
    2**-21 = 4.8e-7, the logged angles (at most pi/2) the error to their rounding,
    2 * pi/2 * 2**-21 = 1.5e-6 rad."""
    out, summary = logged_run
    log = read_log(out / "run.mcap")
    for name in ("A", "B"):
        e = log[name]["error"]
        assert np.sqrt(np.mean(e**2)) == pytest.approx(summary["controllers"][name]["rmsd"],
                                                       rel=4.8e-7)
        assert np.max(np.abs(e)) == pytest.approx(summary["controllers"][name]["max_abs_error"],
                                                  rel=4.8e-7)
        assert np.allclose(log[name]["theta_d"] - log[name]["theta1"], e, rtol=0, atol=1.5e-6)


def test_values_are_rounded_to_21_significant_bits():
    """Against an independent rounding (frexp, an integer mantissa of 21 bits): the nearest
    value, its low 32 bits zero; NaN and infinities kept; 0 below 2**-50
    (roundoff)."""
    from marc.results.log_format import FLOOR, SIGNIFICANT_BITS
    from marc.results.log_format import rounded as _rounded
    rng = np.random.default_rng(5)
    x = rng.standard_normal(20000) * 10.0 ** rng.integers(-12, 6, 20000)
    got = _rounded(x)
    for v, r in zip(x[:2000], got[:2000]):
        m, e = math.frexp(v)
        assert r == (math.ldexp(round(m * 2**SIGNIFICANT_BITS), e - SIGNIFICANT_BITS)
                     if abs(v) >= 2.0**-50 else 0.0)
    assert (got.view(np.uint64) & np.uint64(0xFFFFFFFF) == 0).all()
    kept = np.abs(x) >= FLOOR
    assert 0 < (~kept).sum() < 100 and (got[~kept] == 0).all()
    assert (np.abs(got - x)[kept] <= np.abs(x[kept]) * 2.0**-SIGNIFICANT_BITS).all()
    special = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1.0, 1e-15, 3e-17, -5e-324])
    out = _rounded(special)
    assert _rounded(np.array([1.7976931348623157e308]))[0] == 1.7976931348623157e308
    assert np.isnan(out[0]) and out[1:3].tolist() == [np.inf, -np.inf]
    assert out[3:7].tolist() == [0.0, 0.0, 1.0, _rounded(np.array([1e-15]))[0]] and out[6] > 0
    assert out[7:].tolist() == [0.0, 0.0] and FLOOR == 2.0**-50


def test_a_log_is_at_most_100_kB_per_simulated_second(tmp_path):
    """Issue 14's target on its hardest case: adaptive Algorithm II on the default bench,
    4 substeps recorded, every signal, at full tick rate (the default 4 s)."""
    sc = make_scenario(controllers=[{"name": "IIa", "kind": "marc", "algorithm": 2,
                                     "adaptive": True}])
    run(sc, tmp_path / "r")
    size = (tmp_path / "r" / "run.mcap").stat().st_size
    assert sc.analysis.record_substeps and sc.plant.substeps == 4
    assert size / sc.duration <= 100e3, size


def test_truncated_file_reads_up_to_the_last_complete_chunk(logged_run, tmp_path):
    """No footer, no summary: the seeking reader fails, marc's reader streams the prefix."""
    out, _ = logged_run
    data = (out / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    start, length = _chunks(out / "run.mcap")[6]              # B's third of four chunks
    cut.write_bytes(data[: start + length // 2])
    with open(cut, "rb") as f, pytest.raises((McapError, EOFError, ValueError, struct.error)):
        make_reader(f).get_summary()
    log = read_log(cut)
    assert len(log["A"]["t"]) == 1000                        # A ran first, B was cut
    t = log["B"]["t"]
    assert len(t) == 500                                     # whole 0.1 s chunks
    assert np.allclose(np.diff(t), 4e-4)


@pytest.mark.slow
def test_sigkilled_run_leaves_a_readable_log(tmp_path):
    """A run killed with SIGKILL half way: its staged folder (``.NAME.partial-*`` beside the
    run folder, which is never created) keeps a log that marc's reader and mcap's
    non-seeking reader both read up to the chunks flushed before the kill."""
    out = tmp_path / "killed"
    scenario = tmp_path / "long.yaml"
    scenario.write_text("name: long\nduration: 120\ncontrollers: [{name: PID}]\n")
    proc = subprocess.Popen([sys.executable, "-m", "marc", "run", str(scenario), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60

    def partial_log():
        found = list(tmp_path.glob(".killed.partial-*/run.mcap"))
        return found[0] if found else None

    while time.monotonic() < deadline and (partial_log() is None
                                           or partial_log().stat().st_size < 100_000):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists()
    path = partial_log()
    assert not (path.parent / "summary.json").exists()
    log = read_log(path)
    n = len(log["PID"]["t"])
    assert n >= 250 and np.all(np.isfinite(log["PID"]["theta1"]))
    count = 0
    with open(path, "rb") as f:
        try:
            for _ in NonSeekingReader(f).iter_messages(log_time_order=False):
                count += 1
        except Exception:                       # the cut-off record at the end
            pass
    assert count * 250 >= n                     # a message per 0.1 s chunk


def _messages(path) -> dict:
    """Every message decoded from its channel's schema alone, as Foxglove does (protobuf
    message classes built from the FileDescriptorSet; JSON parsed): topic -> (log times [ns],
    messages as dicts of field -> value, a list for a repeated field)."""
    out: dict = {}
    factory = DecoderFactory()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                row = json.loads(message.data)
            else:                       # every field, defaults too; an optional one if set
                decoded = factory.decoder_for(channel.message_encoding, schema)(message.data)
                row = {f.name: list(getattr(decoded, f.name)) if f.is_repeated
                       else getattr(decoded, f.name) for f in decoded.DESCRIPTOR.fields
                       if not f.has_presence or f.is_repeated or decoded.HasField(f.name)}
            times, rows = out.setdefault(channel.topic, ([], []))
            times.append(message.log_time)
            rows.append(row)
    return out


def _decoded(path) -> dict:
    """The messages of a log in marc's format (a packed array per field, a message per
    chunk), decoded by protobuf from the schemas alone: topic -> field -> the arrays of all
    its messages joined, and ``log_time`` -> each message's log time [ns]."""
    out = {}
    for topic, (times, rows) in _messages(path).items():
        fields = {f: np.concatenate([np.asarray(r[f], dtype=float) for r in rows])
                  for f in rows[0]}
        assert all(len(r[f]) == len(r["t_ns"]) or f == "Fc" for r in rows for f in r), topic
        out[topic] = {"log_time": np.array(times), **fields}
    return out


class _Logged(PidController):
    """PID with two signals of its own (one an integer count), for the signals channel."""

    signals = ("last_error", "calls")

    def reset(self, context):
        super().reset(context)
        self.last_error, self.calls = 0.0, 0

    def update(self, obs):
        self.last_error, self.calls = obs.theta_d - obs.y, self.calls + 1
        return super().update(obs)


@pytest.fixture(scope="module")
def every_channel(tmp_path_factory):
    """A log with every channel kind: ticks with substeps, an adaptive controller's
    estimator with friction estimation, a controller's own signals; and read_log of it."""
    path = tmp_path_factory.mktemp("every") / "run.mcap"
    sc = make_scenario(duration=0.3, plant={"coulomb": 0.006},
                       controllers=[{"name": "IIa", "kind": "marc", "algorithm": 2,
                                     "adaptive": True, "friction": True}])
    plant = make(sc.plant, sc.timing.Tu, sc.seed)
    with McapLog(path, sc.timing.Tu) as log:
        simulate_scenario(sc, plant, sinks=(log,), record_substeps=True)
        simulate(plant, _Logged(), SCurve.from_config(sc.trajectory), sc.rates, sc.n_ticks,
                 (log,), name="Mine", record_substeps=True)
    return path, read_log(path)


def test_the_schemas_describe_the_messages_as_foxglove_decodes_them(every_channel):
    """Decoded from nothing but each channel's schema (protobuf's own parser, as Foxglove
    builds message types from the FileDescriptorSet), every message of every channel has
    every field marc writes, one value per tick, and the values read_log returns; each
    message's log time is the time of its first tick."""
    path, log = every_channel
    ref = _decoded(path)
    assert sorted(ref) == ["/IIa/estimator", "/IIa/ticks", "/Mine/signals", "/Mine/ticks"]
    for name in ("IIa", "Mine"):
        ticks = ref[f"/{name}/ticks"]
        assert np.array_equal(log[name]["t"], ticks["t_ns"] * 1e-9)
        assert ticks["t_ns"].tolist() == [round(k * 4e-4 * 1e9) for k in range(750)]
        assert ticks["log_time"].tolist() == [0, 100_000_000, 200_000_000]
        for f in TICK_FIELDS:                                  # zeros and NaN written too
            assert np.array_equal(log[name][f], ticks[f], equal_nan=True), f
        substeps = np.stack([ticks[f"theta1_substep_{j}"] for j in (1, 2, 3, 4)], axis=1)
        assert np.array_equal(log[name]["theta1_substeps"], substeps)
        assert np.array_equal(substeps[:-1, -1], log[name]["theta1"][1:])   # zstd's match
    assert np.isnan(log["Mine"]["u_ff"]).all() and np.isfinite(log["IIa"]["u_ff"]).all()
    est = ref["/IIa/estimator"]
    assert np.array_equal(log["IIa"]["t_estimator"], est["t_ns"] * 1e-9)
    for f in ("J", "D", "U", "Fc", "kappa", "gate", "updated"):
        assert np.array_equal(log["IIa"][f], est[f]), f
    assert set(est["gate"]) <= {0.0, 1.0} and len(est["t_ns"]) == 75
    own = ref["/Mine/signals"]
    for f in ("last_error", "calls"):                    # unrounded: exact
        assert np.array_equal(log["Mine"][f"signals.{f}"], own[f]), f
    assert np.array_equal(log["Mine"]["signals.calls"], np.arange(1, 751))
    assert np.allclose(log["Mine"]["signals.last_error"],
                       log["Mine"]["theta_d"] - log["Mine"]["y"], rtol=0, atol=1.5e-6)


class _Named(PidController):
    """PID with signals named like the reader's own keys, given as a generator, and an
    estimator whose records carry Fc only from t = 0.1 s on."""

    def reset(self, context):
        super().reset(context)
        self.signals = (n for n in ("t", "theta1_substep_x", "theta1_substep_2"))
        self.t = self.theta1_substep_x = self.theta1_substep_2 = 0.0

    def update(self, obs):
        self.t, self.theta1_substep_x, self.theta1_substep_2 = obs.t, 1.0, 2.0
        return super().update(obs)

    def estimate(self, obs):
        from marc.control import EstimatorRecord
        return EstimatorRecord(1.0, 2.0, 3.0, 0.5, True, True,
                               Fc=obs.t if obs.t >= 0.1 else None)


def test_signals_named_as_the_readers_keys_and_a_late_fc_read_back(tmp_path):
    """Signals t and theta1_substep_* are the controller's own, not times or substeps; Fc
    absent from the first chunk's records reads as NaN there, aligned with t_estimator."""
    sc = make_scenario(duration=0.3)
    plant = make(sc.plant, sc.timing.Tu, sc.seed)
    with McapLog(tmp_path / "run.mcap", sc.timing.Tu) as log:
        simulate(plant, _Named(), SCurve.from_config(sc.trajectory), sc.rates, sc.n_ticks,
                 (log,), name="N", record_substeps=True)
    got = read_log(tmp_path / "run.mcap")["N"]
    assert np.allclose(got["signals.t"], got["t"], rtol=0, atol=1e-12)
    assert (got["signals.theta1_substep_x"] == 1.0).all()
    assert (got["signals.theta1_substep_2"] == 2.0).all()
    assert got["theta1_substeps"].shape == (750, 4)
    t, fc = got["t_estimator"], got["Fc"]
    assert len(fc) == len(t) == 75
    assert np.isnan(fc[t < 0.1 - 1e-9]).all()
    assert np.allclose(fc[t >= 0.1], t[t >= 0.1], rtol=5e-7)


def test_reader_reads_only_the_fields_and_ticks_asked_for(logged_run):
    out, _ = logged_run
    full = read_log(out / "run.mcap")
    some = read_log(out / "run.mcap", {"ticks": ("error", "theta_d", "omega_d", "alpha_d")},
                    pick=lambda controller, channel, t: (np.arange(len(t)) % 10) == 0)
    assert set(some["A"]) == {"t", "error", "theta_d", "omega_d", "alpha_d"}
    for f in ("t", "error", "theta_d"):
        assert np.array_equal(some["A"][f], full["A"][f][::10])


@pytest.fixture(scope="module")
def adaptive_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("adaptive")
    run(make_scenario(duration=0.3, controllers=[{"name": "PID"},
                                                 {"name": "Ia", "kind": "marc",
                                                  "adaptive": True}]), out)
    return out / "run.mcap"


def _chunks(path) -> list[tuple[int, int]]:
    """(start, length) of every chunk record, from mcap's summary."""
    with open(path, "rb") as f:
        return [(c.chunk_start_offset, c.chunk_length)
                for c in make_reader(f).get_summary().chunk_indexes]


def test_a_flipped_bit_is_reported_or_harmless(adaptive_log, tmp_path):
    """One bit flipped at 120 places across a finished log (every record type): the
    reader returns exactly the original signals or raises RunFileError, never anything
    else; a flip inside any chunk's data is always reported."""
    from marc.results import RunFileError
    data = adaptive_log.read_bytes()
    original = read_log(adaptive_log)
    chunks = _chunks(adaptive_log)
    rng = np.random.default_rng(11)
    inside = [int(rng.integers(s + 60, s + n)) for s, n in chunks]     # compressed data
    places = sorted(set(inside) | {int(p) for p in rng.integers(0, len(data), 120 - len(inside))})
    path = tmp_path / "flipped.mcap"
    reported = 0
    for place in places:
        bad = bytearray(data)
        bad[place] ^= 1 << int(rng.integers(0, 8))
        path.write_bytes(bad)
        try:
            log = read_log(path)
        except RunFileError as exc:
            assert str(exc).startswith(f"{path}: ")
            reported += 1
            continue
        assert place not in inside, f"a flip at byte {place} in a chunk went unnoticed"
        assert log.keys() == original.keys()
        for c in log:
            assert log[c].keys() == original[c].keys()
            for f in log[c]:
                assert np.array_equal(log[c][f], original[c][f], equal_nan=True), (place, c, f)
    assert reported >= len(inside)


def test_a_message_index_offset_beyond_int64_is_not_followed(adaptive_log, tmp_path):
    """The top bit of a message-index offset flipped (the index has no CRC): the reader
    walks the chunk instead and reads the log exactly, no IndexError."""
    data = bytearray(adaptive_log.read_bytes())
    start, length = _chunks(adaptive_log)[-1]              # Ia's: ticks and estimator
    first = start + length                     # the message indexes follow the chunk
    second = first + 9 + struct.unpack_from("<Q", data, first + 1)[0]
    assert data[first] == data[second] == 0x07  # the estimator's message, after the ticks'
    data[second + 9 + 2 + 4 + 8 + 7] ^= 0x80   # opcode, length, channel, size, log time
    path = tmp_path / "flipped.mcap"
    path.write_bytes(data)
    original, log = read_log(adaptive_log), read_log(path)
    assert all(np.array_equal(log[c][f], original[c][f], equal_nan=True)
               for c in original for f in original[c])


def test_a_finished_log_that_lost_a_chunk_is_corrupt(adaptive_log, tmp_path):
    """A chunk record turned into an unknown record (which readers skip, per the spec):
    the message counts no longer match the summary's, and the reader says so."""
    from marc.results import RunFileError
    data = bytearray(adaptive_log.read_bytes())
    start, _ = _chunks(adaptive_log)[2]
    assert data[start] == 0x06
    data[start] = 0x80
    path = tmp_path / "lost.mcap"
    path.write_bytes(data)
    with pytest.raises(RunFileError, match=r"has \d+ messages where the summary counts \d+"):
        read_log(path)


@pytest.mark.parametrize("content, cause", [
    (b"", "empty file"),
    (b"PK\x03\x04 a zip file", "not an MCAP file"),
    (b"\x89MCAP0\r\n\x01\x0c\x00", "before its first complete chunk"),
])
def test_files_that_are_not_logs(tmp_path, content, cause):
    from marc.results import RunFileError
    path = tmp_path / "run.mcap"
    path.write_bytes(content)
    with pytest.raises(RunFileError, match=cause):
        read_log(path)


def test_a_log_written_before_the_coupling_fields_reads(tmp_path):
    """Logs from marc 0.1 have measurement = (y, theta1, theta2, error): the reader derives
    the twist and leaves the coupling torque out."""
    import json as _json

    from mcap.writer import Writer
    path = tmp_path / "old.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="marc")
        schema = w.register_schema("marc.x", "jsonschema", b"{}")
        channels = {g: w.register_channel(f"/PID/{g}", "json", schema)
                    for g in ("reference", "measurement", "command")}
        for k in range(300):
            t = round(k * 4e-4 * 1e9)
            rows = {"reference": {"theta_d": 0.1 * k, "omega_d": 0.0, "alpha_d": 0.0},
                    "measurement": {"y": 0.1 * k, "theta1": 0.1 * k, "theta2": 0.1 * k + 1e-6,
                                    "error": 0.0},
                    "command": {"u": 0.0, "u_ff": 0.0, "u_fb": 0.0}}
            for g, ch in channels.items():
                w.add_message(ch, log_time=t, publish_time=t, data=_json.dumps(rows[g]).encode())
        w.finish()
    log = read_log(path)["PID"]
    assert len(log["t"]) == 300
    assert np.allclose(log["twist"], 1e-6, atol=1e-12)
    assert "coupling_torque" not in log or np.isnan(log["coupling_torque"]).all()


OLD_TICK_GROUPS = {"reference": ("theta_d", "omega_d", "alpha_d"),
                   "measurement": ("y", "theta1", "theta2", "error", "twist", "coupling_torque"),
                   "command": ("u", "u_ff", "u_fb")}
"""The per-tick channels of marc 0.3.0's JSON logs and their fields."""

OLD_ESTIMATOR_GROUPS = {"estimates": ("J", "D", "U"), "pe": ("kappa", "gate", "updated")}
"""Its estimator channels."""


def test_a_log_of_marc_0_3_reads_as_before():
    """A run logged by marc 0.3.0 (JSON, a channel per group): read_log returns exactly what
    mcap's reader decodes, every field of every channel, and checks it against the summary."""
    from marc.results import LogReader
    path = OLD_RUN / "run.mcap"
    log, ref = read_log(path), _messages(path)
    assert sorted(log) == ["IIa", "Mine", "PID"]
    for name in log:
        for group, fields in OLD_TICK_GROUPS.items():
            times, rows = ref[f"/{name}/{group}"]
            assert np.array_equal(log[name]["t"], np.array(times) * 1e-9)
            for f in fields:
                assert np.array_equal(log[name][f], [math.nan if r[f] is None else r[f]
                                                     for r in rows], equal_nan=True), (name, f)
        assert np.array_equal(log[name]["theta1_substeps"],
                              [r["theta1"] for r in ref[f"/{name}/substeps"][1]])
    for group, fields in OLD_ESTIMATOR_GROUPS.items():
        times, rows = ref[f"/IIa/{group}"]
        assert np.array_equal(log["IIa"]["t_estimator"], np.array(times) * 1e-9)
        for f in fields + (("Fc",) if group == "estimates" else ()):
            assert np.array_equal(log["IIa"][f], [r[f] for r in rows]), f
    for f in ("e", "de"):
        assert np.array_equal(log["Mine"][f"signals.{f}"],
                              [r[f] for r in ref["/Mine/signals"][1]])
    reader = LogReader(path)
    assert sum(1 for _ in reader.batches()) > 0 and reader.complete


def test_a_log_of_a_message_per_tick_reads_as_before():
    """A run logged in the protobuf format of a message per tick (single precision, commit
    43cf66d): read_log returns exactly what protobuf decodes from the schemas, every field of
    every message, and reads it as it did when it was written."""
    from marc.results import LogReader
    path = TICK_RUN / "run.mcap"
    log, ref = read_log(path), _messages(path)
    assert sorted(ref) == ["/IIa/estimator", "/IIa/tick", "/Mine/signals", "/Mine/tick",
                           "/PID/tick"]
    for name in log:
        times, rows = ref[f"/{name}/tick"]
        assert np.array_equal(log[name]["t"], np.array(times) * 1e-9) and len(times) == 100
        for f in set(TICK_FIELDS) - {"disturbance"}:          # disturbances came in 0.5
            assert np.array_equal(log[name][f], [r[f] for r in rows], equal_nan=True), f
        assert "disturbance" not in log[name]
        assert np.array_equal(log[name]["theta1_substeps"], [r["theta1_substeps"] for r in rows])
    times, rows = ref["/IIa/estimator"]
    assert np.array_equal(log["IIa"]["t_estimator"], np.array(times) * 1e-9)
    for f in ("J", "D", "U", "Fc", "kappa", "gate", "updated"):
        assert np.array_equal(log["IIa"][f], [float(r[f]) for r in rows]), f
    for f in ("e", "de"):
        assert np.array_equal(log["Mine"][f"signals.{f}"],
                              [r[f] for r in ref["/Mine/signals"][1]])
    reader = LogReader(path)
    assert sum(1 for _ in reader.batches()) > 0 and reader.complete


@pytest.mark.slow
@pytest.mark.parametrize("folder", [OLD_RUN, TICK_RUN], ids=["json", "tick"])
def test_plot_and_view_read_runs_in_earlier_formats(folder):
    """`marc plot` and `marc view --html` on the run folders of marc 0.3.0 and of a message
    per tick (copied outside pytest's folders: their summaries are of their time, not the
    schema's of today)."""
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        shutil.copytree(folder, old)
        r = marc_main("plot", old)
        assert r.returncode == 0, r.stderr
        assert {"errors.png", "estimates.png", "pe.png"} <= {p.name for p in old.iterdir()}
        r = marc_main("view", old, "--html", Path(tmp) / "old.html")
        assert r.returncode == 0, r.stderr
        assert (Path(tmp) / "old.html").stat().st_size > 10_000


def _schema_of(path, topic):
    """(name, FileDescriptorSet bytes, message class) of a topic's schema in a log."""
    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    schema = next(s.schemas[c.schema_id] for c in s.channels.values() if c.topic == topic)
    file, = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file)
    return schema.name, schema.data, message_factory.GetMessageClass(
        pool.FindMessageTypeByName(schema.name))


def _write_log(path, topic, schema, messages):
    from mcap.writer import Writer
    name, data, _ = schema
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="other")
        channel = w.register_channel(topic, "protobuf", w.register_schema(name, "protobuf", data))
        for k, msg in enumerate(messages):
            w.add_message(channel, log_time=k * 400_000, publish_time=k * 400_000,
                          data=msg.SerializeToString())
        w.finish()


def test_protobuf_logs_in_another_layout_are_refused(tmp_path, logged_run):
    """Messages of marc's schemas that marc does not write are refused, naming the channel:
    a message per tick encoded by protobuf itself (which leaves zeros out), and a message
    of a chunk whose arrays differ in length."""
    from marc.results import RunFileError
    tick = _schema_of(TICK_RUN / "run.mcap", "/PID/tick")
    _write_log(tmp_path / "a.mcap", "/PID/tick", tick,
               [tick[2](theta_d=0.1 * k, theta1=0.1 * k, u=1.0) for k in range(10)])
    with pytest.raises(RunFileError, match="/PID/tick: messages marc cannot decode"):
        read_log(tmp_path / "a.mcap")
    ticks = _schema_of(logged_run[0] / "run.mcap", "/A/ticks")
    _write_log(tmp_path / "b.mcap", "/PID/ticks", ticks,
               [ticks[2](t_ns=[0.0, 4e5, 8e5], theta_d=[0.0, 0.1])])
    with pytest.raises(RunFileError, match="/PID/ticks: a message marc cannot decode"):
        read_log(tmp_path / "b.mcap")
    whole = ticks[2](**{f.name: [0.0, 1.0] for f in ticks[2].DESCRIPTOR.fields})
    _write_log(tmp_path / "c.mcap", "/PID/ticks", ticks, [whole])       # what marc writes
    assert read_log(tmp_path / "c.mcap")["PID"]["theta1_substeps"].shape == (2, 4)


@pytest.mark.slow
def test_a_failed_write_is_one_os_error(tmp_path):
    """The file stops taking data, at the start (a full device, /dev/full) or after 20 kB (a
    file size limit): one OSError naming the file (EIO: the SDK does not pass the system's
    cause on), nothing else printed, and closing does not raise again."""
    script = f"""
import errno, resource, signal, sys
sys.path.insert(0, {str(REPO / "tests")!r})
from conftest import make, make_scenario, simulate_scenario
from marc.results import McapLog
sc = make_scenario(duration=0.4)
plant = make(sc.plant, sc.timing.Tu, sc.seed)
try:
    McapLog("/dev/full", sc.timing.Tu, metadata={{"scenario": "full"}})
except OSError as exc:
    print(exc.errno == errno.EIO, exc.filename, "cannot be written" in exc.strerror)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))
try:
    with McapLog({str(tmp_path / "big.mcap")!r}, sc.timing.Tu) as log:
        simulate_scenario(sc, plant, sinks=(log,))
except OSError as exc:
    print(exc.errno == errno.EIO, exc.filename, "MB free on its file system" in exc.strerror)
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       cwd=REPO, timeout=300)
    assert r.returncode == 0 and r.stderr == "", r.stderr[-2000:]
    assert r.stdout.splitlines() == ["True /dev/full True",
                                     f"True {tmp_path / 'big.mcap'} True"]
