"""The multirate loop: block counts, order within a tick, chunking and determinism."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import Metrics, ideal, make, make_scenario, rates, run, simulate_scenario, table2_pid
from marc.config import PlantConfig, Timing, TrajectoryConfig
from marc.control import EstimatorRecord
from marc.registry.rates import Rates
from marc.sim.scheduler import Divergence, simulate
from marc.sim.trajectory import SCurve


class Probe:
    """Records every call the scheduler makes, with the tick it happened in."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def reset(self, context) -> None:
        self.context = context
        self.calls.clear()

    def estimate(self, obs) -> EstimatorRecord:
        self.calls.append(("estimate", obs.k))
        return EstimatorRecord(0.0, 0.0, 0.0, 0.0, False, False)

    def frame(self, obs) -> None:
        self.calls.append(("frame", obs.k))
        nr = round(self.context.Tr / self.context.Tu)
        self.frame_args = (obs.theta_d, obs.omega_d, *obs.reference(nr)[:2])

    def update(self, obs) -> float:
        self.calls.append(("update", obs.k, obs.k % round(self.context.Tr / self.context.Tu),
                           obs.fresh))
        return 0.0


TIMING = Timing(Tu=4e-4, Ty=8e-4, Tr=1.6e-3, T_rls=4.8e-3)


def test_each_block_fires_duration_over_its_period():
    probe = Probe()
    plant = ideal(PlantConfig(kind="ideal"), TIMING.Tu)
    n = 3000                                                   # 1.2 s
    stats = simulate(plant, probe, SCurve(), rates(TIMING), n)
    duration = n * TIMING.Tu
    assert stats.ticks == n
    assert stats.samples == round(duration / TIMING.Ty) == 1500
    assert stats.frames == round(duration / TIMING.Tr) == 750
    assert stats.estimates == round(duration / TIMING.T_rls) == 250
    assert sum(1 for c in probe.calls if c[0] == "update") == n
    assert sum(1 for c in probe.calls if c[0] == "frame") == stats.frames
    assert sum(1 for c in probe.calls if c[0] == "estimate") == stats.estimates


def test_order_within_a_tick_and_frame_index():
    """estimate before frame before update in the same tick; j counts ticks in the frame;
    fresh marks the ticks with a new sample."""
    probe = Probe()
    simulate(ideal(PlantConfig(kind="ideal"), TIMING.Tu), probe, SCurve(), rates(TIMING), 24)
    first = probe.calls[:3]
    assert [c[0] for c in first] == ["estimate", "frame", "update"]
    updates = [c for c in probe.calls if c[0] == "update"]
    assert [c[2] for c in updates[:8]] == [0, 1, 2, 3, 0, 1, 2, 3]
    assert [c[3] for c in updates[:4]] == [True, False, True, False]
    assert [c[1] for c in probe.calls if c[0] == "estimate"] == [0, 12]


def test_frame_receives_this_and_next_frame_state():
    tr = SCurve()
    probe = Probe()
    simulate(ideal(PlantConfig(kind="ideal"), TIMING.Tu), probe, tr, rates(TIMING), 1000)
    k = 996                                                    # last frame starts at tick 996
    th, om, _ = tr.sample(TIMING.Tu * np.array([k, k + 4]))
    assert probe.frame_args == pytest.approx((th[0], om[0], th[1], om[1]), rel=1e-15)


def test_chunk_size_does_not_change_the_result(recorder):
    tr = SCurve.from_config(TrajectoryConfig())
    cfg = PlantConfig(kind="ideal")
    a, b = Metrics(), Metrics()
    simulate(ideal(cfg, 4e-4), table2_pid(), tr, rates(), 2000, (a,), chunk_ticks=250)
    simulate(ideal(cfg, 4e-4), table2_pid(), tr, rates(), 2000, (b,), chunk_ticks=37)
    assert a.max_abs_error == b.max_abs_error
    assert a.rmsd == pytest.approx(b.rmsd, rel=1e-12)          # only the summation order differs


class _Scribbler:
    """A sink that tries to change what it receives."""

    def __init__(self) -> None:
        self.refused = []

    def write(self, controller, chunk):
        for name in ("theta1", "u", "theta1_substeps"):
            try:
                getattr(chunk, name)[0] = 0.0
            except ValueError:
                self.refused.append(name)
        try:
            chunk.theta1 = None
        except AttributeError:
            self.refused.append("attribute")


def test_a_sink_cannot_change_the_chunk_the_next_sink_sees(recorder):
    """Chunks are read-only: their arrays refuse writes and the record refuses new values,
    so the order of the sinks cannot change what each receives."""
    scribbler = _Scribbler()
    simulate(ideal(PlantConfig(kind="ideal"), 4e-4), table2_pid(), SCurve(), rates(), 250,
             (scribbler, recorder), record_substeps=True, name="PID")
    assert scribbler.refused == ["theta1", "u", "theta1_substeps", "attribute"]


def test_rates_are_integer_tick_counts():
    assert rates(Timing()) == Rates(Tu=4e-4, ny=1, nr=2, n_rls=10)
    assert rates(TIMING) == Rates(Tu=4e-4, ny=2, nr=4, n_rls=12)


