"""Frequency responses measured with the loop closed, against python-control's models.

Oracles: the sampled loop of :mod:`marc.analysis.linear` (python-control) on the ideal
plant without friction, cogging, delay and current loop; the compiled coupling mode of
:func:`marc.analysis.linear.coupling_mode_hz` on the bench of paper_hardware.yaml; the
margins of :func:`marc.analysis.linear.margins` for the margins read from measured data.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from conftest import REPO
from marc.analysis.frequency import image_ratio, measured_margins, multisine
from marc.analysis.linear import coupling_mode_hz, discrete_pid, loop, margins, rigid_plant
from marc.cli.main import main
from marc.config import load
from marc.control.interface import Model
from marc.studies import frf
from marc.studies.frf_models import cogging_stiffness, pid_loops, plant_models, response
from marc.studies.frf_study import refine_mode

HARDWARE = REPO / "scenarios" / "paper_hardware.yaml"
UNEQUAL = ["plant.motor1_share=0.45", "plant.side1.torque_gain=1.02",
           "plant.coupling.stiffness=800"]
LINEAR = ["plant.actuator.cogging.amplitude=0", "plant.actuator.delay_samples=0",
          "plant.actuator.current_loop_hz=null", "plant.coulomb=0", "plant.breakaway=null"]


def _db_deg(H: np.ndarray, model: np.ndarray) -> tuple[float, float]:
    ratio = H / model
    return (float(np.abs(20 * np.log10(np.abs(ratio))).max()),
            float(np.abs(np.degrees(np.angle(ratio))).max()))


def _input_test(sc, kind, band, frictionless=False, theta0=0.0):
    built = frf.build(sc, kind, frictionless)
    t = sc.timing
    grid = frf.measurement_grid(band, 20, t.Tu, t.Tr)
    w = frf.torque_excitation(grid, frf.torque_amplitudes(grid, 0.2, 1.0), t.Tu, 0)
    test = frf.run_test(built, 0, grid, 2, theta0, frf.hold(theta0), w, None)
    return built, grid, test, frf.input_test(test, t.Tu)


@pytest.mark.slow
@pytest.mark.parametrize("theta0", [0.0, math.radians(45.0)])
def test_ideal_plant_matches_python_control(theta0):
    """P, S, T of PID on the linear ideal plant: within 0.5 dB and 3 deg of the sampled
    loop at every line 1-200 Hz, at theta0 = 0 and 45 deg (U cos theta0)."""
    sc = load(HARDWARE, LINEAR)
    built, grid, _, got = _input_test(sc, "ideal", (1.0, 200.0), theta0=theta0)
    nominal = Model(sc.nominal.J, sc.nominal.D, sc.nominal.U)
    models = plant_models(built.description, "ideal", nominal, theta0)
    lp = pid_loops(models, nominal, (10 * math.pi, 1e-3), sc.timing.Tu, 0)["true"]
    for key in ("P", "S", "T"):
        db, deg = _db_deg(got[key].complex.ravel(), response(getattr(lp, key), grid.freqs_hz))
        assert db < 0.5 and deg < 3.0, (key, db, deg)


def test_reference_to_error_of_pid_is_s_and_has_no_images():
    """E / Theta_d of PID is S of the same loop (0.5 dB, 3 deg); a time-invariant loop
    makes no images at 1/Tr - f."""
    sc = load(HARDWARE, LINEAR + ["duration=1"])
    built = frf.build(sc, "ideal", False)
    t = sc.timing
    grid = frf.measurement_grid((2.0, 200.0), 10, t.Tu, t.Tr)
    test = frf.run_test(built, 0, grid, 2, 0.0, frf.reference_multisine(grid, 2e-4, 0.0, 1),
                        np.zeros(1), None)
    got = frf.reference_test(test, t.Tu, t.Tr, 0.0)
    C = discrete_pid(sc.nominal.J, sc.nominal.D, 10 * math.pi, t.Ty, 1e-3)
    p = built.plant.params
    S = loop(rigid_plant(p.J, p.D, p.U), C, t.Tu, theta0=0.0).S
    db, deg = _db_deg(got["E"].complex.ravel(), response(S, grid.freqs_hz))
    assert db < 0.5 and deg < 3.0
    assert np.nanmax(got["image_ratio"]) < 1e-2


@pytest.mark.slow
def test_coupling_resonance_on_the_hardware_bench():
    """With the paper's friction and cogging, the dense test about the largest peak of
    |P| over the rigid model's finds the coupling mode within 5 % of coupling_mode_hz (the
    grid fit alone is not asked to). The sides are made 10 % apart and the coupling 800
    N m/rad: on the shipped member's sides, 2 % apart, motor 1 barely sees the mode."""
    sc = load(HARDWARE, UNEQUAL + ["plant.actuator.cogging.amplitude=0.0132"])
    built, grid, _, got = _input_test(sc, "bench", (30.0, 200.0))
    nominal = Model(sc.nominal.J, sc.nominal.D, sc.nominal.U)
    models = plant_models(built.description, "bench", nominal, 0.0)
    found = refine_mode(built, 0, got["P"], models, frf.FrfOptions(), ())
    s1, s2 = built.description.sides
    mode = coupling_mode_hz(s1.J, s2.J, s1.U, s2.U, built.description.coupling.stiffness, 0.0,
                            cogging_stiffness(built.description, 0.0))
    assert found["refined_hz"] == pytest.approx(mode, rel=0.05)


