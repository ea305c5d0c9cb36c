"""The MuJoCo two-motor bench of ``models/bench.xml`` (see :mod:`marc.sim.plant` for the
symbols and the order of the effects between the command and the motion)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from marc.sim.description import PlantDescription, PlantError, PlantParams, load_change_time
from marc.sim.encoder import Encoder
from marc.sim.model_files import model_path

__all__ = ["BenchPlant"]

SUBSTEP_SENSOR = "marc_theta1_substeps"
"""The jointpos sensor of theta1 whose history buffer (``nsample`` = substeps, no delay: the
simulation is unaffected) keeps motor 1's angle at the start of each physics step of a tick,
so that one ``mj_step(m, d, substeps)`` call records the substeps."""

_LAYOUT_HOLDS: dict[int, bool] = {}
"""Substeps -> whether the history buffer is laid out as :meth:`BenchPlant._history_slice`
reads it (checked on the first plant of each)."""


def _ignore(message: str) -> None:
    """MuJoCo warning callback: marc reads the warning counters instead (check_warnings)."""


def _quiet_mujoco() -> None:
    """Keep MuJoCo from printing its warnings and writing MUJOCO_LOG.TXT: every warning is
    still counted in ``MjData.warning`` and turned into one line by :meth:`check_warnings`."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_ignore)


