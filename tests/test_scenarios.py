"""Every scenario file runs end to end, writes its log, and its `expect` block holds."""

from __future__ import annotations

import json
import re

import pytest
from mcap.reader import make_reader

from conftest import SCENARIOS, marc_main
from marc.config import load
from marc.results import read_log


def test_there_are_scenarios():
    assert {p.name for p in SCENARIOS} >= {"pid_ideal.yaml", "pid_bench.yaml", "table3_ideal.yaml",
                                           "table3_bench.yaml", "rls_ideal.yaml",
                                           "friction_study.yaml", "friction_compensation.yaml"}


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_scenario_passes_marc_check_and_logs_the_stated_shape(path, tmp_path):
    """`marc check` exits 0; the MCAP has the channels x messages (of so many ticks) its
    header comment states, every tick of the run in them."""
    r = marc_main("check", path, "--out", tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "MISS" not in r.stdout and "ok  " in r.stdout
    scenario = load(path)
    stated = re.search(r"# MCAP[^:]*: (\d+) channels? .* x (\d+) messages \(0.1 s each, "
                       r"(\d+) ticks\)", path.read_text())
    assert stated, "the scenario's header comment states the MCAP shape"
    n_channels, n_messages, per_message = map(int, stated.groups())
    runs = ([(v.scenario, tmp_path / scenario.name / v.name) for v in scenario.variants]
            or [(scenario, tmp_path / scenario.name)])
    for sc, folder in runs:
        summary = json.loads((folder / "summary.json").read_text())
        log = read_log(folder / "run.mcap")
        adaptive = [c for c in sc.controllers if getattr(c, "adaptive", False)]
        with open(folder / "run.mcap", "rb") as f:
            s = make_reader(f).get_summary()
        channels = s.channels.values()
        assert sorted(c.topic for c in channels) == sorted(
            [f"/{c.name}/ticks" for c in sc.controllers]
            + [f"/{c.name}/estimator" for c in adaptive])
        assert set(s.statistics.channel_message_counts.values()) == {n_messages}
        assert n_channels == len(sc.controllers) + len(adaptive)
        assert all(len(log[c.name]["theta1_substeps"]) == sc.n_ticks for c in sc.controllers
                   if sc.analysis.record_substeps)
        for c in sc.controllers:
            assert (len(log[c.name]["t"]) == n_messages * per_message == summary["ticks"]
                    == sc.n_ticks)
        for c in adaptive:                              # estimator channels at every T_rls
            assert len(log[c.name]["t_estimator"]) == round(sc.duration / sc.timing.T_rls)