@pytest.mark.slow
def test_bench_matches_the_rigid_model_below_a_tenth_of_the_mode():
    """Friction off (cogging, gains, delay and current loop kept, linearized in the model):
    the bench's P within 1 dB of the rigid model below f_mode / 10."""
    sc = load(HARDWARE)
    built, grid, _, got = _input_test(sc, "bench", (1.0, 200.0), frictionless=True)
    nominal = Model(sc.nominal.J, sc.nominal.D, sc.nominal.U)
    rigid = control.sample_system(plant_models(built.description, "bench", nominal, 0.0).rigid,
                                  sc.timing.Tu, method="zoh")
    low = grid.freqs_hz <= built.plant.coupling_frequency / 10.0
    H = got["P"].complex.ravel()[low]
    db, _ = _db_deg(H, response(rigid, grid.freqs_hz[low]))
    assert db < 1.0


def test_margins_read_from_data_are_the_models():
    """measured_margins on S and T sampled from the model at 200 lines per decade gives
    margins()'s phase margin within 0.5 deg, gain margin within 2 %, crossovers within 1 %."""
    C = discrete_pid(20e-4, 10e-3, 10 * math.pi, 4e-4, 1e-3)
    lp = loop(rigid_plant(20e-4, 10e-3, 0.1), C, 4e-4, 1, theta0=0.0)
    f = np.geomspace(1.0, 1000.0, 601)
    w = 2 * math.pi * f
    S = control.FrequencyResponseData(response(lp.S, f), w, dt=4e-4)
    T = control.FrequencyResponseData(response(lp.T, f), w, dt=4e-4)
    got, want = measured_margins(S, T), margins(lp)
    assert got.phase_margin_deg == pytest.approx(want.phase_margin_deg, abs=0.5)
    assert got.gain_margin == pytest.approx(want.gain_margin, rel=0.02)
    assert got.gain_crossover_hz == pytest.approx(want.gain_crossover_hz, rel=0.01)
    assert got.bandwidth_hz == pytest.approx(want.bandwidth_hz, rel=0.01)
    assert got.modulus_margin == pytest.approx(want.modulus_margin, rel=0.01)


def test_image_ratio_sees_a_two_periodic_gain():
    """y = (1 + (-1)^k / 2) u, a gain periodic in 2 samples: the image of a line at f sits
    at 1/(2 Tu) - f with half the line's amplitude."""
    n, Tu = 1000, 1e-3
    f = np.array([10.0, 37.0])
    u = multisine(f, 1.0, n * Tu, Tu, 0)
    y = u * (1.0 + 0.5 * (-1.0) ** np.arange(n))
    assert image_ratio(y, Tu, f, 1, 0, 2 * Tu) == pytest.approx([0.5, 0.5], rel=1e-9)


@pytest.mark.parametrize("args, field", [
    (["--band", "10", "5"], "band_hz (--band): f0 = 10 Hz must be below f1 = 5 Hz"),
    (["--band", "1", "2000"], "Nyquist"),
    (["--amplitude", "20"], "amplitude (--amplitude): 20 N m at the top line saturates"),
    (["--periods", "0"], "periods (--periods)"),
    (["--controller", "nope"], "--controller: 'nope' is not a controller of paper_hardware"),
])
def test_bad_input_is_one_line_and_exit_2(args, field, capsys, tmp_path):
    status = main(["frf", str(HARDWARE), "--plant", "ideal", "--out", str(tmp_path / "o"),
                   *args])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and field in err, err
    assert not (tmp_path / "o").exists()
