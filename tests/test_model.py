"""Physics invariants of the MuJoCo bench (models/bench.xml through BenchPlant)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from conftest import bench, make, rates
from marc.config import Coupling, PlantConfig
from marc.sim.description import describe_plant
from marc.sim.plant import PlantError, model_path


@pytest.mark.parametrize("name", ["bench.xml", "scene.xml"])
def test_models_compile_and_run_random_torque_without_warnings(name):
    """Menagerie-style: 1 s of pseudorandom torque, zero MuJoCo warnings."""
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for _ in range(int(1.0 / model.opt.timestep)):
        data.ctrl[:] = rng.uniform(0.05 * lo, 0.05 * hi)
        mujoco.mj_step(model, data)
    assert all(data.warning[i].number == 0 for i in range(len(data.warning)))
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("cfg", [
    PlantConfig(),
    PlantConfig(J=60e-4, D=15e-3, U=12e-2, coulomb=0.03, motor1_share=0.6),
    PlantConfig(J=13e-4, D=0.0, U=0.0, coulomb=0.0, motor1_share=0.3),
])
def test_effective_parameters_equal_the_scenario(cfg):
    """J, D, U and Coulomb torque of the compiled model equal the scenario to 1e-9 relative."""
    p = bench(cfg, 4e-4).params
    for got, want in ((p.J, cfg.J), (p.D, cfg.D), (p.U, cfg.U), (p.coulomb, cfg.coulomb)):
        assert got == pytest.approx(want, rel=1e-9, abs=1e-15)


def test_mass_matrix_and_gravity_match_eq2_at_any_angle():
    """Rigid motion: M[0,0] = J everywhere and the gravity torque is +U sin(theta) (restoring)."""
    plant = bench(PlantConfig(), 4e-4)
    m, d = plant.model, mujoco.MjData(plant.model)
    for theta in np.linspace(-3.0, 3.0, 13):
        d.qpos[:] = [theta, 0.0]
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(m, d, M)
        assert M[0, 0] == pytest.approx(20e-4, rel=1e-12)
        assert d.qfrc_bias[0] == pytest.approx(10e-2 * math.sin(theta), abs=1e-14)


def test_disc_inertial_is_a_semicircular_disc_of_the_mesh_radius():
    """COM at 4R/(3 pi) below the axis with R the mesh radius; inertia about the axis m R^2/2."""
    plant = bench(PlantConfig(), 4e-4)
    spec = mujoco.MjSpec.from_file(str(model_path("bench.xml")))
    vert = np.reshape(spec.mesh("half_disc").uservert, (-1, 3))
    R = np.max(np.hypot(vert[:, 1], vert[:, 2]))
    assert R == pytest.approx(0.05)
    disc = plant.model.body("disc1")
    assert disc.ipos == pytest.approx([0, 0, -4 * R / (3 * math.pi)], abs=1e-12)
    I_axis = disc.inertia[0] + disc.mass[0] * disc.ipos[2] ** 2
    assert I_axis == pytest.approx(0.5 * disc.mass[0] * R**2, rel=1e-12)


def test_motor2_torque_acts_on_the_absolute_angle_of_rotor2():
    """The nested-hinge pitfall: motor 2's stator is the world, so with a soft coupling its
    torque accelerates rotor 2 alone (qacc of theta1 = 0, theta2'' = tau / J2)."""
    cfg = PlantConfig(U=0.0, D=0.0, coulomb=0.0, coupling=Coupling(stiffness=1e-6, damping=0.0))
    plant = bench(cfg, 4e-4)
    m, d = plant.model, plant.data
    d.ctrl[:] = [0.0, 0.01]
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(0.0, abs=1e-12)
    assert d.qacc[0] + d.qacc[1] == pytest.approx(0.01 / 10e-4, rel=1e-9)
    d.ctrl[:] = [0.01, 0.0]
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(0.01 / 10e-4, rel=1e-9)
    assert d.qacc[0] + d.qacc[1] == pytest.approx(0.0, abs=1e-12)


def test_coupling_resonance_matches_two_inertia_formula():
    """Free twist oscillation at sqrt(k (1/J1 + 1/J2)) / (2 pi) = 201.3 Hz for the defaults."""
    cfg = PlantConfig(U=0.0, D=0.0, coulomb=0.0, coupling=Coupling(stiffness=800.0, damping=0.0))
    plant = bench(cfg, 4e-4)
    m, d = plant.model, plant.data
    d.qpos[1] = 1e-3
    twist = []
    for _ in range(4000):                      # 0.4 s at dt = 1e-4 s
        mujoco.mj_step(m, d)
        twist.append(d.qpos[1])
    twist = np.array(twist)
    crossings = np.flatnonzero(np.diff(np.sign(twist)) != 0)
    f = (len(crossings) - 1) / 2 / ((crossings[-1] - crossings[0]) * m.opt.timestep)
    assert f == pytest.approx(math.sqrt(800 * (1 / 10e-4 + 1 / 10e-4)) / (2 * math.pi), rel=5e-3)


def test_energy_is_conserved_without_damping_and_friction():
    """dm_control-style: a free swing keeps kinetic + potential (gravity and spring) energy."""
    cfg = PlantConfig(D=0.0, coulomb=0.0, motor1_share=0.6,
                      coupling=Coupling(stiffness=800.0, damping=0.0))
    plant = bench(cfg, 4e-4)
    m, d = plant.model, plant.data
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d.qpos[:] = [1.2, 0.0]
    mujoco.mj_forward(m, d)
    e0 = d.energy.sum()
    energies = []
    for _ in range(20000):                     # 2 s
        mujoco.mj_step(m, d)
        energies.append(d.energy.sum())
    swing = 10e-2 * (1 - math.cos(1.2))        # energy scale of the swing [J]
    assert np.max(np.abs(np.array(energies) - e0)) < 1e-3 * swing


def test_step_n_equals_n_single_steps():
    """BenchPlant.step holds the torque over Tu = substeps physics steps."""
    cfg = PlantConfig()
    a, b = bench(cfg, 4e-4), bench(cfg, 4e-4)
    a.reset(0.3)
    b.reset(0.3)
    for u in (0.2, -0.1, 0.05):
        a.step(u)
        b.data.ctrl[:] = 0.5 * u
        for _ in range(cfg.substeps):
            mujoco.mj_step(b.model, b.data)
    assert np.array_equal(a.data.qpos, b.data.qpos)
    assert a.data.time == pytest.approx(3 * 4e-4)


def test_coulomb_friction_holds_a_static_load_without_creep():
    """frictionloss with noslip: a load below the Coulomb torque does not move the rotor."""
    cfg = PlantConfig(coulomb=0.02)
    plant = bench(cfg, 4e-4)
    plant.reset(0.5)
    hold = 10e-2 * math.sin(0.5) - 0.015       # gravity not balanced by 0.015 N m < 0.02 N m
    for _ in range(2500):                      # 1 s
        plant.step(hold)
    assert abs(plant.angles()[0] - 0.5) < 1e-9
    plant.reset(0.5)
    for _ in range(2500):                      # above the Coulomb torque it must move
        plant.step(10e-2 * math.sin(0.5) - 0.03)
    assert plant.angles()[0] < 0.5 - 1e-3


class Bang:
    """Commands +100 N m for 10 ticks, then -100 N m."""

    def reset(self, context):
        self.limit = context.torque_limit

    def update(self, obs):
        return 100.0 if obs.k < 10 else -100.0


@pytest.mark.parametrize("kind", ["bench", "ideal"])
def test_torque_limit_is_twice_the_motor_peak_and_applied_by_the_scheduler(kind, recorder):
    """The scheduler saturates the command at the plant's limit, 2 x 15.27 N m, on both
    plants (the one place a command is saturated); the bench splits it over two motors."""
    from marc.sim.scheduler import simulate
    from marc.sim.trajectory import SCurve
    plant = make(PlantConfig(kind=kind), 4e-4)
    ctrl = Bang()
    simulate(plant, ctrl, SCurve(), rates(), 20, (recorder,), name="bang")
    assert ctrl.limit == pytest.approx(2 * 15.27)
    u = recorder.signal("bang", "u")
    assert u[:10] == pytest.approx([2 * 15.27] * 10) and u[10:] == pytest.approx([-2 * 15.27] * 10)
    if kind == "bench":
        assert plant.data.ctrl == pytest.approx([-15.27, -15.27])


def test_inertia_too_small_for_the_discs_is_a_clear_error():
    with pytest.raises(PlantError, match="plant.J"):
        bench(PlantConfig(J=1e-4, U=1.0), 4e-4)


def test_encoder_quantizes_to_counts_per_revolution():
    from marc.config import Encoder
    plant = bench(PlantConfig(encoder=Encoder(counts_per_rev=4096, noise=0.0)), 4e-4)
    q = 2 * math.pi / 4096
    for theta in (0.0, 0.1234, -1.0, 0.5 * q + 1e-9):
        plant.reset(theta)
        y = plant.measure()
        assert abs(y - theta) <= 0.5 * q + 1e-15
        assert y / q == pytest.approx(round(y / q), abs=1e-9)


def test_mujoco_warning_raises_with_the_time():
    """A non-finite torque command trips MuJoCo's bad-control warning; the plant reports it
    with the simulated time instead of running on."""
    plant = bench(PlantConfig(), 4e-4)
    plant.step(0.0)
    plant.step(float("nan"))
    with pytest.raises(PlantError, match=r"^t = 0\.0008 s: MuJoCo warning mjWARN_BADCTRL"):
        plant.check_warnings()


def test_reconfigure_equals_a_fresh_build():
    """A sweep worker reconfigures one compiled model: the same trajectory, to the bit, as a
    plant built from scratch, for a change of every parameter."""
    first = PlantConfig()
    second = PlantConfig(J=50e-4, D=17e-3, U=13e-2, coulomb=0.02, motor1_share=0.6,
                         coupling=Coupling(stiffness=1200.0, damping=0.02), torque_limit=10.0)
    reused = bench(first, 4e-4)
    reused.reconfigure(describe_plant(second, 4e-4), seed=0)
    fresh = bench(second, 4e-4)
    assert reused.params == fresh.params
    for plant in (reused, fresh):
        plant.reset(0.3)
    rng = np.random.default_rng(5)
    for u in rng.uniform(-0.5, 0.5, 500):
        reused.step(u)
        fresh.step(u)
    assert np.array_equal(reused.data.qpos, fresh.data.qpos)
    assert np.array_equal(reused.data.qvel, fresh.data.qvel)
