"""The bench as the hardware (issue 10): friction law, two unequal sides, actuator and
computer effects, on the MuJoCo bench and on the rigid ideal plant.

Oracles: the configured friction curve itself (measured on the compiled model by a slow
ramp and by a velocity loop), solve_ivp on the sliding phase, the two-inertia formula for
the coupling mode, and first-order closed forms for the current loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import Metrics, bench, controller, ideal, make_scenario, rates, run, table2_pid
from marc.config import Actuator, Cogging, Coupling, Encoder, PlantConfig, ScenarioError, Side
from marc.sim.bench import BenchPlant
from marc.sim.description import sides_of
from marc.sim.scheduler import simulate
from marc.sim.trajectory import SCurve

TU = 4e-4
NO_ENCODER = Encoder(counts_per_rev=0, noise=0.0)
FC, FS, VS, D = 0.02, 0.03, 0.05, 10e-3
# A nearly weightless disc so that the only torques at play are the command and friction.
FRICTION = PlantConfig(J=20e-4, D=D, U=1e-6, coulomb=FC, breakaway=FS, stribeck_velocity=VS,
                       encoder=NO_ENCODER)
PLANTS = [pytest.param(bench, id='BenchPlant'), pytest.param(ideal, id='IdealPlant')]


def curve(v: float) -> float:
    """The configured friction torque at a steady velocity v > 0 [N m]."""
    return FC + (FS - FC) * math.exp(-(v / VS) ** 2) + D * v


def velocity(plant) -> float:
    return float(plant.data.qvel[0]) if isinstance(plant, BenchPlant) else plant.omega


@pytest.mark.parametrize("Plant", PLANTS)
def test_a_slow_torque_ramp_breaks_away_at_the_static_level(Plant):
    """0.01 N m/s from rest: no motion before the breakaway level, motion within 2 % of it."""
    plant = Plant(FRICTION, TU)
    plant.reset(0.0)
    rate = 0.01
    for k in range(int(2 * FS / rate / TU)):
        u = rate * k * TU
        plant.step(u)
        if abs(plant.angles()[0]) > 1e-7:
            break
    assert u == pytest.approx(FS, rel=0.02)
    assert u >= FS * (1 - 1e-9)              # it held all the way up to the level


@pytest.mark.parametrize("Plant", PLANTS)
@pytest.mark.parametrize("v_target", [0.01, 0.05, 0.1, 0.5, 2.0])
def test_steady_friction_torque_follows_the_stribeck_curve(Plant, v_target):
    """A stiff velocity loop holds v; the mean torque over the last second equals the
    configured curve at the measured velocity within 2 % (Stribeck dip included)."""
    plant = Plant(FRICTION, TU)
    plant.reset(0.0)
    torques, speeds = [], []
    for k in range(int(2.5 / TU)):
        v = velocity(plant)
        u = plant.step(5.0 * (v_target - v) + FS)
        if k * TU > 1.5:
            torques.append(u)
            speeds.append(velocity(plant))
    v = float(np.mean(speeds))
    assert v == pytest.approx(v_target, rel=0.05)
    assert float(np.mean(torques)) == pytest.approx(curve(v), rel=0.02)


@pytest.mark.parametrize("Plant", PLANTS)
def test_a_static_load_below_breakaway_does_not_creep(Plant):
    """Gravity at 0.5 rad plus a push, 0.035 N m in all, against a 0.04 N m breakaway with
    0.02 N m Coulomb: not a nanoradian in 2 s. Above breakaway it moves."""
    cfg = dataclasses.replace(FRICTION, U=0.1, coulomb=0.02, breakaway=0.04)
    plant = Plant(cfg, TU)
    push = 0.035 - 0.1 * math.sin(0.5)
    plant.reset(0.5)
    for _ in range(int(2.0 / TU)):
        plant.step(-push)
    assert abs(plant.angles()[0] - 0.5) < 1e-9
    plant.reset(0.5)
    for _ in range(int(0.5 / TU)):
        plant.step(-push - 0.01)
    assert plant.angles()[0] < 0.5 - 1e-3


def test_ideal_plant_sliding_phase_matches_a_converged_ode_solution():
    """While the velocity stays positive the stick-slip integration is plain RK4 of
    J theta'' = u - D theta' - U sin(theta) - F(theta'): within 1e-9 rad of DOP853."""
    cfg = dataclasses.replace(FRICTION, U=0.1)
    plant = ideal(cfg, TU)
    plant.reset(0.2)
    u = 0.2
    x = np.array([0.2, 0.0])
    rhs = lambda t, s: [s[1], (u - 0.1 * math.sin(s[0]) - curve(s[1])) / 20e-4]  # noqa: E731
    worst = 0.0
    for k in range(1250):                    # 0.5 s
        plant.step(u)
        if k == 0:
            x = np.array([plant.theta, plant.omega])          # past the breakaway step
            continue
        x = solve_ivp(rhs, (0.0, TU), x, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
        worst = max(worst, abs(plant.theta - x[0]))
    assert plant.omega > 0.5
    assert worst < 1e-9


def test_ideal_plant_with_friction_differs_from_without():
    """--plant ideal keeps the scenario's friction: the PID error grows with it."""
    errors = []
    for coulomb in (0.0, 0.03):
        sc = make_scenario(duration=2.0, plant={"kind": "ideal", "coulomb": coulomb})
        errors.append(run(sc).controllers["PID"].rmsd)
    assert errors[1] > 1.2 * errors[0]


