"""Plants: the MuJoCo two-motor bench and the ideal model of eq. 2, behind one interface.

Symbols
-------
J : total inertia [kg m^2];  D : total viscous damping [N m s/rad];  U : unbalance torque [N m]
theta : angle of motor 1 [rad], 0 with the disc centres of mass straight down
u : total commanded torque [N m], held over one Tu (each motor receives u / 2 times its
    torque gain)
F_i(v) : friction of side i at velocity v (Stribeck law),
    sign(v) (Fc_i + (Fs_i - Fc_i) exp(-(v / v_s,i)^2)) + D_i v, holding up to Fs_i at rest

Eq. 2 (one rigid body, no friction):  J theta'' + D theta' + U sin(theta) = u

Both plants satisfy :class:`Plant`, the interface :mod:`marc.scheduler` uses; neither knows
about controllers.

What happens between the command and the motion, in order (each off by default):
computation delay (``plant.actuator.delay_samples``: u[k] is applied at tick k + 1), the
torque limit, each motor's torque gain, a first-order current loop
(``plant.actuator.current_loop_hz``), cogging (``plant.actuator.cogging``) and the friction
law of each side (``plant.breakaway``, ``plant.stribeck_velocity``, ``plant.side1/2``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np

from marc.scenario import PlantConfig, SideParams

__all__ = ["Plant", "PlantError", "PlantParams", "Encoder", "BenchPlant", "IdealPlant",
           "make_plant", "model_path"]

_NOISE_BLOCK = 4096


class PlantError(RuntimeError):
    """The plant cannot be built, or the simulation went bad (the message names the time)."""


@dataclass(frozen=True)
class PlantParams:
    """Effective parameters of a plant as eq. 2 sees them.

    Attributes
    ----------
    J : float
        Total inertia about the axis [kg m^2].
    D : float
        Total viscous damping [N m s/rad].
    U : float
        Maximum unbalance torque [N m].
    coulomb : float
        Total Coulomb (sliding) friction torque [N m].
    breakaway : float
        Total static friction torque [N m] (equal to ``coulomb`` without breakaway).
    """

    J: float
    D: float
    U: float
    coulomb: float
    breakaway: float


@runtime_checkable
class Plant(Protocol):
    """What the scheduler needs of a plant (both :class:`BenchPlant` and :class:`IdealPlant`).

    The two sampling methods return plain tuples, not records: they run every tick.

    Attributes
    ----------
    kind : str
        ``bench`` or ``ideal``.
    u_max : float
        Total torque limit [N m]; the scheduler saturates commands at +-this.
    substeps : int
        Physics steps per Tu.
    params : PlantParams
        The effective J, D, U and friction as eq. 2 sees them (after a load change).
    coupling_frequency : float or None
        The coupling's mode [Hz] (None: rigid).
    record_substeps : bool
        Keep motor 1's angle after every physics step in ``substep_theta``.
    substep_theta : list of float
        Those angles for the last tick [rad] (length ``substeps``).
    """

    kind: str
    u_max: float
    substeps: int
    params: PlantParams
    coupling_frequency: float | None
    record_substeps: bool
    substep_theta: list[float]

    def reset(self, theta0: float = 0.0) -> None:
        """Rest at ``theta0`` [rad], time 0, the encoder and the drives cleared."""

    def step(self, u: float) -> float:
        """Hold ``u`` [N m] (within +-u_max) for Tu; return the torque command applied."""

    def sample(self) -> tuple[float, float, float, float]:
        """Encoder reading [rad], theta1, theta2 [rad] and coupling torque [N m]."""

    def angles(self) -> tuple[float, float, float]:
        """theta1, theta2 [rad] and coupling torque [N m], without sampling the encoder."""

    def check_warnings(self) -> None:
        """Raise :class:`PlantError` if the simulation went bad since the last call."""


def model_path(name: str = "bench.xml") -> Path:
    """Path of a model file shipped with the package (``models/`` in the source tree).

    Parameters
    ----------
    name : str
        File name inside ``models/``.

    Returns
    -------
    Path
        Absolute path of the file.
    """
    installed = Path(str(resources.files("marc").joinpath("models", name)))
    if installed.exists():                      # wheel: models/ is packaged as marc/models/
        return installed
    return Path(__file__).resolve().parent.parent / "models" / name    # source tree


class Encoder:
    """Encoder of motor 1: round-to-nearest quantization plus seeded Gaussian noise.

    Parameters
    ----------
    counts_per_rev : int
        Resolution; 0 disables quantization.
    noise : float
        Standard deviation of the added noise [rad]; drawn in blocks from a
        ``numpy.random.default_rng(seed)`` generator, so a seed gives the same sequence.
    seed : int
        Seed of the noise generator.
    dropout : tuple of 2 int, optional
        Fault: reads number ``dropout[0]`` up to ``dropout[1] - 1`` (counted from the reset)
        return the last reading before them.
    """

    def __init__(self, counts_per_rev: int, noise: float, seed: int,
                 dropout: tuple[int, int] | None = None) -> None:
        self.quantum = 2.0 * math.pi / counts_per_rev if counts_per_rev else 0.0
        self.noise = noise
        self.seed = seed
        self.dropout = dropout
        if dropout is not None:
            self.read = self._read_with_dropout
        self.reset()

    @classmethod
    def from_config(cls, cfg, Ty: float, seed: int) -> "Encoder":
        """From a :class:`marc.scenario.Encoder` section; ``Ty`` [s] places the dropout."""
        dropout = None
        if cfg.dropout_start is not None and cfg.dropout_samples > 0:
            first = round(cfg.dropout_start / Ty)
            dropout = (first, first + cfg.dropout_samples)
        return cls(cfg.counts_per_rev, cfg.noise, seed, dropout)

    def reset(self) -> None:
        """Restart the noise sequence from the seed and the sample count from 0."""
        self._rng = np.random.default_rng(self.seed)
        self._block: list[float] = []
        self._i = 0
        self._n = 0
        self._held = 0.0

    def _read_with_dropout(self, theta: float) -> float:
        """Fault: samples ``dropout[0]`` .. ``dropout[1] - 1`` repeat the last good one."""
        n = self._n
        self._n = n + 1
        first, end = self.dropout
        if first <= n < end:
            return self._held
        self._held = Encoder.read(self, theta)
        return self._held

    def read(self, theta: float) -> float:
        """Encoder reading of the true angle ``theta`` [rad]."""
        q = self.quantum
        try:
            y = q * math.floor(theta / q + 0.5) if q else theta
        except (ValueError, OverflowError):   # NaN or inf: passed on for the scheduler's
            y = theta                         # divergence check to name it
        if self.noise:
            if self._i == len(self._block):
                self._block = (self.noise * self._rng.standard_normal(_NOISE_BLOCK)).tolist()
                self._i = 0
            y += self._block[self._i]
            self._i += 1
        return y


def _stribeck(side: SideParams) -> tuple[float, float, float]:
    """(Fc, Fs - Fc, 1 / v_s) of a side's friction law [N m], [N m], [s/rad]."""
    return side.coulomb, side.breakaway - side.coulomb, 1.0 / side.stribeck_velocity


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
    J, D, U, friction and motor torque gain (:meth:`marc.scenario.PlantConfig.sides`). U sets
    the disc masses (m = U_side / (g 4R/(3 pi)), R from the disc mesh), the rotor inertia
    makes up the rest of the side's J. Physics timestep = Tu / substeps.

    Friction: each bearing is a MuJoCo ``frictionloss`` (dry friction as a constraint, made
    hard by ``noslip_iterations``, so a static load below the level does not creep). With
    breakaway above the Coulomb level, the level is set before every physics step from the
    side's velocity, Fc + (Fs - Fc) exp(-(v / v_s)^2): Fs holds at rest and the friction of
    a sliding side follows the Stribeck curve. A current loop is MuJoCo's exact first-order
    actuator filter (``dyntype="filterexact"``); cogging is a generalized force set before
    every physics step.

    Parameters
    ----------
    cfg : PlantConfig
        Plant section of the scenario (``kind`` is ignored).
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

    def __init__(self, cfg: PlantConfig, Tu: float, seed: int = 0,
                 xml_path: str | Path | None = None) -> None:
        _quiet_mujoco()
        self.Tu = Tu
        self.substeps = cfg.substeps
        self._xml_path = xml_path
        self._compile(cfg)
        self.encoder = Encoder.from_config(cfg.encoder, Tu, seed)
        self.record_substeps = False
        self.substep_theta = [0.0] * cfg.substeps
        self.reset()

    def _compile(self, cfg: PlantConfig) -> None:
        """Build the model from the spec with cfg's structure (current loop or not)."""
        self.cfg = self._configured = cfg
        spec = mujoco.MjSpec.from_file(str(self._xml_path or model_path("bench.xml")))
        self._configure(spec, cfg, self.Tu / cfg.substeps)
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise PlantError(f"plant: MuJoCo cannot compile the bench ({exc})") from None
        self.data = mujoco.MjData(self.model)
        self._current_loop = cfg.actuator.current_loop_hz is not None
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._ctrl = self.data.ctrl
        self._qfrc = self.data.qfrc_applied
        self._frictionloss = (self.model.dof_frictionloss, self.model.tendon_frictionloss)
        self._t2 = self.model.tendon("theta2").id
        self._coupling_dof = self.model.joint("coupling").dofadr[0]
        self._apply(cfg)

    def _apply(self, cfg: PlantConfig) -> None:
        """Python-side settings of cfg: limits, friction law, cogging, delay, readouts."""
        self.cfg = cfg
        self.u_max = 2.0 * cfg.torque_limit
        sides = cfg.sides()
        self._friction_law = any(side.has_breakaway for side in sides)
        self._laws = tuple(_stribeck(side) for side in sides)
        cog = cfg.actuator.cogging
        self._cog = (cog.amplitude, float(cog.periods_per_rev)) if cog.amplitude > 0 else None
        self._per_substep = self._friction_law or self._cog is not None
        self._delay = cfg.actuator.delay_samples == 1
        self._change_at = cfg.load_change.time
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

    def _configure(self, spec: mujoco.MjSpec, cfg: PlantConfig, dt: float) -> None:
        self._geometry = self._disc_geometry(spec) + (-spec.option.gravity[2],)
        spec.option.timestep = dt
        # Keep MuJoCo from silently resetting the state on a bad acceleration: the scheduler
        # sees the non-finite state and stops the run with the time.
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
        p = self._parameters(cfg)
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
        hz = cfg.actuator.current_loop_hz
        for act, gain in zip(spec.actuators, p["gains"]):
            act.ctrlrange = [-cfg.torque_limit, cfg.torque_limit]
            act.gear[0] = gain
            if hz is not None:             # first-order current loop, integrated exactly
                act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
                act.dynprm[0] = 1.0 / (2.0 * math.pi * hz)

    def _parameters(self, cfg: PlantConfig) -> dict:
        """MJCF values realizing the scenario's sides, coupling and motors."""
        R, h, g = self._geometry
        r_com = 4.0 * R / (3.0 * math.pi)         # COM of a semicircular disc
        out: dict = {}
        for n, side in zip((1, 2), cfg.sides()):
            m = side.U / (g * r_com)
            I_axis = 0.5 * m * R**2                  # semicircular disc about its axis
            I_rotor = side.J - I_axis
            if I_rotor <= 0.0:
                own = getattr(cfg, f"side{n}").J is not None
                where, value = (f"plant.side{n}.J", side.J) if own else ("plant.J", cfg.J)
                raise PlantError(
                    f"{where}: {value:g} kg m^2 is too small: side {n} ({side.J:g} kg m^2) "
                    f"needs more than {I_axis:.4g} kg m^2 of disc inertia to carry its "
                    f"U = {side.U:g} N m (disc radius {R:g} m)")
            in_plane = 0.25 * m * R**2 + m * h**2 / 12.0
            out[f"disc{n}"] = (m, [0.0, 0.0, -r_com],
                               [I_axis - m * r_com**2, in_plane - m * r_com**2, in_plane])
            out[f"rotor{n}"] = [I_rotor, I_rotor, I_rotor]
            out[f"bearing{n}"] = (side.D, side.breakaway)      # at rest: the static level
        out["coupling"] = (cfg.coupling.stiffness, cfg.coupling.damping)
        out["gains"] = tuple(side.torque_gain for side in cfg.sides())
        return out

    def reconfigure(self, cfg: PlantConfig, seed: int) -> None:
        """Apply another scenario's plant to the compiled model, without recompiling.

        Same effect as building a new plant from ``cfg`` (tested to the bit): the inertials,
        damping, friction, coupling, motor gains and torque limits are written into the
        ``MjModel`` and ``mj_setConst`` recomputes what depends on them. A sweep worker keeps
        one plant. A change of structure (a current loop switched on or off) recompiles.

        Parameters
        ----------
        cfg : PlantConfig
            New plant section; ``substeps`` must equal this plant's.
        seed : int
            Seed of the encoder noise.

        Raises
        ------
        ValueError
            If ``substeps`` differs (the timestep is fixed at compile time here).
        PlantError
            If the parameters cannot be realized.
        """
        if cfg.substeps != self.substeps:
            raise ValueError("reconfigure keeps the timestep: substeps must not change")
        if (cfg.actuator.current_loop_hz is not None) != self._current_loop:
            self._compile(cfg)
        else:
            self._write_parameters(cfg)
            self._configured = cfg
        self.encoder = Encoder.from_config(cfg.encoder, self.Tu, seed)
        self.reset()

    def _write_parameters(self, cfg: PlantConfig) -> None:
        """Write cfg's inertials, damping, friction, coupling, gains and limits into the
        compiled model and recompute its constants; the state (qpos, qvel, act, time) is
        kept."""
        p = self._parameters(cfg)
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
        m.actuator_ctrlrange[:] = [-cfg.torque_limit, cfg.torque_limit]
        m.actuator_gear[:, 0] = p["gains"]
        if self._current_loop:
            m.actuator_dynprm[:, 0] = 1.0 / (2.0 * math.pi * cfg.actuator.current_loop_hz)
        state = (d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.time)
        mujoco.mj_setConst(m, d)
        d.qpos[:], d.qvel[:], d.act[:], d.time = state
        self._apply(cfg)

    def _load_change(self) -> None:
        """Fault: J and U of both sides jump by the configured factors, at the current state."""
        cfg, change = self.cfg, self.cfg.load_change
        s1, s2 = cfg.sides()
        sides = {f"side{n}": dataclasses.replace(
            getattr(cfg, f"side{n}"), J=s.J * change.J_factor, U=s.U * change.U_factor)
            for n, s in ((1, s1), (2, s2))}
        self._write_parameters(dataclasses.replace(
            cfg, J=cfg.J * change.J_factor, U=cfg.U * change.U_factor, **sides))
        self._change_at = None

    def _effective_params(self) -> PlantParams:
        """J, D, U and friction of the compiled model for rigid motion (no twist)."""
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        d.qpos[:] = [math.pi / 2, 0.0]
        mujoco.mj_forward(m, d)
        sides = self.cfg.sides()
        return PlantParams(J=float(M[0, 0]),
                           D=float(m.dof_damping[0] + m.tendon_damping[self._t2]),
                           U=float(d.qfrc_bias[0]),
                           coulomb=sides[0].coulomb + sides[1].coulomb,
                           breakaway=sides[0].breakaway + sides[1].breakaway)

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

    def reset(self, theta0: float = 0.0) -> None:
        """Rest at angle ``theta0`` [rad] with no twist; restart the encoder noise; undo a
        load change of the previous run."""
        if self.cfg is not self._configured:
            self._write_parameters(self._configured)
        self._change_at = self.cfg.load_change.time
        mujoco.mj_resetData(self.model, self.data)
        self._qpos[0] = theta0
        self._pending = 0.0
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
            cog2 = -A * math.sin(N * (th1 + q.item(1)))
            qf = self._qfrc
            qf[0] = cog2 - A * math.sin(N * th1)      # motor 2's stator acts on theta1 + twist
            qf[1] = cog2

    def step(self, u: float) -> float:
        """Hold total torque command ``u`` [N m] for Tu; return the command applied.

        ``u`` is within the torque limit (the scheduler saturates it, at +-:attr:`u_max`);
        the command applied is ``u`` or, with a computation delay, the previous tick's. With ``record_substeps`` set, the angle of motor 1 after each
        physics step is kept in ``substep_theta`` (length ``substeps``).
        """
        if self._delay:
            u, self._pending = self._pending, u
        if self._change_at is not None and self.data.time >= self._change_at - 1e-12:
            self._load_change()
        ctrl = self._ctrl
        ctrl[0] = ctrl[1] = 0.5 * u
        m, d = self.model, self.data
        if self._per_substep:
            q, out, record = self._qpos, self.substep_theta, self.record_substeps
            forces, step = self._substep_forces, mujoco.mj_step
            for i in range(self.substeps):
                forces()
                step(m, d)
                if record:
                    out[i] = q.item(0)
        elif self.record_substeps:
            q, out = self._qpos, self.substep_theta
            for i in range(self.substeps):
                mujoco.mj_step(m, d)
                out[i] = q.item(0)
        else:
            mujoco.mj_step(m, d, self.substeps)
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


