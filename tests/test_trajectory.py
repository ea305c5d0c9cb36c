"""The periodic quintic S-curve: end points, analytic derivatives and period."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marc.sim.trajectory import SCurve


@pytest.mark.parametrize("tr", [SCurve(),
                                SCurve(start=0.2, amplitude=-1.0, move_time=0.7, dwell=0.3)])
def test_derivatives_are_the_derivatives(tr):
    t = np.linspace(0.001, 3 * tr.period, 20001)
    h = 1e-6
    th, om, al = tr.sample(t)
    thp, omp, _ = tr.sample(t + h)
    thm, omm, _ = tr.sample(t - h)
    assert np.max(np.abs((thp - thm) / (2 * h) - om)) < 1e-6 * max(1, np.max(np.abs(om)))
    assert np.max(np.abs((omp - omm) / (2 * h) - al)) < 1e-4 * max(1, np.max(np.abs(al)))


def test_paper_profile_zero_to_ninety_degrees_in_one_second_and_back():
    tr = SCurve()
    th, om, al = tr.sample(np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    assert th == pytest.approx([0, math.pi / 4, math.pi / 2, math.pi / 4, 0], abs=1e-15)
    assert om[[0, 2, 4]] == pytest.approx([0, 0, 0], abs=1e-15)
    assert om[1] == pytest.approx(1.875 * math.pi / 2)     # quintic peak velocity 15/8 A/T
    assert om[3] == pytest.approx(-1.875 * math.pi / 2)
    assert al[[0, 2, 4]] == pytest.approx([0, 0, 0], abs=1e-12)
    assert tr.period == 2.0


def test_dwell_holds_the_end_angle():
    tr = SCurve(amplitude=1.0, move_time=1.0, dwell=0.5)
    th, om, al = tr.sample(np.array([1.2, 1.4, 2.7, 2.9]))
    assert th == pytest.approx([1, 1, 0, 0], abs=1e-15)
    assert np.all(om == 0) and np.all(al == 0)