def test_coupling_mode_is_the_two_inertia_frequency_of_the_compiled_model():
    """f = sqrt(k (1/J1 + 1/J2)) / (2 pi) with each side's J, within 0.5 % (the gravity
    stiffness U/J is the only difference); 112.5 Hz for table3_bench's J = 64e-4."""
    for sides, k in (((Side(J=30e-4), Side(J=80e-4)), 800.0), ((Side(), Side()), 2000.0)):
        cfg = PlantConfig(J=64e-4, side1=sides[0], side2=sides[1], coupling=Coupling(k, 0.05))
        J1, J2 = (s.J for s in sides_of(cfg))
        want = math.sqrt(k * (1 / J1 + 1 / J2)) / (2 * math.pi)
        assert bench(cfg, TU).coupling_frequency == pytest.approx(want, rel=5e-3)
    assert bench(PlantConfig(J=64e-4), TU).coupling_frequency == pytest.approx(112.5, abs=0.1)
    assert ideal(PlantConfig(), TU).coupling_frequency is None


def test_sides_take_their_own_values_and_shares_of_the_totals():
    cfg = PlantConfig(J=40e-4, D=0.02, U=0.1, coulomb=0.02, breakaway=0.03, motor1_share=0.6,
                      side2=Side(U=0.08, breakaway=0.05, torque_gain=0.9))
    s1, s2 = sides_of(cfg)
    assert (s1.J, s1.D, s1.U, s1.coulomb, s1.breakaway) == pytest.approx(
        (24e-4, 0.012, 0.06, 0.012, 0.018))
    assert (s2.J, s2.U, s2.breakaway, s2.torque_gain) == pytest.approx((16e-4, 0.08, 0.05, 0.9))
    p = bench(cfg, TU).params
    assert (p.J, p.U, p.coulomb, p.breakaway) == pytest.approx(
        (40e-4, 0.14, 0.02, 0.068), rel=1e-9)


def test_breakaway_below_coulomb_is_refused_before_the_run():
    from marc.runs.build import build_run
    from marc.sim.description import PlantError
    with pytest.raises(PlantError, match=r"^plant\.side2\.breakaway: 0\.005 N m is below"):
        build_run(make_scenario(plant={"coulomb": 0.02, "side2": {"breakaway": 0.005}}))


@pytest.mark.parametrize("Plant", PLANTS)
def test_torque_gains_scale_each_motor(Plant):
    """From rest, frictionless and weightless: the two equal sides' mean velocity after Tu
    is (g1 + g2) / 2 u / J Tu (on the bench the sides also twist)."""
    cfg = dataclasses.replace(FRICTION, coulomb=0.0, breakaway=None, D=0.0,
                              side1=Side(torque_gain=1.1), side2=Side(torque_gain=0.7),
                              coupling=Coupling(1e5, 1.0), substeps=8)
    plant = Plant(cfg, TU)
    plant.reset(0.0)
    plant.step(0.1)
    if isinstance(plant, BenchPlant):
        mean_velocity = plant.data.qvel[0] + 0.5 * plant.data.qvel[1]
    else:
        mean_velocity = plant.omega
    assert mean_velocity == pytest.approx(0.5 * (1.1 + 0.7) * 0.1 / 20e-4 * TU, rel=1e-6)


