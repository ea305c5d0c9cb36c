"""A coupling mode motor 1 barely sees (sides nearly equal): |P| has no local maximum near it,
and ``marc frf`` says the grid fit is unresolved instead of stopping with a traceback; a
peak far from the compiled mode (friction's, at a few Hz) is not taken for it."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from conftest import REPO, marc_process
from marc.analysis.frequency import resonance
from marc.analysis.frequency import resonance_or_none


def test_a_response_without_a_local_maximum_has_no_resonance_rather_than_an_error():
    f = np.geomspace(50.0, 200.0, 31)
    s = 2j * math.pi * f
    falling = control.FrequencyResponseData(1.0 / (8e-3 * s**2), 2 * math.pi * f)
    with pytest.raises(ValueError, match="local maximum"):
        resonance(falling, 80.0, 160.0)
    assert resonance_or_none(falling, 80.0, 160.0) is None
    wn, zeta = 2 * math.pi * 120.0, 0.02                  # a lightly damped pair at 120 Hz
    peaked = control.FrequencyResponseData(wn**2 / (s**2 + 2 * zeta * wn * s + wn**2),
                                           2 * math.pi * f)
    assert resonance_or_none(peaked, 80.0, 160.0).frequency_hz == pytest.approx(120.0,
                                                                                  rel=0.01)


@pytest.mark.slow
def test_frf_on_the_shipped_hardware_reports_its_coupling_mode(tmp_path):
    r = marc_process("frf", REPO / "scenarios" / "paper_hardware.yaml", "--plant", "bench",
                     "--angle-deg", "0", "--controller", "PID", "--out", tmp_path / "f")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    line = next(x for x in r.stdout.splitlines() if "coupling mode" in x)
    assert "127.8 Hz compiled" in line
    measured = float(line.split("coupling mode: ")[1].split(" Hz")[0])
    assert measured == pytest.approx(127.8, rel=0.05)        # the mode, not friction's peak
