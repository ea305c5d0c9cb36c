"""The RLS start-up (issue 20, item 5): on a plant of the Table 3 prior where P0 = 100 I
throws J, D and U onto their projection bounds, a relative change of 1e-4 in J turns
I-adaptive from about 0.47 of PID's RMSD to worse than PID; with the default initial
covariance, scaled to each parameter, the ratio does not move with J at that scale."""

from __future__ import annotations

import pytest

from conftest import REPO
from marc.api import load_scenario, run

# sample 209 of studies/table3_startup.yaml, rounded to 4 digits (it keeps the knife-edge)
PLANT = {"plant.J": 6.343e-3, "plant.D": 11.37e-3, "plant.U": 0.1788, "plant.coulomb": 0.06307,
         "plant.breakaway": 0.1127, "plant.stribeck_velocity": 0.01243,
         "trajectory.move_time": 0.5034, "trajectory.dwell": 0.4966,
         "plant.actuator.cogging.amplitude": 0.01127,
         "plant.actuator.cogging.periods_per_rev": 36, "plant.motor1_share": 0.507,
         "plant.side1.torque_gain": 0.992, "plant.coupling.stiffness": 604.6, "expect": []}


def _ratio(J_factor: float, p0: float | None = None) -> float:
    """I-adaptive's RMSD over PID's, J scaled by ``J_factor``; P0 = p0 I, or the default."""
    estimator = {} if p0 is None else {"estimator": {"p0_J": p0, "p0_D": p0, "p0_U": p0}}
    controllers = [{"name": "PID", "kind": "pid"},
                   {"name": "Ia", "kind": "marc", "algorithm": 1, "adaptive": True, **estimator}]
    sc = load_scenario(REPO / "scenarios" / "paper_hardware.yaml",
                       dict(PLANT, **{"plant.J": PLANT["plant.J"] * J_factor,
                                      "controllers": controllers}))
    c = run(sc).controllers
    return c["Ia"].rmsd / c["PID"].rmsd


@pytest.mark.slow
def test_the_old_start_up_fails_one_e_minus_4_away_and_the_default_does_not():
    # the failure is real: P0 = 100 I is fine here and worse than PID 1e-4 away
    assert _ratio(1.0, 100.0) < 0.5 and _ratio(1.0001, 100.0) > 1.0
    ratios = [_ratio(f) for f in (1.0, 1.0001, 0.9999)]
    assert max(ratios) < 0.5
    assert max(ratios) - min(ratios) < 0.01