@pytest.mark.parametrize("Plant", PLANTS)
def test_computation_delay_applies_each_command_one_tick_later(Plant):
    cfg = dataclasses.replace(FRICTION, actuator=Actuator(delay_samples=1))
    plant = Plant(cfg, TU)
    plant.reset(0.0)
    assert [plant.step(u) for u in (0.5, -0.2, 0.1)] == [0.0, 0.5, -0.2]


def test_current_loop_is_a_first_order_lag_of_the_configured_bandwidth():
    """Bench: motor torque after a command step is g u (1 - exp(-t / tau)), tau = 1/(2 pi f)."""
    hz = 300.0
    cfg = dataclasses.replace(FRICTION, actuator=Actuator(current_loop_hz=hz))
    plant = bench(cfg, TU)
    plant.reset(0.0)
    tau = 1.0 / (2 * math.pi * hz)
    for k in range(1, 6):
        plant.step(1.0)
        t = k * TU
        assert plant.data.act == pytest.approx([0.5 * (1 - math.exp(-t / tau))] * 2, rel=1e-9)


def test_bench_and_ideal_agree_with_every_effect_and_a_stiff_coupling():
    """Equal, stiffly coupled sides: the bench is the rigid ideal plant; with friction
    (Stribeck), gains, delay, a current loop and cogging on, the PID runs agree within
    2 % of the error (the friction implementations differ: a MuJoCo constraint against
    stick-slip RK4)."""
    cfg = PlantConfig(J=40e-4, coulomb=0.03, breakaway=0.04, encoder=NO_ENCODER,
                      coupling=Coupling(2e4, 1.0), substeps=8,
                      side1=Side(torque_gain=0.95), side2=Side(torque_gain=0.95),
                      actuator=Actuator(delay_samples=1, current_loop_hz=500.0,
                                        cogging=Cogging(0.005, 24)))
    stats = []
    for P in (bench, ideal):
        metrics = Metrics()
        simulate(P(cfg, TU), table2_pid(), SCurve(), rates(), 5000, (metrics,))
        stats.append(metrics)
    assert stats[0].rmsd == pytest.approx(stats[1].rmsd, rel=0.02)
    assert stats[0].max_abs_error == pytest.approx(stats[1].max_abs_error, rel=0.05)


def test_cogging_is_a_generalized_force_of_both_motors():
    cfg = dataclasses.replace(FRICTION, coulomb=0.0, breakaway=None,
                              actuator=Actuator(cogging=Cogging(0.01, 24)))
    plant = bench(cfg, TU)
    plant.reset(0.1)
    want = -0.01 * math.sin(24 * 0.1)
    assert plant.data.qfrc_applied == pytest.approx([2 * want, want], rel=1e-12)
    with pytest.raises(ScenarioError, match="periods_per_rev"):
        make_scenario(plant={"actuator": {"cogging": {"amplitude": 0.01}}})


def _run_hardware(tmp_path_factory, overrides: dict | None = None):
    from conftest import REPO, Recorder
    from marc.config import load
    from marc.results import read_log
    out = tmp_path_factory.mktemp("paper_hardware")
    scenario = load(REPO / "scenarios" / "paper_hardware.yaml", set_values=overrides)
    chunks = Recorder()
    summary = run(scenario, out, extra_sinks=(chunks,))
    return scenario, summary, read_log(out / "run.mcap"), chunks


@pytest.fixture(scope="module")
def paper_hardware(tmp_path_factory):
    """scenarios/paper_hardware.yaml run once: its scenario, summary, log and the loop's own
    (unrounded) chunks."""
    return _run_hardware(tmp_path_factory)


