"""The ``response`` figure (marc.plots.response): drawn for a step or sine reference or a
disturbance, one line per controller, theta = theta_d - e, the torque panel only with a
torque, and no figure for the S-curve without disturbance."""

from __future__ import annotations

import numpy as np
import pytest

import marc
from conftest import REPO
from marc.plots.response import response_figure
from marc.plots.series import read_series
from marc.plots.style import controller_styles
from marc.results import read_summary

HARDWARE = REPO / "scenarios" / "paper_hardware.yaml"
TWO = {"controllers": [{"name": "PID", "kind": "pid"}, {"name": "I", "kind": "marc",
                                                        "algorithm": 1}],
       "expect": [], "duration": 0.4}
STEP = {"trajectory": {"profile": "step", "amplitude_deg": 5.0, "time": 0.05}}
TORQUE = {"plant.disturbances": [{"kind": "step", "side": 2, "amplitude": 0.05, "time": 0.1}]}


def _figure(tmp_path, overrides):
    sc = marc.load_scenario(HARDWARE, overrides={**TWO, **overrides})
    result = marc.run(sc, plant="ideal", out=tmp_path / "run")
    summary = read_summary(tmp_path / "run" / "summary.json")
    series = read_series(tmp_path / "run" / "run.mcap", summary)
    return result, series, response_figure(summary, series,
                                           controller_styles(summary.controllers))


def test_a_step_run_draws_theta_and_the_error_of_every_controller(tmp_path):
    result, series, fig = _figure(tmp_path, STEP)
    top, error = fig.axes[:2]
    assert len(fig.axes) == 2                      # no torque panel without a torque
    assert len(top.lines) == 1 + 2 and len(error.lines) == 2
    c = result.controllers["PID"]
    t, theta = series.signals["PID"]["theta"]
    # decimation keeps exact samples: each drawn point is theta1 at its tick
    ticks = np.rint(t / 4e-4).astype(int)            # the ticks of Tu = 0.4 ms
    assert np.allclose(theta, c.theta1[ticks], rtol=0, atol=1e-6)
    assert np.degrees(theta.max()) > 4.0
    legend = [t.get_text() for t in fig.legends[0].texts]
    assert legend[0].startswith("PID: rise ") and "overshoot" in legend[0]


def test_a_torque_adds_its_panel_and_the_s_curve_alone_has_no_figure(tmp_path):
    _, series, fig = _figure(tmp_path / "a", TORQUE)
    assert len(fig.axes) == 3
    t, torque = series.signals["PID"]["disturbance"]
    assert torque[t < 0.099].max() == 0.0 and torque[t > 0.101].min() == pytest.approx(0.05)
    _, series, fig = _figure(tmp_path / "b", {})
    assert not np.any(series.signals["PID"]["disturbance"][1]) and fig is None


def test_the_table_has_a_step_line_per_controller_within_120_columns(tmp_path):
    from marc.cli.table import WIDTH, format_table
    _figure(tmp_path, STEP)
    text = format_table(read_summary(tmp_path / "run" / "summary.json"))
    step = [line for line in text.splitlines() if " step: rise (10-90 %) " in line]
    assert [line.split()[0] for line in step] == ["PID", "I"]
    assert all(len(line) <= WIDTH for line in text.splitlines())
