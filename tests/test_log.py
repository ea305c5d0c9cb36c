"""MCAP logs: channels and schemas, and readability after a crash or a truncation."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader

from conftest import make_scenario
from marc.log import GROUPS, read_log
from marc.runner import run


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = make_scenario(duration=0.4, controllers=[{"name": "A"}, {"name": "B", "pole": 40.0}])
    return out, run(sc, out).to_json()


def test_channels_schemas_and_time_stamps(logged_run):
    out, summary = logged_run
    with open(out / "run.mcap", "rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        topics = sorted(c.topic for c in s.channels.values())
        assert topics == sorted(f"/{n}/{g}" for n in ("A", "B") for g in (*GROUPS, "substeps"))
        for ch in s.channels.values():
            assert ch.message_encoding == "json"
            schema = s.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema"
            props = json.loads(schema.data)["properties"]
            assert all("[" in p["description"] for p in props.values())      # units
        substeps = read_log(out / "run.mcap")["A"]["theta1_substeps"]
        assert substeps.shape == (1000, 4)
        counts = s.statistics.channel_message_counts
        assert set(counts.values()) == {summary["ticks"]} == {1000}
        stamps = [m.log_time for _, ch, m in reader.iter_messages(topics=["/A/command"])]
    assert stamps[:3] == [0, 400_000, 800_000]                # simulated time in ns
    assert stamps[-1] == 999 * 400_000


def test_reader_returns_signals_that_reproduce_the_summary(logged_run):
    out, summary = logged_run
    log = read_log(out / "run.mcap")
    for name in ("A", "B"):
        e = log[name]["theta_d"] - log[name]["theta1"]
        assert np.array_equal(e, log[name]["error"])
        assert np.sqrt(np.mean(e**2)) == pytest.approx(summary["controllers"][name]["rmsd"],
                                                       rel=1e-12)


def test_truncated_file_reads_up_to_the_last_complete_chunk(logged_run, tmp_path):
    """No footer, no summary: the seeking reader fails, marc's reader streams the prefix."""
    out, _ = logged_run
    data = (out / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with open(cut, "rb") as f, pytest.raises((McapError, EOFError, ValueError, struct.error)):
        make_reader(f).get_summary()
    log = read_log(cut)
    assert len(log["A"]["t"]) == 1000                        # A ran first, B was cut
    t = log["B"]["t"]
    assert 0 < len(t) < 1000 and len(t) % 250 == 0          # whole 0.1 s chunks
    assert np.allclose(np.diff(t), 4e-4)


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
                                           or partial_log().stat().st_size < 300_000):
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
    assert count >= 3 * n


def _mcap_arrays(path) -> dict:
    """Every message through mcap's own reader (an independent decoder): topic -> (times
    [ns], list of dicts)."""
    out: dict = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            times, rows = out.setdefault(channel.topic, ([], []))
            times.append(message.log_time)
            rows.append(json.loads(message.data))
    return out


def test_reader_agrees_with_mcaps_reader(logged_run):
    """Every field of every channel read_log returns equals what mcap's reader decodes."""
    out, _ = logged_run
    log, ref = read_log(out / "run.mcap"), _mcap_arrays(out / "run.mcap")
    for name in ("A", "B"):
        for group, fields in GROUPS.items():
            times, rows = ref[f"/{name}/{group}"]
            assert np.array_equal(log[name]["t"], np.array(times) * 1e-9)
            for f in fields:
                assert np.array_equal(log[name][f], [r[f] for r in rows]), (name, f)
        assert np.array_equal(log[name]["theta1_substeps"],
                              [r["theta1"] for r in ref[f"/{name}/substeps"][1]])


def test_reader_reads_only_the_fields_and_ticks_asked_for(logged_run):
    out, _ = logged_run
    full = read_log(out / "run.mcap")
    some = read_log(out / "run.mcap", {"measurement": ("error",), "reference": None},
                    pick=lambda controller, group, t: (np.arange(len(t)) % 10) == 0)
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
    from marc.log import RunFileError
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


def test_a_finished_log_that_lost_a_chunk_is_corrupt(adaptive_log, tmp_path):
    """A chunk record turned into an unknown record (which readers skip, per the spec):
    the message counts no longer match the summary's, and the reader says so."""
    from marc.log import RunFileError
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
    from marc.log import RunFileError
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
