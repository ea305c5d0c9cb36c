"""``marc calibrate`` on the files a user has, not only paper_hardware.yaml: each ends in a
fit or in one line (the attack rounds found tracebacks on most shipped scenarios)."""

from __future__ import annotations

import json
import math

import pytest
import yaml

from conftest import REPO, marc_main, one_error_line

SCENARIOS = REPO / "scenarios"


def test_a_trajectory_without_a_move_time_is_one_line(tmp_path):
    data = yaml.safe_load((SCENARIOS / "paper_hardware.yaml").read_text())
    data["trajectory"] = {"profile": "step", "amplitude_deg": 10}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    r = marc_main("calibrate", tmp_path / "s.yaml", "--out", tmp_path / "o", "--evaluations", "1")
    one_error_line(r, 2, "trajectory.move_time: not a key of this scenario (trajectory "
                         "profile step)")
    assert not (tmp_path / "o" / "calibration.json").exists()


def test_a_result_file_that_is_a_folder_is_refused_before_any_run(tmp_path):
    (tmp_path / "o" / "calibration.json").mkdir(parents=True)
    r = marc_main("calibrate", SCENARIOS / "paper_hardware.yaml", "--out", tmp_path / "o")
    one_error_line(r, 1, str(tmp_path / "o" / "calibration.json"), "is a directory")


@pytest.mark.slow
def test_a_move_time_at_its_bound_calibrates(tmp_path):
    """table3_bench.yaml moves for the whole second (dwell 0): the sensitivity step stays
    inside the bounds (before: a dwell of -0.05 s, nan, and SVD's LinAlgError)."""
    r = marc_main("calibrate", SCENARIOS / "table3_bench.yaml", "--out", tmp_path / "o",
                  "--evaluations", "1")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    result = json.loads((tmp_path / "o" / "calibration.json").read_text())
    assert result["parameters"]["move time (a move every second)"]["value"] <= 1.0
    assert all(math.isfinite(v) for v in result["singular_values"])
    row = result["sensitivity"]["PID.rmsd"]
    assert all(math.isfinite(v) for v in row.values())
