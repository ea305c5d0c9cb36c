"""PID by pole placement: the closed form, the discretization and the anti-windup."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import Metrics, ideal, rates, table2_pid
from marc.config import Encoder, PlantConfig, TrajectoryConfig
from marc.control import Pid, pid_gains
from marc.sim.scheduler import simulate
from marc.sim.trajectory import SCurve

J, D, U, W = 20e-4, 10e-3, 10e-2, 10 * math.pi


def test_gains_put_all_three_poles_at_minus_omega():
    """Roots of J s^3 + (D + Kd) s^2 + Kp s + Ki are -10 pi (triple)."""
    Kp, Ki, Kd = pid_gains(J, D, W)
    roots = np.roots([J, D + Kd, Kp, Ki])
    assert np.allclose(roots, -W, atol=1e-3 * W)      # a triple root is found to ~eps^(1/3)
    assert np.allclose(np.poly(np.full(3, -W)) * J, [J, D + Kd, Kp, Ki], rtol=1e-12)


def _continuous_pid_on_eq2(t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """Independent oracle: continuous PID (no filter, no sampling) on eq. 2, by DOP853."""
    Kp, Ki, Kd = pid_gains(J, D, W)
    tr = SCurve.from_config(TrajectoryConfig())

    def rhs(t, s):
        theta, omega, integral = s
        th_d, om_d, _ = (float(v[0]) for v in tr.sample(np.array([t])))
        e, de = th_d - theta, om_d - omega
        u = Kp * e + Ki * integral + Kd * de
        return [omega, (u - D * omega - U * math.sin(theta)) / J, e]

    t = 4e-4 * np.arange(round(t_end / 4e-4))
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0, 0.0], t_eval=t, method="DOP853",
                    rtol=1e-10, atol=1e-12, max_step=1e-3)
    return t, tr.sample(t)[0] - sol.y[0]


@pytest.mark.slow
def test_discrete_pid_loop_matches_continuous_time_design(recorder):
    """The PID discretized at Ty = 0.4 ms (Tustin, 1 ms derivative filter) on the ideal
    plant tracks like the continuous design it comes from: RMSD within 5 %, error trace
    within 10 % of the oracle's peak. This oracle is also where the bounds of
    scenarios/pid_ideal.yaml come from (RMSD 1.9e-3 rad, peak 3.6e-3 rad)."""
    _, e_ref = _continuous_pid_on_eq2(4.0)
    plant = ideal(PlantConfig(kind="ideal", coulomb=0.0,
                                   encoder=Encoder(counts_per_rev=0, noise=0.0)), 4e-4)
    stats = Metrics()
    simulate(plant, table2_pid(), SCurve.from_config(TrajectoryConfig()), rates(), 10000,
             (recorder, stats), name="PID")
    e = recorder.signal("PID", "theta_d") - recorder.signal("PID", "theta1")
    rmsd_ref = float(np.sqrt(np.mean(e_ref**2)))
    assert stats.rmsd == pytest.approx(rmsd_ref, rel=0.05)
    assert np.max(np.abs(e - e_ref)) < 0.1 * np.max(np.abs(e_ref))
    assert 1.5e-3 < rmsd_ref < 2.5e-3 and np.max(np.abs(e_ref)) < 5e-3


def test_anti_windup_holds_the_integrator_while_saturated():
    """A persistent error beyond the torque limit: the integrator does not grow."""
    pid = Pid.from_poles(J, D, W, 4e-4, 1e-3, u_max=0.5)
    for _ in range(1000):
        u = pid.update(1.0)                    # Kp * 1 rad = 5.9 N m >> 0.5 N m
    assert pid.integral == 0.0
    assert u > 0.5
    free = Pid.from_poles(J, D, W, 4e-4, 1e-3, u_max=1e9)
    for _ in range(1000):
        free.update(1.0)
    assert free.integral == pytest.approx(free.Ki * 1000 * 4e-4, rel=1e-3)


def test_anti_windup_counts_the_feedforward():
    """The integrator holds when feedforward + feedback is beyond the limit, even if the
    feedback alone is not."""
    pid = Pid.from_poles(J, D, W, 4e-4, 1e-3, u_max=1.0)
    pid.update(0.1, u_ff=0.9)                  # 0.59 + 0.9 > 1
    assert pid.integral == 0.0
    pid.update(0.1, u_ff=0.0)
    assert pid.integral > 0.0


def test_derivative_filter_dc_gain_and_pole():
    """Tustin filter of Kd s / (tau s + 1): a ramp e = r t gives Kd r in steady state."""
    pid = Pid(Kp=0.0, Ki=0.0, Kd=0.2, T=4e-4, tau=1e-3, u_max=1e9)
    u = [pid.update(0.5 * 4e-4 * k) for k in range(200)]
    assert u[-1] == pytest.approx(0.2 * 0.5, rel=1e-9)
