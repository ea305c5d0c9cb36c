"""marc.read_run: a stored run read back as the RunResult marc.run returns, within the log's
precision; killed, damaged and older runs; bad input; and why marc keeps its own reader
rather than the mcap package's (benchmarks/damaged_logs.py)."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

import marc
from conftest import REPO, marc_main
from marc.results import RunFileError
from marc.results.log_format import SIGNIFICANT_BITS
from marc.results.stored import LOG_PRECISION, RunInputError

DATA = REPO / "tests" / "data"
USER = DATA / "run_v0.3.0"          # its s.yaml: PID, IIa (with Fc) and my_ctrl.py's Mine


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A run of the fixture scenario (a user controller with signals, an estimator with
    Fc) on the bench, written and returned by marc.run."""
    out = tmp_path_factory.mktemp("r") / "run"
    work = out.parent / "src"
    work.mkdir()
    for name in ("s.yaml", "my_ctrl.py"):                 # not its old summary.json
        shutil.copy(USER / name, work)
    return marc.run(work / "s.yaml", out=out), out


def _close(stored: np.ndarray, exact: np.ndarray) -> None:
    """Equal within the log's stated precision: 21 significant bits, 0 below 2**-50."""
    assert stored.shape == exact.shape
    np.testing.assert_allclose(stored, exact, rtol=2.0**-SIGNIFICANT_BITS, atol=2.0**-50)


def test_read_run_equals_runs_arrays_within_the_logs_precision(fresh):
    result, out = fresh
    stored = marc.read_run(out)
    assert LOG_PRECISION == 2.0**-SIGNIFICANT_BITS
    assert stored.complete and stored.stopped is None and stored.scenario == result.scenario
    assert list(stored.controllers) == list(result.controllers) == ["PID", "IIa", "Mine"]
    for name, exact in result.controllers.items():
        got = stored.controllers[name]
        for s in ("t", "theta_d", "omega_d", "alpha_d", "y", "theta1", "theta2",
                  "coupling_torque", "u", "u_ff", "u_fb", "disturbance", "tracking_error",
                  "twist"):
            _close(getattr(got, s), getattr(exact, s))
        assert got.signals.keys() == exact.signals.keys()
        for s in exact.signals:
            _close(got.signals[s], exact.signals[s])
        assert got.estimator.keys() == exact.estimator.keys()
        for f, v in exact.estimator.items():
            if v.dtype == bool:
                assert (got.estimator[f] == v).all()
            else:
                _close(got.estimator[f], v)
        assert got.metrics == exact.metrics and got.rmsd == exact.rmsd
    assert stored.summary == result.summary            # the same summary.json


def test_the_frames_are_indexed_by_t_with_units(fresh):
    result, out = fresh
    for r in (result, marc.read_run(out)):
        ticks = r.controllers["Mine"].frames["ticks"]
        assert ticks.index.name == "t" and len(ticks) == 100
        assert {"theta_d", "theta1", "error", "u", "u_ff", "u_fb", "coupling_torque",
                "signals.e", "signals.de"} <= set(ticks.columns)
        units = ticks.attrs["units"]
        assert units["t"] == "s" and units["theta1"] == "rad" and units["u"] == "N m"
        assert set(units) == {"t", *ticks.columns}
        np.testing.assert_array_equal(ticks["error"].to_numpy(),
                                      r.controllers["Mine"].tracking_error)
        est = r.controllers["IIa"].frames["estimator"]
        assert est.index.name == "t" and len(est) == 10            # T_rls = 4 ms over 0.04 s
        assert est.attrs["units"]["J"] == "kg m^2" and est["gate"].dtype == bool
        assert "estimator" not in r.controllers["PID"].frames
        long = r.table()
        assert list(long["controller"].unique()) == ["PID", "IIa", "Mine"]
        assert long.index.name == "t" and long.attrs["units"]["u"] == "N m"


def test_the_summary_is_json_and_keeps_its_record(fresh):
    result, out = fresh
    for r in (result, marc.read_run(out)):
        text = json.dumps(r.summary)
        assert json.loads(text) == json.loads((out / "summary.json").read_text()) or \
            r is result
        assert r.summary.plant == "bench" and r.summary.controllers["PID"].rmsd > 0
        assert r.summary.to_json()["baseline"] == "PID" and "plant_params" in dir(r.summary)


def test_metrics_are_in_dir_and_error_is_deprecated(fresh):
    c = fresh[0].controllers["PID"]
    assert {"rmsd", "max_abs_error", "estimates", "tracking_error", "frames",
            "failure"} <= set(dir(c))
    assert c.failure is None
    with pytest.warns(DeprecationWarning, match="renamed ControllerResult.failure"):
        assert c.error is None
    np.testing.assert_array_equal(c.tracking_error, c.theta_d - c.theta1)


def test_older_runs_read_into_the_same_type():
    for folder in ("run_v0.3.0", "run_tick_protobuf"):
        r = marc.read_run(DATA / folder)
        assert r.complete and list(r.controllers) == ["PID", "IIa", "Mine"]
        mine, iia = r.controllers["Mine"], r.controllers["IIa"]
        assert len(mine.t) == 100 and set(mine.signals) == {"e", "de"}
        assert set(iia.estimator) == {"t", "J", "D", "U", "Fc", "kappa", "gate", "updated"}
        assert mine.rmsd == json.loads((DATA / folder / "summary.json").read_text())[
            "controllers"]["Mine"]["rmsd"]
        # the tracking error the log holds, against the angles it holds
        np.testing.assert_allclose(mine.tracking_error, mine.theta_d - mine.theta1,
                                   rtol=0, atol=1e-6)


