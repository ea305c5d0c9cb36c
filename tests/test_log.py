"""MCAP logs: channels and schemas, and readability after a crash or a truncation."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader

from conftest import make_scenario
from marc.log import GROUPS, read_log
from marc.runner import run


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = make_scenario(duration=0.4, controllers=[{"name": "A"}, {"name": "B", "pole": 40.0}])
    return out, run(sc, out)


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
    from marc.log import _TRUNCATED
    with open(cut, "rb") as f, pytest.raises(_TRUNCATED):
        make_reader(f).get_summary()
    log = read_log(cut)
    assert len(log["A"]["t"]) == 1000                        # A ran first, B was cut
    t = log["B"]["t"]
    assert 0 < len(t) < 1000 and len(t) % 250 == 0          # whole 0.1 s chunks
    assert np.allclose(np.diff(t), 4e-4)


def test_sigkilled_run_leaves_a_readable_log(tmp_path):
    """A run killed with SIGKILL half way: marc's reader and mcap's non-seeking reader both
    read the chunks flushed before the kill."""
    out = tmp_path / "killed"
    scenario = tmp_path / "long.yaml"
    scenario.write_text("name: long\nduration: 120\ncontrollers: [{name: PID}]\n")
    proc = subprocess.Popen([sys.executable, "-m", "marc", "run", str(scenario), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = out / "run.mcap"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not path.exists() or path.stat().st_size < 300_000):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()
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
