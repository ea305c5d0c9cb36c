"""The ideal plant against a converged ODE solution, and the bench against the ideal plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import Metrics, bench, ideal, make, rates, table2_pid
from marc.config import Coupling, Encoder, PlantConfig, TrajectoryConfig
from marc.sim.scheduler import simulate
from marc.sim.trajectory import SCurve

NO_ENCODER = Encoder(counts_per_rev=0, noise=0.0)


@pytest.mark.slow
def test_ideal_plant_matches_converged_solution_with_held_torque():
    """Eq. 2 with the torque held over each Tu: RK4 at Tu/4 within 1e-9 rad of DOP853 at
    rtol 1e-13 (the converged reference), over 1 s of piecewise-constant random torque."""
    J, D, U, Tu = 20e-4, 10e-3, 10e-2, 4e-4
    plant = ideal(PlantConfig(kind="ideal", J=J, D=D, U=U, coulomb=0.0, encoder=NO_ENCODER), Tu)
    plant.reset(0.2)
    rng = np.random.default_rng(3)
    torques = rng.uniform(-0.3, 0.3, 2500)
    x = np.array([0.2, 0.0])
    worst = 0.0
    for u in torques:
        plant.step(u)
        sol = solve_ivp(lambda t, s, u=u: [s[1], (u - D * s[1] - U * math.sin(s[0])) / J],
                        (0.0, Tu), x, method="DOP853", rtol=1e-13, atol=1e-15)
        x = sol.y[:, -1]
        worst = max(worst, abs(plant.theta - x[0]))
    assert worst < 1e-9
    assert abs(x[0] - 0.2) > 0.05                 # the torque really moved it


def _pid_run(plant, recorder, duration=4.0):
    tr = SCurve.from_config(TrajectoryConfig())
    stats = Metrics()
    simulate(plant, table2_pid(), tr, rates(), round(duration / 4e-4), (recorder, stats),
             name="PID")
    return stats, recorder.signal("PID", "theta1")


def test_stiff_frictionless_bench_agrees_with_ideal_plant(recorder):
    """No friction, a very stiff coupling and an asymmetric split: the same PID loop on the
    bench and on eq. 2 stays within 1e-5 rad over 4 s."""
    cfg = PlantConfig(coulomb=0.0, coupling=Coupling(stiffness=1e4, damping=0.05),
                      motor1_share=0.6, encoder=NO_ENCODER)
    _, on_bench = _pid_run(bench(cfg, 4e-4), recorder)
    recorder.chunks.clear()
    _, on_ideal = _pid_run(ideal(cfg, 4e-4), recorder)
    assert np.max(np.abs(on_bench - on_ideal)) < 1e-5
    assert np.ptp(on_ideal) > 1.5                 # it did move through 90 deg


def test_compliant_asymmetric_coupling_twists_with_the_torque(recorder):
    """With 60 % of the load on motor 1's side, motor 2 (40 %) gets half the torque and passes
    the surplus through the coupling: quasi-statically theta2 - theta1 = (0.5 - 0.4) u / k."""
    cfg = PlantConfig(coulomb=0.0, U=0.0, motor1_share=0.6, encoder=NO_ENCODER)
    _pid_run(bench(cfg, 4e-4), recorder, duration=2.0)
    twist = recorder.signal("PID", "theta2") - recorder.signal("PID", "theta1")
    u = recorder.signal("PID", "u")
    slope = float(twist @ u / (u @ u))
    assert slope == pytest.approx(0.1 / 800.0, rel=0.05)
    assert np.max(np.abs(twist)) > 1e-6


@pytest.mark.slow
def test_coulomb_friction_raises_error_with_peaks_after_reversals(recorder):
    """On the bench, 0.02 N m of Coulomb friction raises the PID error, and the largest errors
    fall within 0.3 s after the velocity reversals of the reference (t = 1, 2, 3 s)."""
    clean = PlantConfig(coulomb=0.0, encoder=NO_ENCODER)
    stats0, _ = _pid_run(bench(clean, 4e-4), recorder)
    recorder.chunks.clear()
    rough = PlantConfig(coulomb=0.02, encoder=NO_ENCODER)
    stats1, theta = _pid_run(bench(rough, 4e-4), recorder)
    theta_d = recorder.signal("PID", "theta_d")
    assert stats1.rmsd > 1.2 * stats0.rmsd
    recorder.chunks.clear()
    _, theta_clean = _pid_run(bench(clean, 4e-4), recorder)
    extra = np.abs(theta_d - theta) - np.abs(theta_d - theta_clean)   # what friction adds
    t = 4e-4 * np.arange(len(theta))
    after_reversal = np.zeros_like(t, dtype=bool)
    for t_rev in (1.0, 2.0, 3.0):
        after_reversal |= (t >= t_rev) & (t < t_rev + 0.3)
    assert np.max(extra[after_reversal]) > 2 * np.max(extra[~after_reversal & (t > 0.3)])


def test_both_plants_satisfy_the_plant_protocol():
    from marc.sim.plant import Plant
    for kind in ("bench", "ideal"):
        plant = make(PlantConfig(kind=kind), 4e-4)
        assert isinstance(plant, Plant) and plant.kind == kind
        for name in Plant.__annotations__:
            assert hasattr(plant, name), (kind, name)
        plant.reset(0.3)
        y, th1, th2, tc = plant.sample()
        assert th1 == pytest.approx(0.3) and isinstance(plant.step(0.0), float)
