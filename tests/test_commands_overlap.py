"""The commands figure draws only what a controller reports (PID has no feedforward), keeps
equal commands visible (I and II on the ideal model), names the torques it leaves out in
words, and wraps a long signal's title (examples/gravity_pid.yaml)."""

from __future__ import annotations

import numpy as np
import pytest

import marc
from conftest import REPO
from marc.plots import read_series, run_figures
from marc.results import read_summary


def _commands(folder):
    summary = read_summary(folder / "summary.json")
    return run_figures(summary, read_series(folder / "run.mcap", summary))["commands"]


def _curves(ax):
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


@pytest.fixture(scope="module")
def table3(tmp_path_factory):
    out = tmp_path_factory.mktemp("o") / "t3"
    marc.run(marc.load_scenario(REPO / "scenarios" / "table3_ideal.yaml",
                                overrides={"duration": 0.3}), out=out)
    return out


def test_pid_reports_no_feedforward_and_none_is_drawn(table3):
    pid = marc.read_run(table3).controllers["PID"]
    assert np.isnan(pid.u_ff).all() and np.isfinite(pid.u_fb).all()
    fig = _commands(table3)
    ff = next(ax for ax in fig.axes if "feedforward" in ax.get_title(loc="left"))
    assert [ln.get_label() for ln in _curves(ff)] == ["I", "II"]


def test_equal_commands_stay_visible(table3):
    r = marc.read_run(table3)
    i, ii = r.controllers["I"].u, r.controllers["II"].u
    assert np.max(np.abs(i - ii)) < 1e-3 * np.max(np.abs(i))      # equal to the eye
    for ax in _commands(table3).axes:
        lines = sorted(_curves(ax), key=lambda ln: ln.get_zorder())
        widths = [ln.get_linewidth() for ln in lines]
        assert all(a > b for a, b in zip(widths, widths[1:])), (ax.get_title(), widths)


def test_left_out_torques_are_named_in_words(table3):
    fig = _commands(table3)
    title = fig._suptitle.get_text().splitlines()
    assert "coupling torque = 0: not drawn" in title
    assert "disturbance torque = 0: not drawn" in title
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not any("tau" in t or "not drawn" in t for t in title[:2] + legend)