@pytest.fixture(scope="module")
def unequal_hardware(tmp_path_factory):
    """The same bench with sides 10 % apart (45 % of J, D, U and friction on side 1, torque
    gains 1.02 and 0.98) and an 800 N m/rad coupling, so that it carries about 12 mN m RMS:
    the shipped member's sides are 2 % apart, and the coupling carries 5 mN m."""
    return _run_hardware(tmp_path_factory, {"plant.motor1_share": 0.45,
                                            "plant.side1.torque_gain": 1.02,
                                            "plant.coupling.stiffness": 800.0})


@pytest.mark.slow
def test_paper_hardware_coupling_torque_is_the_two_inertia_balance(unequal_hardware):
    """Side 1 of a two-inertia drive: the coupling supplies what motor 1's torque does not,
    tau_c = J1 theta1'' + D1 theta1' + U1 sin(theta1) + F1(theta1') + cogging - g1 u / 2
    (u through the 1 kHz current loop). From the loop's true angle and command (not the
    log's: differentiated twice, its rounding to 21 significant bits, up to 4.8e-7 rad, is
    rad/s^2 of noise), while moving (|theta1'| > 0.2 rad/s: stuck friction is not a function of the
    motion), the RMS of this hand calculation and of the coupling torque agree within
    10 %, and the twist is non-zero."""
    scenario, summary, _, chunks = unequal_hardware
    s1, _ = sides_of(scenario.plant)
    act = scenario.plant.actuator
    for name in ("PID", "I-adaptive"):
        th, u, tc = (chunks.signal(name, f) for f in ("theta1", "u", "coupling_torque"))
        om = np.gradient(th, TU)
        al = np.gradient(om, TU)
        lag = math.exp(-TU * 2 * math.pi * act.current_loop_hz)
        motor = np.zeros_like(u)                  # the current loop's torque at each sample
        for k in range(1, len(u)):
            motor[k] = u[k - 1] + (motor[k - 1] - u[k - 1]) * lag
        friction = np.sign(om) * (s1.coulomb + (s1.breakaway - s1.coulomb)
                                  * np.exp(-(om / s1.stribeck_velocity) ** 2))
        cogging = act.cogging.amplitude * np.sin(act.cogging.periods_per_rev * th)
        hand = (s1.J * al + s1.D * om + s1.U * np.sin(th) + friction + cogging
                - s1.torque_gain * 0.5 * motor)
        moving = np.abs(om) > 0.2
        rms = lambda x: float(np.sqrt(np.mean(x[moving] ** 2)))  # noqa: E731
        assert rms(tc) > 1e-3
        assert rms(hand) == pytest.approx(rms(tc), rel=0.10)
        assert rms(hand - tc) < 0.10 * rms(tc)
        assert summary.controllers[name].twist_rms > 1e-6
        assert summary.controllers[name].coupling_torque_rms > 1e-3