def test_a_killed_run_reads_up_to_its_last_chunk(fresh, tmp_path):
    """A run killed mid-way: its hidden partial folder, no summary.json, the log cut."""
    result, out = fresh
    long = tmp_path / "long"
    sc = marc.load_scenario(REPO / "scenarios" / "pid_ideal.yaml", overrides={"duration": 1})
    full = marc.run(sc, out=long)
    partial = tmp_path / ".pid.partial-abcd"
    partial.mkdir()
    data = (long / "run.mcap").read_bytes()
    (partial / "run.mcap").write_bytes(data[:len(data) // 2])
    r = marc.read_run(partial)
    assert not r.complete and r.summary is None and r.scenario == "pid_ideal"
    assert "no footer" in r.stopped and "read up to byte" in r.stopped
    pid, exact = r.controllers["PID"], full.controllers["PID"]
    n = len(pid.t)
    assert 0 < n < len(exact.t) and n % 250 == 0                 # whole 0.1 s chunks
    _close(pid.theta1, exact.theta1[:n])
    assert f"t = {pid.t[-1]:.6g} s" in r.stopped
    with pytest.raises(AttributeError, match="no summary.json"):
        pid.rmsd


def test_a_damaged_chunk_keeps_what_comes_before_it(tmp_path):
    sc = marc.load_scenario(REPO / "scenarios" / "pid_ideal.yaml", overrides={"duration": 1})
    full = marc.run(sc, out=tmp_path / "r")
    log = tmp_path / "r" / "run.mcap"
    data = bytearray(log.read_bytes())
    data[len(data) // 2] ^= 0xFF                          # inside a chunk in the middle
    log.write_bytes(bytes(data))
    r = marc.read_run(tmp_path / "r")
    assert not r.complete and "the file is corrupt; per controller: PID read up to t =" in r.stopped
    pid = r.controllers["PID"]
    assert 0 < len(pid.t) < len(full.controllers["PID"].t)
    assert pid.rmsd == full.controllers["PID"].rmsd        # the summary is intact


def test_a_study_reads_one_result_per_variant(tmp_path):
    sc = marc.load_scenario(REPO / "scenarios" / "friction_study.yaml",
                            overrides={"duration": 0.1})
    fresh = marc.run(sc, out=tmp_path / "fs")
    r = marc.read_run(tmp_path / "fs")
    assert r.summary is None and list(r.variants) == list(fresh.variants)
    for name, v in r.variants.items():
        assert list(v.controllers) == list(fresh.variants[name].controllers)


def test_bad_input_is_one_line(tmp_path, fresh):
    (tmp_path / "empty").mkdir()
    with pytest.raises(RunInputError, match=r"empty: not a folder written by marc run "
                                            r"\(neither summary.json nor run.mcap\)"):
        marc.read_run(tmp_path / "empty")
    with pytest.raises(RunInputError, match="no such run folder"):
        marc.read_run(tmp_path / "nothing")
    with pytest.raises(RunInputError, match=r"no controller 'X' in this run \(it has PID, "
                                            r"IIa, Mine\)"):
        marc.read_run(fresh[1], controllers=["X"])
    assert list(marc.read_run(fresh[1], controllers=["Mine"]).controllers) == ["Mine"]
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "run.mcap").write_bytes((fresh[1] / "run.mcap").read_bytes()[:300])
    with pytest.raises(RunFileError, match="before its first complete chunk"):
        marc.read_run(cut)


def test_a_compare_folder_names_its_runs(tmp_path):
    out = tmp_path / "cmp"
    r = marc_main("compare", REPO / "scenarios" / "pid_bench.yaml", "--set", "duration=0.05",
                  "--out", out)
    assert r.returncode == 0, r.stderr
    with pytest.raises(RunInputError, match=f"a folder of marc compare, not one run: read its "
                                            f"runs {out / 'bench'}, {out / 'ideal'}"):
        marc.read_run(out)
    assert marc.read_run(out / "bench").summary.plant == "bench"


@pytest.mark.slow
def test_marcs_reader_reads_what_the_mcap_package_cannot(tmp_path):
    """The reliability bounds (issue 23's clarification): a killed run's log, a chunk that
    lies about its size. The mcap package's seeking reader reads nothing of a cut log, and
    both its readers try to allocate the declared 1 TiB; marc's reads the cut log up to its
    last chunk and refuses the lie in one line. A flipped byte: all refuse the chunk."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import damaged_logs as bench
    finally:
        sys.path.pop(0)
    sc = marc.load_scenario(REPO / "scenarios" / "pid_ideal.yaml", overrides={"duration": 1})
    marc.run(sc, out=tmp_path / "r")
    data = (tmp_path / "r" / "run.mcap").read_bytes()
    found = {}
    for case in bench.CASES:
        path = tmp_path / case.replace(" ", "_") / "run.mcap"
        path.parent.mkdir()
        path.write_bytes(bench.damaged(data, case))
        found[case] = (bench.marc_reads(path)[0], bench.mcap_reads(path, "seeking")[0],
                       bench.mcap_reads(path, "streaming")[0])
    assert found["as written"] == ("read 2500 ticks", "read 10 messages", "read 10 messages")
    marc_cut, seeking_cut, _ = found["cut at half"]
    n = int(marc_cut.split()[1])
    assert 0 < n < 2500 and n % 250 == 0 and marc_cut.endswith("(says where the log stops)")
    assert seeking_cut.endswith("after 0 messages")
    lie = found["chunk size lie (1 TiB)"]
    assert "a chunk states 1099511627776 bytes uncompressed" in lie[0]
    assert lie[1:] == ("MemoryError after 0 messages",) * 2
    assert all("CRC" in f for f in found["a flipped byte"])
