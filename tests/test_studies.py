"""Study tools: reversal-window metrics, inter-sample error, variants and trends, compare, plots."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import make_scenario, marc_main, run
from marc.analysis.expect import check_expectations
from marc.analysis.metrics import ReversalWindows
from marc.config import from_dict
from marc.plots import plot_run
from marc.results import read_log
from marc.runs.runner import run_study
from marc.studies.compare import compare


def test_reversal_windows_on_a_known_error():
    """Error 1 everywhere except 3 inside the first window and 2 inside the second."""
    Tu = 0.01
    t = Tu * np.arange(400)                                   # 4 s
    e = np.ones_like(t)
    e[(t >= 1.0) & (t < 1.25)] = 3.0
    e[(t >= 2.0) & (t < 2.1)] = 2.0
    w = ReversalWindows(np.array([1.0, 2.0, 3.0]), 0.25)
    for k0 in range(0, 400, 37):                              # chunking must not matter
        sl = slice(k0, min(k0 + 37, 400))
        w.write("c", SimpleNamespace(t=t[sl], theta_d=e[sl], theta1=np.zeros(sl.stop - sl.start)))
    s = w.summary("c")
    assert s["reversal_peaks"] == [3.0, 2.0, 1.0]
    assert s["reversal_peak"] == pytest.approx(2.0)
    assert s["peak_ratio"] == pytest.approx(3.0)
    inside = (e[(t >= 1) & (t < 1.25)] ** 2).sum() + (e[(t >= 2) & (t < 2.25)] ** 2).sum() \
        + (e[(t >= 3) & (t < 3.25)] ** 2).sum()
    assert s["reversal_share"] == pytest.approx(inside / (e**2).sum())


def test_intersample_error_covers_every_substep(tmp_path):
    """The inter-sample maximum equals the maximum over the logged substeps (to their single
    precision) and is at least the at-sample maximum."""
    sc = make_scenario(duration=1.0, controllers=[{"name": "PID"}])
    summary = run(sc, tmp_path)
    r = summary.controllers["PID"]
    log = read_log(tmp_path / "run.mcap")["PID"]
    from marc.sim.trajectory import SCurve
    sub = log["theta1_substeps"]
    t_sub = 4e-4 * (np.arange(sub.size) + 1.0) / sub.shape[1]
    e = SCurve.from_config(sc.trajectory).sample(t_sub)[0] - sub.ravel()
    assert r.intersample_max_abs_error == pytest.approx(np.max(np.abs(e)), abs=1.2e-7)
    assert r.intersample_max_abs_error >= r.max_abs_error * (1 - 1e-12)
    assert sub.shape == (2500, 4)


def test_intersample_error_is_null_when_substeps_are_not_recorded():
    sc = make_scenario(duration=0.2, analysis={"record_substeps": False})
    assert run(sc).controllers["PID"].intersample_max_abs_error is None


def _variant_scenario(expect):
    return from_dict({
        "name": "v", "duration": 0.4, "plant": {"kind": "ideal"},
        "controllers": [{"name": "PID", "pole": 31.4}],
        "variants": [{"name": "slow", "set": {"controllers.PID.pole": 20.0}},
                     {"name": "fast", "set": {"controllers.PID.pole": 40.0}}],
        "expect": expect})


def test_variants_run_in_turn_and_trends_are_checked(tmp_path):
    """A stiffer PID (higher pole) tracks better: RMSD decreasing from slow to fast holds,
    increasing misses; per-variant bounds apply to the named variant only."""
    sc = _variant_scenario([{"metric": "PID.rmsd", "trend": "decreasing"},
                            {"metric": "PID.rmsd", "trend": "increasing"},
                            {"metric": "PID.rmsd", "variant": "fast", "max": 1.0}])
    summary = run_study(sc, tmp_path)
    assert set(summary.variants) == {"slow", "fast"}
    assert ((tmp_path / "slow" / "run.mcap").exists()
            and (tmp_path / "fast" / "summary.json").exists())
    ok = [o.ok for o in check_expectations(sc, summary)]
    assert ok == [True, False, True]
    assert json.loads((tmp_path / "summary.json").read_text())["variants"]["fast"]["controllers"]


@pytest.mark.slow
def test_compare_writes_bench_minus_ideal(tmp_path):
    sc = make_scenario(duration=0.4, plant={"coulomb": 0.02},
                       controllers=[{"name": "PID"}, {"name": "I", "kind": "marc"}])
    summary = compare(sc, tmp_path)
    bench = read_log(tmp_path / "bench" / "run.mcap")
    ideal = read_log(tmp_path / "ideal" / "run.mcap")
    import mcap.reader
    from mcap_protobuf.decoder import DecoderFactory
    with open(tmp_path / "compare.mcap", "rb") as f:
        reader = mcap.reader.make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/PID/bench_minus_ideal"])]
    assert len(msgs) == 4                                   # 0.1 s each
    error = np.concatenate([m.error for m in msgs])
    assert np.concatenate([m.t_ns for m in msgs]).tolist() == [k * 400_000 for k in range(1000)]
    # to the logged errors' rounding (each error of a few mrad to 2**-21 of itself)
    assert error[700] == pytest.approx(bench["PID"]["error"][700] - ideal["PID"]["error"][700],
                                       rel=0, abs=5e-9)
    # theta1 differs by micro-radians between the plants: written from the unrounded angles
    # (each logged angle is rounded by up to 7.6e-7 rad), it is minus the difference of the
    # errors (the same theta_d) to the rounding of each
    theta1 = np.concatenate([m.theta1 for m in msgs])
    assert np.abs(theta1).max() > 1e-7
    assert np.allclose(theta1, -error, rtol=2e-6, atol=1e-14)
    pid = summary.controllers["PID"]
    assert pid.rmsd_difference == pytest.approx(pid.bench.rmsd - pid.ideal.rmsd)
    # the ideal plant keeps the friction; the frictionless ideal run separates it
    assert summary.plant_params["ideal"]["coulomb"] == pytest.approx(0.02)
    assert summary.plant_params["ideal_frictionless"]["coulomb"] == 0.0
    assert pid.friction_rmsd_difference == pytest.approx(
        pid.ideal.rmsd - pid.ideal_frictionless.rmsd)
    assert pid.friction_rmsd_difference > 0.0
    written = json.loads((tmp_path / "compare.json").read_text())
    assert written["controllers"]["PID"]["rmsd_difference"] == pid.rmsd_difference
    assert (tmp_path / "compare.png").stat().st_size > 10_000


@pytest.mark.slow
def test_plots_are_written_for_runs_and_studies(tmp_path):
    sc = make_scenario(duration=0.8, controllers=[{"name": "PID"},
                                                  {"name": "Ia", "kind": "marc", "adaptive": True}])
    run(sc, tmp_path)
    written = {p.name for p in plot_run(tmp_path)}
    assert written == {f"{f}.{x}" for f in ("trajectory", "errors", "errors_adaptive",
                                            "estimates", "pe", "commands")
                       for x in ("png", "svg")}
    for name in written:
        data = (tmp_path / name).read_bytes()
        assert len(data) > 10_000
        assert data[:8] == b"\x89PNG\r\n\x1a\n" if name.endswith(".png") else b"<svg" in data[:200]
    study = tmp_path / "study"
    run_study(_variant_scenario([]), study)
    assert {p.name for p in plot_run(study)} >= {"study.png", "study.svg", "errors.png"}


@pytest.mark.slow
def test_cli_plot_and_compare(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: s\nduration: 0.4\ncontrollers: [{name: PID}]\n")
    r = marc_main("run", scenario, "--out", tmp_path / "r", "--plot")
    assert r.returncode == 0 and (tmp_path / "r" / "errors.png").exists()
    r = marc_main("compare", scenario, "--out", tmp_path / "c")
    assert r.returncode == 0 and "RMSD bench" in r.stdout
    r = marc_main("plot", tmp_path / "nothing")
    assert r.returncode == 2 and "no summary.json" in r.stderr