@pytest.mark.slow
def test_paper_hardware_has_four_error_peaks_per_period_at_the_direction_changes(paper_hardware):
    """Paper 5.2.2: four peaks of PID's error per period, with the moves: every prominent
    peak of |e| (scipy.signal.find_peaks, prominence above a third of the largest) lies
    within a move, starting at a direction change, and each 2-move period has four of them.
    I-adaptive's largest errors are its start-up's; the peaks of its settled period
    (prominence above a third of that period's largest) lie within the moves too."""
    from scipy.signal import find_peaks
    scenario, summary, log, _ = paper_hardware
    tr = scenario.trajectory
    period = 2 * (tr.move_time + tr.dwell)
    for name in ("PID", "I-adaptive"):
        e = np.abs(log[name]["error"])
        t = log[name]["t"]
        settled = t >= period
        ref = e.max() if name == "PID" else e[settled].max()
        peaks, _ = find_peaks(e, prominence=ref / 3, distance=int(0.1 / TU))
        if name != "PID":
            peaks = peaks[settled[peaks]]
            assert len(peaks) >= 4, (name, t[peaks])
        phase = np.mod(t[peaks], period / 2)
        assert np.all(phase < tr.move_time + 0.05), (name, t[peaks])
        if name == "PID":
            counts = np.bincount((t[peaks] // period).astype(int), minlength=2)
            assert list(counts) == [4, 4], (name, t[peaks])


def test_settled_rmsd_is_the_rms_after_the_first_period(recorder):
    """summary settled_rmsd = RMS of theta_d - theta1 from t = 2 (move_time + dwell) on."""
    sc = make_scenario(duration=3.0, plant={"kind": "ideal"},
                       trajectory={"move_time": 0.5, "dwell": 0.25})
    summary = run(sc).controllers["PID"]
    stats = Metrics(settle_tick=round(1.5 / TU))
    simulate(ideal(sc.plant, TU), table2_pid(), SCurve.from_config(sc.trajectory), sc.rates,
             sc.n_ticks, sinks=(recorder, stats), name="PID")
    e = recorder.signal("PID", "theta_d") - recorder.signal("PID", "theta1")
    want = float(np.sqrt(np.mean(e[round(1.5 / TU):] ** 2)))
    assert stats.settled_rmsd == pytest.approx(want, rel=1e-12)
    assert summary.settled_rmsd == pytest.approx(want, rel=1e-12)
    assert summary.settled_rmsd != pytest.approx(summary.rmsd, rel=1e-3)


def test_the_default_pe_condition_is_the_papers_kappa_above_zero():
    from marc.config import EstimatorParams
    from marc.control import rls_config
    assert rls_config(EstimatorParams()).kappa_min == 0.0
    assert rls_config(EstimatorParams(), friction=True).kappa_min == 1e-5
    assert rls_config(EstimatorParams(kappa_min=1e-3)).kappa_min == 1e-3


@pytest.mark.parametrize("max_rate", [None, 5.0])
def test_max_rate_bounds_each_step_of_the_feedforward_model(max_rate):
    """With estimator.max_rate the model the feedforward uses moves by at most
    max_rate * T_rls * (initial value) per estimator call; without it the first RLS update
    jumps by more (so the bound is what holds the steps back)."""
    from marc.runs.build import context_for
    est = {} if max_rate is None else {"max_rate": max_rate}
    sc = make_scenario(duration=1.0, plant={"kind": "ideal", "J": 40e-4, "coulomb": 0.0},
                       controllers=[{"name": "Ia", "kind": "marc", "adaptive": True,
                                     "estimator": est}])
    ctrl = controller(sc)
    models, estimate = [], ctrl.estimate

    def spy(obs):
        record = estimate(obs)
        models.append(ctrl.model[:3])
        return record

    ctrl.estimate = spy
    plant = ideal(sc.plant, TU)
    simulate(plant, ctrl, SCurve.from_config(sc.trajectory), sc.rates, sc.n_ticks,
             context=context_for(sc, plant.u_max))
    steps = np.abs(np.diff(np.array(models), axis=0))
    bound = 5.0 * sc.timing.T_rls * np.array([20e-4, 10e-3, 10e-2])
    if max_rate is None:
        assert steps[:, 0].max() > 10 * bound[0]
    else:
        assert np.all(steps <= bound * (1 + 1e-9))
        assert models[-1][0] > 30e-4                  # and it still gets there


def test_calibration_parameters_and_numbers():
    from marc.studies.calibration import FREE, TABLE3, _residuals, table3_numbers
    move = next(p for p in FREE if p.short == "move time")
    assert move.overrides(0.6) == {"trajectory.move_time": 0.6,
                                   "trajectory.dwell": pytest.approx(0.4)}
    friction = next(p for p in FREE if p.short == "Coulomb")
    # the breakaway keeps the scenario's ratio to the Coulomb level (1.5 here)
    sc = make_scenario(plant={"coulomb": 0.02, "breakaway": 0.03})
    assert friction.bound_to(sc).overrides(0.04) == {"plant.coulomb": 0.04,
                                                     "plant.breakaway": pytest.approx(0.06)}
    # breakaway null is the Coulomb level; a frictionless file starts without a ratio
    for plant in ({"coulomb": 0.02}, {"coulomb": 0.0}, {"coulomb": 0.0, "breakaway": 0.0}):
        assert friction.bound_to(make_scenario(plant=plant)).overrides(0.04) == {
            "plant.coulomb": 0.04, "plant.breakaway": pytest.approx(0.04)}
    with pytest.raises(ScenarioError, match="plant.breakaway: 0.03 N m with plant.coulomb 0"):
        friction.bound_to(make_scenario(plant={"coulomb": 0.0, "breakaway": 0.03}))
    assert len(FREE) <= 5
    from types import SimpleNamespace

    from marc.results.summary import FailedController
    summary = SimpleNamespace(controllers={
        **{n: SimpleNamespace(rmsd=v) for n, v in (("PID", 0.02), ("I", 0.014), ("II", 0.016),
                                                    ("I-adaptive", 0.01))},
        "II-adaptive": FailedController(error="diverged")})
    numbers = table3_numbers(summary)
    assert numbers["I / PID"] == pytest.approx(0.7) and math.isnan(numbers["II-adaptive / PID"])
    assert np.all(_residuals(numbers) == 1e3)            # a failed controller: far off
    assert np.all(_residuals(dict(TABLE3)) == 0.0)


@pytest.mark.slow
def test_error_budget_cases_and_shares(tmp_path):
    """The 'all' case is the scenario itself (to the bit), 'none' its baseline plant, and the
    shares follow the stated formula."""
    from conftest import REPO
    from marc.config import load
    from marc.studies.budget import EFFECTS, baseline_plant, budget
    sc = dataclasses.replace(load(REPO / "scenarios" / "paper_hardware.yaml"), duration=1.2)
    result = budget(sc, ("PID",))
    # the file has no cogging: that effect is not run, and said to be absent
    assert result["absent"] == ["cogging"]
    assert list(result["cases"]) == ["none", *(e.name for e in EFFECTS if e.name != "cogging"),
                                     "all"]
    pid = dataclasses.replace(sc, controllers=sc.controllers[:1], expect=())
    assert result["cases"]["all"]["PID"]["rmsd"] == run(pid).controllers["PID"].rmsd
    none = dataclasses.replace(pid, plant=baseline_plant(sc.plant))
    assert result["cases"]["none"]["PID"]["rmsd"] == run(none).controllers["PID"].rmsd
    r = {k: v["PID"]["rmsd"] for k, v in result["cases"].items()}
    share = result["shares"]["Coulomb friction"]["PID"]["rmsd"]
    assert share == pytest.approx((r["Coulomb friction"] ** 2 - r["none"] ** 2)
                                  / (r["all"] ** 2 - r["none"] ** 2))
    assert share > 0.3                        # friction is a large part of the error
    # with cogging on, the cogging case runs and nothing is absent
    act = dataclasses.replace(sc.plant.actuator, cogging=Cogging(0.01, 24))
    cogged = dataclasses.replace(sc, duration=0.2,
                                 plant=dataclasses.replace(sc.plant, actuator=act))
    result = budget(cogged, ("PID",))
    assert result["absent"] == [] and "cogging" in result["cases"]


def test_the_budget_runs_no_effect_the_plant_lacks():
    """No breakaway (breakaway equal to Coulomb, or no friction): the Stribeck case would
    change only a velocity that acts on nothing; the ideal plant has no coupling."""
    from marc.studies.budget import EFFECTS, baseline_plant
    effect = {e.name: e for e in EFFECTS}

    def present(name, **plant):
        p = make_scenario(plant=plant).plant
        return effect[name].present(baseline_plant(p), p)

    assert not present("breakaway / Stribeck", coulomb=0.0)
    assert not present("breakaway / Stribeck", coulomb=0.02, stribeck_velocity=0.05)
    assert present("breakaway / Stribeck", coulomb=0.02, breakaway=0.03)
    assert not present("coupling compliance", kind="ideal")
    assert present("coupling compliance", kind="bench")


@pytest.mark.parametrize("Plant", PLANTS)
def test_a_sliding_body_stops_and_stays_stopped(Plant):
    """Pushed to 0.5 rad/s and released: friction brings it to rest, where it stays (no
    chattering of the friction's sign around zero velocity)."""
    plant = Plant(FRICTION, TU)
    plant.reset(0.0)
    while velocity(plant) < 0.5:
        plant.step(0.2)
    for _ in range(int(0.5 / TU)):                     # stops within about 0.05 s
        plant.step(0.0)
    resting = plant.angles()[0]
    speeds = []
    for _ in range(int(0.5 / TU)):
        plant.step(0.0)
        speeds.append(abs(velocity(plant)))
    assert abs(plant.angles()[0] - resting) < 1e-9
    assert max(speeds) < 1e-6
