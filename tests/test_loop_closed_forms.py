"""A reference and a disturbance through the whole run, against closed forms (issue 22): the
sine response of the linear ideal plant under PID against python-control's sampled loop at
the sine's frequency, and the steady-state error of a step torque under the PID's integral
action on the frictionless ideal plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

import marc
from conftest import REPO
from marc.control.interface import Model
from marc.studies import frf
from marc.studies.frf_models import pid_loops, plant_models, response

HARDWARE = REPO / "scenarios" / "paper_hardware.yaml"
LINEAR = {"plant.actuator.cogging.amplitude": 0, "plant.actuator.delay_samples": 0,
          "plant.actuator.current_loop_hz": None, "plant.coulomb": 0, "plant.breakaway": None,
          "plant.encoder.counts_per_rev": 0}
PID_ONLY = {"controllers": [{"name": "PID", "kind": "pid"}], "expect": []}


@pytest.mark.parametrize("f_hz", [2.0, 8.0, 20.0])
def test_sine_response_is_the_loops_T_at_its_frequency(f_hz):
    """gain and phase of theta over theta_d (summary.json's sine_response, fitted over the
    second half) equal T(e^{j w Tu}) of the sampled PID loop within 1 % (complex)."""
    sc = marc.load_scenario(HARDWARE, overrides={
        **LINEAR, **PID_ONLY, "duration": 3.0,
        "trajectory": {"profile": "sine", "amplitude_deg": 0.5, "frequency_hz": f_hz}})
    result = marc.run(sc, plant="ideal")
    got = result.controllers["PID"].sine_response
    measured = got["gain"] * np.exp(1j * math.radians(got["phase_deg"]))
    nominal = Model(sc.nominal.J, sc.nominal.D, sc.nominal.U)
    built = frf.build(sc, "ideal", False)
    models = plant_models(built.description, "ideal", nominal, 0.0)
    pid = next(c for c in sc.controllers if c.name == "PID")
    loops = pid_loops(models, nominal, (pid.pole, pid.derivative_tau), sc.timing.Tu, 0)
    T = complex(response(loops["true"].T, np.array([f_hz]))[0])
    assert abs(measured / T - 1.0) < 0.01, (measured, T)


def test_a_step_torque_leaves_no_steady_state_error_under_integral_action():
    """A 0.1 N m step on the frictionless ideal plant, reference held at 0: the error peaks,
    then the PID's integral brings it back to 0 (below 1e-6 of its peak at the end; the
    encoder's quantization is off, as it would leave up to half a count)."""
    sc = marc.load_scenario(HARDWARE, overrides={
        **LINEAR, **PID_ONLY, "duration": 3.0,
        "trajectory": {"profile": "step", "amplitude_deg": 0.0},
        "plant.disturbances": [{"kind": "step", "side": 1, "amplitude": 0.1, "time": 0.2}]})
    c = marc.run(sc, plant="ideal").controllers["PID"]
    e = c.theta_d - c.theta1
    peak = np.max(np.abs(e))
    assert peak > 1e-3      # the torque moved the table
    assert np.max(np.abs(e[c.t > 2.8])) < 1e-6 * peak, (peak, e[-1])