def test_a_period_that_is_not_a_multiple_is_refused_by_the_one_rule():
    """Rates.from_periods is the one place periods become ticks: a ratio off an integer by
    more than 1e-9 raises, naming both periods; the roundoff of decimal periods does not."""
    from marc.typed import InputError
    with pytest.raises(InputError, match=r"^timing\.Tr: 0\.0007 s is not an integer multiple "
                                         r"of timing\.Ty = 0\.0004 s$"):
        Rates.from_periods(4e-4, 4e-4, 7e-4, 7e-3)
    assert Rates.from_periods(1e-4, 3e-4, 6e-4, 3e-3).nr == 6      # 3e-4 / 1e-4 = 2.9999...


def test_same_scenario_and_seed_give_identical_summaries():
    sc = make_scenario(duration=1.0, seed=7,
                       plant={"encoder": {"counts_per_rev": 4096, "noise": 1e-4}})
    a, b = run(sc).to_json(), run(sc).to_json()
    for s in (a, b):
        s.pop("wall_s")
        for r in s["controllers"].values():
            r.pop("wall_s")
    assert a == b
    c = run(make_scenario(duration=1.0, seed=8,
                          plant={"encoder": {"counts_per_rev": 4096, "noise": 1e-4}}))
    assert c.controllers["PID"].rmsd != a["controllers"]["PID"]["rmsd"]


def test_unstable_loop_stops_with_time_signal_and_value(recorder):
    """A PID placed at a pole far beyond what Tu supports diverges; the run stops with a
    message naming the time and the signal, and the ticks before it reach the sinks."""
    sc = make_scenario(plant={"kind": "ideal", "torque_limit": 1e9},
                       controllers=[{"name": "hot", "kind": "pid", "pole": 2e4}])
    plant = make(sc.plant, sc.timing.Tu)
    with pytest.raises(Divergence, match=r"t = \d+\.\d+ s: theta1 = "):
        simulate_scenario(sc, plant, sinks=(recorder,))
    theta = recorder.signal("hot", "theta1")
    assert len(theta) > 0 and np.all(np.abs(theta) < 100.0)


class NanController:
    """Commands a NaN torque from t = 0.2 s on."""

    def reset(self, context):
        pass

    def update(self, obs):
        return float("nan") if obs.k >= 500 else 0.0


def test_non_finite_torque_stops_the_run_naming_time_and_signal(recorder):
    ctrl = NanController()
    plant = make(make_scenario().plant, 4e-4)
    with pytest.raises(Divergence, match=r"^t = 0\.2000 s: torque command u = nan N m"):
        simulate(plant, ctrl, SCurve(), rates(), 2500, (recorder,), name="nan")
    assert len(recorder.signal("nan", "u")) == 500


def test_a_diverging_controller_fails_alone_and_the_log_stays_readable(tmp_path):
    """One controller blows up, the other runs; exit status 1; the log holds the failed run
    up to the tick before the divergence."""
    from conftest import marc_main
    from marc.results import read_log
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: s\nduration: 1.0\nplant: {kind: ideal, torque_limit: 1e9}\n"
                        "controllers:\n  - {name: hot, kind: pid, pole: 2e4}\n"
                        "  - {name: PID, kind: pid}\n")
    out = tmp_path / "out"
    r = marc_main("run", scenario, "--out", out)
    assert r.returncode == 1
    assert "hot" in r.stdout and "FAILED: t = " in r.stdout and "theta1 = " in r.stdout
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert "error" in summary["controllers"]["hot"]
    assert summary["controllers"]["PID"]["rmsd"] < 0.01
    log = read_log(out / "run.mcap")
    assert 0 < len(log["hot"]["t"]) < 2500 and len(log["PID"]["t"]) == 2500


@pytest.mark.slow
def test_two_cli_runs_write_the_same_summary_and_log(tmp_path):
    """Same scenario and seed: identical summary.json bar the wall times, identical signals."""
    import json
    import subprocess
    import sys

    from conftest import REPO
    from marc.results import read_log
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: s\nduration: 0.8\nseed: 4\nplant: {encoder: {noise: 1e-4}}\n"
                        "controllers: [{name: PID}, {name: IIa, kind: marc, algorithm: 2, "
                        "adaptive: true}]\n")
    summaries, logs = [], []
    for i in range(2):
        out = tmp_path / f"o{i}"
        subprocess.run([sys.executable, "-m", "marc", "run", str(scenario), "--out", str(out)],
                       check=True, capture_output=True, cwd=REPO, timeout=300)
        s = json.loads((out / "summary.json").read_text())
        s.pop("wall_s")
        for r in s["controllers"].values():
            r.pop("wall_s")
        summaries.append(s)
        logs.append(read_log(out / "run.mcap"))
    assert summaries[0] == summaries[1]
    for name in ("PID", "IIa"):
        for key, values in logs[0][name].items():
            assert np.array_equal(values, logs[1][name][key], equal_nan=True), (name, key)
