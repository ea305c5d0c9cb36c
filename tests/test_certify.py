"""marc certify's study (marc.studies.certify): the bench's boundary never lies inside the
circle criterion's certificate, and a run that reaches the torque limit first is reported
as limited by saturation, not as unstable."""

from __future__ import annotations

import pytest

from conftest import make_scenario
from marc.studies.certify import CertifyOptions, bench_outcome, certify_study

SMALL = CertifyOptions(j_ratios=(0.5, 1.0, 2.0, 4.0, 8.0, 16.0), bench_j_ratios=(1.0,),
                       steps=3, plant="ideal")


@pytest.mark.slow
def test_every_certified_plant_is_stable_on_the_frictionless_ideal_plant():
    """The criterion is sufficient: where it certifies, the loop it models (the ideal plant
    without friction, delay or saturation reached) must be stable, so the bisected boundary
    of instability lies beyond the certified one wherever both exist."""
    sc = make_scenario(duration=0.5, plant={"kind": "ideal", "coulomb": 0.0})
    r = certify_study(sc, SMALL)
    high = r["certificate"]["J_at_scenario_U"]["high"]
    assert 4.0 < high < 16.0                            # the certificate's J edge, grid-bound
    bench = r["bench"]["J_at_scenario_U"]["high"]
    assert bench["boundary"] is None or bench["boundary"] >= high, bench
    assert bench_outcome(sc, 0, high * 0.99 * sc.nominal.J, sc.plant.U, "ideal") == "stable"
    for ratio, certified in zip(r["certificate"]["j_ratio"], r["certificate"]["U_max"]):
        if certified is not None and ratio <= 2.0:
            assert bench_outcome(sc, 0, ratio * sc.nominal.J, 0.5 * certified, "ideal") in (
                "stable", "limited by saturation"), ratio


def test_a_run_at_the_torque_limit_is_limited_by_saturation():
    sc = make_scenario(duration=0.5, plant={"kind": "ideal", "coulomb": 0.0,
                                            "torque_limit": 0.01})
    assert bench_outcome(sc, 0, sc.nominal.J, sc.plant.U, "ideal") == "limited by saturation"