class IdealPlant:
    """The ideal model of eq. 2, one rigid body, integrated with the torque held over Tu.

    Classical RK4 with ``substeps`` steps per Tu (Tu / 4 by default); the global error
    against a converged reference is below 1e-9 rad (tested). ``substep_theta`` holds the
    angle after each RK4 step.

    The plant section's friction and actuator apply to the rigid body too: J, D, U and the
    friction of both sides add up, the two motors' torque gains average, cogging is both
    motors' (in phase), the delay and the current loop are the same. Friction is integrated
    as stick-slip, with no smoothing of the sign: at rest the body stays at rest while the
    other torques are within the total breakaway level (no creep); otherwise each RK4 step
    keeps the friction's direction of its start (the velocity's, or the net torque's when
    breaking away), and a step whose velocity crosses zero ends at rest, to be tested
    against the breakaway level at the next step. The stop instant is so resolved to one
    physics step (Tu / substeps). Without friction, cogging, gains or current loop this is
    exactly the plain RK4 of eq. 2.

    Parameters
    ----------
    cfg : PlantConfig
        Plant section of the scenario; the coupling is not part of the rigid body and is
        ignored.
    Tu : float
        Control period [s].
    seed : int
        Seed of the encoder noise.
    """

    kind = "ideal"
    coupling_frequency = None
    """The rigid body has no coupling mode."""

    def __init__(self, cfg: PlantConfig, Tu: float, seed: int = 0) -> None:
        self.cfg = cfg
        self.Tu = Tu
        self.substeps = cfg.substeps
        s1, s2 = cfg.sides()
        self.params = self._initial_params = PlantParams(
            J=s1.J + s2.J, D=s1.D + s2.D, U=s1.U + s2.U, coulomb=s1.coulomb + s2.coulomb,
            breakaway=s1.breakaway + s2.breakaway)
        self._laws = (_stribeck(s1), _stribeck(s2))
        self._gain = 0.5 * (s1.torque_gain + s2.torque_gain)
        cog = cfg.actuator.cogging
        self._cog = (2.0 * cog.amplitude, float(cog.periods_per_rev))
        hz = cfg.actuator.current_loop_hz
        self._tau_c = None if hz is None else 1.0 / (2.0 * math.pi * hz)
        self._delay = cfg.actuator.delay_samples == 1
        self._rigid = (self.params.breakaway == 0.0 and self._gain == 1.0
                       and cog.amplitude == 0.0 and hz is None)
        self.encoder = Encoder.from_config(cfg.encoder, Tu, seed)
        self.u_max = 2.0 * cfg.torque_limit
        self._h = Tu / cfg.substeps
        self.record_substeps = False
        self.substep_theta = [0.0] * cfg.substeps
        self.reset()

    def reset(self, theta0: float = 0.0) -> None:
        """Rest at angle ``theta0`` [rad]; restart the encoder noise; undo a load change."""
        self.params = self._initial_params
        self._change_at = self.cfg.load_change.time
        self.theta = theta0
        self.omega = 0.0
        self.torque = 0.0
        self.time = 0.0
        self._k = 0
        self._pending = 0.0
        self.encoder.reset()

    def step(self, u: float) -> float:
        """Hold total torque command ``u`` [N m], within +-:attr:`u_max` (the scheduler
        saturates it), for Tu; return the command applied (after the delay)."""
        if self._delay:
            u, self._pending = self._pending, u
        if self._change_at is not None and self.time >= self._change_at - 1e-12:
            change, p = self.cfg.load_change, self.params
            self.params = dataclasses.replace(p, J=p.J * change.J_factor, U=p.U * change.U_factor)
            self._change_at = None
        try:
            if self._rigid:
                self._step_rigid(u)
            else:
                self._step_general(u)
        except (ValueError, OverflowError):       # sin(inf): the state has blown up
            self.theta = self.omega = math.nan
        self._k += 1
        self.time = self._k * self.Tu
        return u

    def _step_rigid(self, u: float) -> None:
        """Eq. 2 alone: classical RK4 over the substeps."""
        inv_J = 1.0 / self.params.J
        a, b = u * inv_J, self.params.D * inv_J       # theta'' = a - b theta' - c sin(theta)
        c = self.params.U * inv_J
        h, sin = self._h, math.sin
        th, om = self.theta, self.omega
        out = self.substep_theta
        for i in range(self.substeps):
            k1v = a - b * om - c * sin(th)
            th2, om2 = th + 0.5 * h * om, om + 0.5 * h * k1v
            k2v = a - b * om2 - c * sin(th2)
            th3, om3 = th + 0.5 * h * om2, om + 0.5 * h * k2v
            k3v = a - b * om3 - c * sin(th3)
            th4, om4 = th + h * om3, om + h * k3v
            k4v = a - b * om4 - c * sin(th4)
            th += h / 6.0 * (om + 2.0 * om2 + 2.0 * om3 + om4)
            om += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            out[i] = th
        self.theta, self.omega = th, om

    def _step_general(self, u: float) -> None:
        """Eq. 2 with friction (stick-slip), motor gains, current loop and cogging."""
        p = self.params
        J, D, U = p.J, p.D, p.U
        (c1, s1, iv1), (c2, s2, iv2) = self._laws
        A, N = self._cog
        sticks = p.breakaway > 0.0
        h, sin, exp = self._h, math.sin, math.exp
        target = self._gain * u
        fade = (exp(-0.5 * h / self._tau_c), exp(-h / self._tau_c)) if self._tau_c else (0.0, 0.0)
        th, om, tau = self.theta, self.omega, self.torque
        out = self.substep_theta
        for i in range(self.substeps):
            # motor torque at the start, middle and end of the step (exact first-order lag)
            if self._tau_c is None:
                t0 = tm = t1 = target
            else:
                t0 = tau
                tm = target + (tau - target) * fade[0]
                t1 = target + (tau - target) * fade[1]
            if om == 0.0 and sticks:
                drive = t0 - U * sin(th) - A * sin(N * th)
                if -p.breakaway <= drive <= p.breakaway:
                    out[i] = th                       # static friction holds the body
                    tau = t1
                    continue
                s = 1.0 if drive > 0.0 else -1.0      # breaks away in the net torque's sense
            else:
                s = 1.0 if om >= 0.0 else -1.0

            def acc(th_: float, om_: float, torque: float) -> float:
                v1, v2 = om_ * iv1, om_ * iv2
                friction = c1 + s1 * exp(-v1 * v1) + c2 + s2 * exp(-v2 * v2)
                return (torque - D * om_ - U * sin(th_) - A * sin(N * th_) - s * friction) / J

            k1v = acc(th, om, t0)
            th2, om2 = th + 0.5 * h * om, om + 0.5 * h * k1v
            k2v = acc(th2, om2, tm)
            th3, om3 = th + 0.5 * h * om2, om + 0.5 * h * k2v
            k3v = acc(th3, om3, tm)
            th4, om4 = th + h * om3, om + h * k3v
            k4v = acc(th4, om4, t1)
            th += h / 6.0 * (om + 2.0 * om2 + 2.0 * om3 + om4)
            om += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            if sticks and om * s < 0.0:
                om = 0.0                              # the velocity crossed zero: at rest
            out[i] = th
            tau = t1
        self.theta, self.omega, self.torque = th, om, tau

    def measure(self) -> float:
        """Encoder reading [rad] at the current time."""
        return self.encoder.read(self.theta)

    def sample(self) -> tuple[float, float, float, float]:
        """Encoder reading, the true angle twice [rad] and a coupling torque of 0 [N m]."""
        theta = self.theta
        return self.encoder.read(theta), theta, theta, 0.0

    def angles(self) -> tuple[float, float, float]:
        """True angle [rad], twice (the ideal plant is one rigid body), and 0 coupling
        torque [N m]."""
        return self.theta, self.theta, 0.0

    def check_warnings(self) -> None:
        """The ideal plant raises no warnings; present for the common interface."""


def make_plant(cfg: PlantConfig, Tu: float, seed: int = 0) -> Plant:
    """Build the plant named by ``cfg.kind``.

    Parameters
    ----------
    cfg : PlantConfig
        Plant section of the scenario.
    Tu : float
        Control period [s].
    seed : int
        Seed of the encoder noise.

    Returns
    -------
    BenchPlant or IdealPlant
    """
    if cfg.kind == "bench":
        return BenchPlant(cfg, Tu, seed)
    return IdealPlant(cfg, Tu, seed)