class BenchPlant:
    """The MuJoCo two-motor bench of ``models/bench.xml``, stepped at Tu.

    The model is edited per scenario through :class:`mujoco.MjSpec`: each side gets its own
    J, D, U, friction and motor torque gain (:class:`~marc.sim.description.PlantDescription`).
    U sets the disc masses (m = U_side / (g 4R/(3 pi)), R from the disc mesh), the rotor
    inertia makes up the rest of the side's J. Physics timestep = Tu / substeps.

    Friction: each bearing is a MuJoCo ``frictionloss`` (dry friction as a constraint, made
    hard by ``noslip_iterations``, so a static load below the level does not creep). With
    breakaway above the Coulomb level, the level is set before every physics step from the
    side's velocity, Fc + (Fs - Fc) exp(-(v / v_s)^2): Fs holds at rest and the friction of
    a sliding side follows the Stribeck curve. A current loop is MuJoCo's exact first-order
    actuator filter (``dyntype="filterexact"``); cogging is a generalized force set before
    every physics step.

    Substep recording (``step(u, substeps=...)``) is one C call per tick where no force is
    set per physics step and there are several substeps: a jointpos sensor of theta1 with a
    history of ``substeps`` samples (:data:`SUBSTEP_SENSOR`, history only, so it does not act
    on the motion) holds the angle before each of the tick's steps, i.e. after the previous
    one. The sensor is computed only while a run records (switched off by :meth:`reset`, on
    by the first recording step).

    Parameters
    ----------
    desc : PlantDescription
        The resolved plant (:func:`marc.sim.description.describe_plant`).
    Tu : float
        Control period [s]; each :meth:`step` advances this much.
    seed : int
        Seed of the encoder noise.
    xml_path : str or Path, optional
        Model file; defaults to the packaged ``models/bench.xml``.

    Raises
    ------
    PlantError
        If the parameters cannot be realized (e.g. J too small for the discs U needs).
    """

    kind = "bench"

    def __init__(self, desc: PlantDescription, Tu: float, seed: int = 0,
                 xml_path: str | Path | None = None) -> None:
        _quiet_mujoco()
        self.Tu = Tu
        self.substeps = desc.substeps
        self._xml_path = xml_path
        self._compile(desc)
        self.encoder = Encoder.from_config(desc.encoder, Tu, seed)
        self.reset()

    def _compile(self, desc: PlantDescription) -> None:
        """Build the model from the spec with desc's structure (current loop or not)."""
        self.desc = self._configured = desc
        spec = mujoco.MjSpec.from_file(str(self._xml_path or model_path("bench.xml")))
        self._configure(spec, desc, self.Tu / desc.substeps)
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise PlantError(f"plant: MuJoCo cannot compile the bench ({exc})") from None
        self.data = mujoco.MjData(self.model)
        self._current_loop = desc.actuator.current_loop_hz is not None
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._ctrl = self.data.ctrl
        self._qfrc = self.data.qfrc_applied
        self._frictionloss = (self.model.dof_frictionloss, self.model.tendon_frictionloss)
        self._t2 = self.model.tendon("theta2").id
        self._coupling_dof = self.model.joint("coupling").dofadr[0]
        # The history's values after substeps 1 .. n - 1, a view kept for every tick. At 1
        # substep a tick is one mj_step either way: the step records qpos itself.
        where = self._history_slice(desc.substeps) if desc.substeps > 1 else None
        self._recorded = self.data.history[where] if where is not None else None
        self._sensing = True
        self._sense(False)
        self._apply(desc)

    def _history_slice(self, n: int) -> slice | None:
        """Where :data:`SUBSTEP_SENSOR`'s history holds the angles after physics steps
        1 .. n - 1 of a tick, oldest first (step n's is qpos); None if the buffer is not
        laid out as expected (the substeps are then recorded by stepping one at a time).

        The buffer of a sensor is [user slot, cursor, n times, n values]; a tick of n steps
        brings the cursor back to where :func:`mujoco.mj_resetData` puts it (the newest
        sample last). Checked on scratch data against single steps, bit for bit, once per
        process and number of substeps (it is MuJoCo's layout, not the model's).
        """
        m = self.model
        adr = int(m.sensor_historyadr[m.sensor(SUBSTEP_SENSOR).id])
        where = slice(adr + 3 + n, adr + 2 + 2 * n)
        if n not in _LAYOUT_HOLDS:
            a, b = mujoco.MjData(m), mujoco.MjData(m)
            for d in (a, b):
                d.qpos[0], d.qvel[0], d.ctrl[:] = 0.1, 1.0, 0.01
            expected = []
            for _ in range(2):                  # two ticks: the cursor comes back
                mujoco.mj_step(m, a, n)
                expected.clear()
                for _ in range(n):
                    mujoco.mj_step(m, b)
                    expected.append(b.qpos.item(0))
            _LAYOUT_HOLDS[n] = a.history[where].tolist() + [a.qpos.item(0)] == expected
        return where if _LAYOUT_HOLDS[n] else None

    def _sense(self, on: bool) -> None:
        """Compute the sensors (the substep history) in every physics step, or not."""
        if on != self._sensing:
            self._sensing = on
            bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
            flags = int(self.model.opt.disableflags)
            self.model.opt.disableflags = (flags & ~bit) if on else (flags | bit)

    def _apply(self, desc: PlantDescription) -> None:
        """Python-side settings of desc: limits, friction law, cogging, delay, readouts."""
        self.desc = desc
        self.u_max = 2.0 * desc.torque_limit
        sides = desc.sides
        self._friction_law = any(side.has_breakaway for side in sides)
        self._laws = tuple(side.stribeck_law for side in sides)
        cog = desc.actuator.cogging
        self._cog = (cog.amplitude, float(cog.periods_per_rev)) if cog.amplitude > 0 else None
        self._per_substep = self._friction_law or self._cog is not None
        self._delay = desc.actuator.delay_samples == 1
        m = self.model
        self._k_c = float(m.jnt_stiffness[m.joint("coupling").id])
        self._c_c = float(m.dof_damping[self._coupling_dof])
        self.params = self._effective_params()
        self.coupling_frequency = self._coupling_frequency()

    @staticmethod
    def _disc_geometry(spec: mujoco.MjSpec) -> tuple[float, float]:
        """Radius and thickness [m] of the semicircular disc mesh as written in the file.

        The vertices are read from the spec: the compiled mesh is re-centred at its centroid.
        """
        vert = np.asarray(spec.mesh("half_disc").uservert, dtype=float).reshape(-1, 3)
        return float(np.max(np.hypot(vert[:, 1], vert[:, 2]))), float(np.ptp(vert[:, 0]))

    def _configure(self, spec: mujoco.MjSpec, desc: PlantDescription, dt: float) -> None:
        self._geometry = self._disc_geometry(spec) + (-spec.option.gravity[2],)
        spec.option.timestep = dt
        # Keep MuJoCo from silently resetting the state on a bad acceleration: the scheduler
        # sees the non-finite state and stops the run with the time.
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
        if desc.substeps > 1:
            sensor = spec.add_sensor(name=SUBSTEP_SENSOR, type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                                     objtype=mujoco.mjtObj.mjOBJ_JOINT, objname="theta1")
            sensor.nsample = desc.substeps
        p = self._parameters(desc)
        for side in (1, 2):
            disc, rotor = spec.body(f"disc{side}"), spec.body(f"rotor{side}")
            disc.mass, disc.ipos, disc.inertia = p[f"disc{side}"]
            rotor.inertia = p[f"rotor{side}"]
            disc.explicitinertial = rotor.explicitinertial = True
        # MuJoCo 4 stores damping and stiffness as [linear, polynomial terms...]: linear only.
        for bearing, (damping, friction) in ((spec.joint("theta1"), p["bearing1"]),
                                             (spec.tendon("theta2"), p["bearing2"])):
            bearing.damping = [damping, 0.0, 0.0]
            bearing.frictionloss = friction
        coupling = spec.joint("coupling")
        coupling.stiffness = [p["coupling"][0], 0.0, 0.0]
        coupling.damping = [p["coupling"][1], 0.0, 0.0]
        hz = desc.actuator.current_loop_hz
        for act, gain in zip(spec.actuators, p["gains"]):
            act.ctrlrange = [-desc.torque_limit, desc.torque_limit]
            act.gear[0] = gain
            if hz is not None:             # first-order current loop, integrated exactly
                act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
                act.dynprm[0] = 1.0 / (2.0 * math.pi * hz)

    def _parameters(self, desc: PlantDescription) -> dict:
        """MJCF values realizing the scenario's sides, coupling and motors."""
        R, h, g = self._geometry
        r_com = 4.0 * R / (3.0 * math.pi)         # COM of a semicircular disc
        out: dict = {}
        for n, side in zip((1, 2), desc.sides):
            m = side.U / (g * r_com)
            I_axis = 0.5 * m * R**2                  # semicircular disc about its axis
            I_rotor = side.J - I_axis
            if I_rotor <= 0.0:
                where, value = side.J_source
                raise PlantError(
                    f"{where}: {value:g} kg m^2 is too small: side {n} ({side.J:g} kg m^2) "
                    f"needs more than {I_axis:.4g} kg m^2 of disc inertia to carry its "
                    f"U = {side.U:g} N m (disc radius {R:g} m)")
            in_plane = 0.25 * m * R**2 + m * h**2 / 12.0
            out[f"disc{n}"] = (m, [0.0, 0.0, -r_com],
                               [I_axis - m * r_com**2, in_plane - m * r_com**2, in_plane])
            out[f"rotor{n}"] = [I_rotor, I_rotor, I_rotor]
            out[f"bearing{n}"] = (side.D, side.breakaway)      # at rest: the static level
        out["coupling"] = (desc.coupling.stiffness, desc.coupling.damping)
        out["gains"] = tuple(side.torque_gain for side in desc.sides)
        return out

    def reconfigure(self, desc: PlantDescription, seed: int) -> None:
        """Apply another scenario's plant to the compiled model, without recompiling.

        Same effect as building a new plant from ``desc`` (tested to the bit): the inertials,
        damping, friction, coupling, motor gains and torque limits are written into the
        ``MjModel`` and ``mj_setConst`` recomputes what depends on them. A sweep worker keeps
        one plant. A change of structure (a current loop switched on or off) recompiles.

        Parameters
        ----------
        desc : PlantDescription
            The new plant; ``substeps`` must equal this plant's.
        seed : int
            Seed of the encoder noise.

        Raises
        ------
        ValueError
            If ``substeps`` differs (the timestep is fixed at compile time here).
        PlantError
            If the parameters cannot be realized.
        """
        if desc.substeps != self.substeps:
            raise ValueError("reconfigure keeps the timestep: substeps must not change")
        if (desc.actuator.current_loop_hz is not None) != self._current_loop:
            self._compile(desc)
        else:
            self._write_parameters(desc)
            self._configured = desc
        self.encoder = Encoder.from_config(desc.encoder, self.Tu, seed)
        self.reset()

    def _write_parameters(self, desc: PlantDescription) -> None:
        """Write desc's inertials, damping, friction, coupling, gains and limits into the
        compiled model and recompute its constants; the state (qpos, qvel, act, time) is
        kept."""
        p = self._parameters(desc)
        m, d = self.model, self.data
        for side in (1, 2):
            disc, rotor = m.body(f"disc{side}"), m.body(f"rotor{side}")
            disc.mass[0], disc.ipos[:], disc.inertia[:] = p[f"disc{side}"]
            rotor.inertia[:] = p[f"rotor{side}"]
        t2 = self._t2
        m.dof_damping[0], m.dof_frictionloss[0] = p["bearing1"]
        m.tendon_damping[t2], m.tendon_frictionloss[t2] = p["bearing2"]
        m.jnt_stiffness[m.joint("coupling").id] = p["coupling"][0]
        m.dof_damping[self._coupling_dof] = p["coupling"][1]
        m.actuator_ctrlrange[:] = [-desc.torque_limit, desc.torque_limit]
        m.actuator_gear[:, 0] = p["gains"]
        if self._current_loop:
            m.actuator_dynprm[:, 0] = 1.0 / (2.0 * math.pi * desc.actuator.current_loop_hz)
        state = (d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.time)
        mujoco.mj_setConst(m, d)
        d.qpos[:], d.qvel[:], d.act[:], d.time = state
        self._apply(desc)

    def _load_change(self) -> None:
        """Fault: J and U of both sides jump by the configured factors, at the current state."""
        change = self.desc.load_change
        self._write_parameters(self.desc.scaled(change.J_factor, change.U_factor))
        self._change_at = None

    def _effective_params(self) -> PlantParams:
        """J, D, U and friction of the compiled model for rigid motion (no twist)."""
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        d.qpos[:] = [math.pi / 2, 0.0]
        mujoco.mj_forward(m, d)
        totals = self.desc.totals
        return PlantParams(J=float(M[0, 0]),
                           D=float(m.dof_damping[0] + m.tendon_damping[self._t2]),
                           U=float(d.qfrc_bias[0]),
                           coulomb=totals.coulomb, breakaway=totals.breakaway)

    def _coupling_frequency(self) -> float:
        """Natural frequency of the coupling mode [Hz] of the compiled model at rest.

        The undamped eigenfrequencies of M q'' + K q = 0 at the hanging position, K being
        the coupling stiffness and the gravity stiffness (d qfrc_bias / d q by a central
        difference); the coupling mode is the higher one.
        """
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        K = np.zeros((m.nv, m.nv))
        eps = 1e-6
        for j in range(m.nv):
            col = []
            for sign in (1.0, -1.0):
                d.qpos[:] = 0.0
                d.qpos[j] = sign * eps
                mujoco.mj_forward(m, d)
                col.append(d.qfrc_bias.copy() - d.qfrc_passive.copy())
            K[:, j] = (col[0] - col[1]) / (2.0 * eps)
        omega2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
        return float(math.sqrt(max(omega2.max(), 0.0)) / (2.0 * math.pi))

    def reset(self, theta0: float = 0.0, omega0: float = 0.0) -> None:
        """Both rotors at angle ``theta0`` [rad] and velocity ``omega0`` [rad/s], no twist;
        restart the encoder noise; undo a load change of the previous run."""
        if self.desc is not self._configured:
            self._write_parameters(self._configured)
        self._change_at = load_change_time(self.desc.load_change, self.Tu)
        mujoco.mj_resetData(self.model, self.data)
        self._sense(False)
        self._qpos[0] = theta0
        self._qvel[0] = omega0
        self._pending = 0.0
        self._ext = (0.0, 0.0)
        if self._per_substep:
            self._substep_forces()
        mujoco.mj_forward(self.model, self.data)
        self.encoder.reset()

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.data.time

    def _substep_forces(self) -> None:
        """Before a physics step: friction levels from the sides' velocities, cogging."""
        q, qv = self._qpos, self._qvel
        if self._friction_law:
            (c1, s1, iv1), (c2, s2, iv2) = self._laws
            dof, tendon = self._frictionloss
            v0 = qv.item(0)
            v1, v2 = v0 * iv1, (v0 + qv.item(1)) * iv2
            dof[0] = c1 + s1 * math.exp(-v1 * v1)
            tendon[self._t2] = c2 + s2 * math.exp(-v2 * v2)
        if self._cog is not None:
            A, N = self._cog
            th1 = q.item(0)
            d1, d2 = self._ext
            cog2 = -A * math.sin(N * (th1 + q.item(1))) + d2
            qf = self._qfrc
            qf[0] = cog2 - A * math.sin(N * th1) + d1    # side 2's torque acts on theta1 + twist
            qf[1] = cog2

    def step(self, u: float, substeps: list[float] | None = None,
             torque: Sequence[float] | None = None) -> float:
        """Hold total torque command ``u`` [N m] for Tu; return the command applied.

        Parameters
        ----------
        u : float
            Within the torque limit (the scheduler saturates it, at +-:attr:`u_max`).
        substeps : list of float, optional
            Filled with motor 1's angle after each physics step [rad] (length
            :attr:`substeps`).
        torque : sequence of 2 float, optional
            External torque on side 1 and side 2 [N m], held over the tick.

        Returns
        -------
        float
            The command applied: ``u`` or, with a computation delay, the previous tick's.
        """
        if self._delay:
            u, self._pending = self._pending, u
        if torque is not None:
            d1, d2 = self._ext = tuple(torque)
            if self._cog is None:                      # held over the tick (else per step)
                self._qfrc[0], self._qfrc[1] = d1 + d2, d2
        if self._change_at is not None and self.data.time >= self._change_at:
            self._load_change()
        ctrl = self._ctrl
        ctrl[0] = ctrl[1] = 0.5 * u
        m, d, n = self.model, self.data, self.substeps
        if self._per_substep:
            forces, step = self._substep_forces, mujoco.mj_step
            if substeps is None:
                for _ in range(n):
                    forces()
                    step(m, d)
            else:
                q = self._qpos
                for i in range(n):
                    forces()
                    step(m, d)
                    substeps[i] = q.item(0)
        elif substeps is not None and self._recorded is not None:
            if not self._sensing:
                self._sense(True)
            mujoco.mj_step(m, d, n)                    # one C call; the angles from history
            substeps[:n - 1] = self._recorded.tolist()
            substeps[n - 1] = self._qpos.item(0)
        elif substeps is not None:
            q, step = self._qpos, mujoco.mj_step
            for i in range(n):
                step(m, d)
                substeps[i] = q.item(0)
        else:
            mujoco.mj_step(m, d, n)
        return u

    def measure(self) -> float:
        """Encoder reading of motor 1 [rad] at the current time."""
        return self.encoder.read(self._qpos.item(0))

    def sample(self) -> tuple[float, float, float, float]:
        """Encoder reading [rad], true angles of motor 1 and 2 [rad] and the coupling
        torque [N m], in one call."""
        q = self._qpos
        theta1, twist = q.item(0), q.item(1)
        return (self.encoder.read(theta1), theta1, theta1 + twist,
                self._k_c * twist + self._c_c * self._qvel.item(1))

    def angles(self) -> tuple[float, float, float]:
        """True absolute angles of motor 1 and motor 2 [rad] and the coupling torque
        k (theta2 - theta1) + c (theta2' - theta1') [N m] that the coupling exerts on motor
        1's side (motor 2's side receives its negative)."""
        q = self._qpos
        theta1, twist = q.item(0), q.item(1)
        return theta1, theta1 + twist, self._k_c * twist + self._c_c * self._qvel.item(1)

    def check_warnings(self) -> None:
        """Raise :class:`PlantError` naming the time if MuJoCo has raised any warning."""
        for w in mujoco.mjtWarning.__members__.values():
            if w.name == "mjNWARNING":
                continue
            n = self.data.warning[w].number
            if n:
                raise PlantError(
                    f"t = {self.data.time:.4f} s: MuJoCo warning {w.name} "
                    f"({n} times, last info {self.data.warning[w].lastinfo})")


