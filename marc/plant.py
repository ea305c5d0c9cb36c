"""Plants: the MuJoCo two-motor bench and the ideal model of eq. 2, behind one interface.

Symbols
-------
J : total inertia [kg m^2];  D : total viscous damping [N m s/rad];  U : unbalance torque [N m]
theta : angle of motor 1 [rad], 0 with the disc centres of mass straight down
u : total commanded torque [N m], held over one Tu (each bench motor receives u / 2)

Eq. 2:  J theta'' + D theta' + U sin(theta) = u

Both plants have the same small interface, used by :mod:`marc.scheduler`:

``reset(theta0)``, ``step(u) -> applied torque``, ``measure() -> encoder angle``,
``angles() -> (theta1, theta2)``, ``sample() -> (encoder, theta1, theta2)``, ``params`` (the effective J, D, U and Coulomb torque),
and ``record_substeps`` / ``substep_theta`` (motor 1's angle after each physics step).
Neither knows about controllers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from marc.scenario import PlantConfig

__all__ = ["PlantError", "PlantParams", "Encoder", "BenchPlant", "IdealPlant", "make_plant",
           "model_path"]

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
        Total Coulomb friction torque [N m] (0 for the ideal plant).
    """

    J: float
    D: float
    U: float
    coulomb: float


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
        y = q * math.floor(theta / q + 0.5) if q else theta
        if self.noise:
            if self._i == len(self._block):
                self._block = (self.noise * self._rng.standard_normal(_NOISE_BLOCK)).tolist()
                self._i = 0
            y += self._block[self._i]
            self._i += 1
        return y


class BenchPlant:
    """The MuJoCo two-motor bench of ``models/bench.xml``, stepped at Tu.

    The model is edited per scenario through :class:`mujoco.MjSpec`: each side carries the
    share ``motor1_share`` (motor 1) or ``1 - motor1_share`` (motor 2) of J, D, U and the
    Coulomb torque. U sets the disc masses (m = U_side / (g 4R/(3 pi)), R from the disc mesh),
    the rotor inertia makes up the rest of J. Physics timestep = Tu / substeps.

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
        self.cfg = self._configured = cfg
        self.Tu = Tu
        self.substeps = cfg.substeps
        spec = mujoco.MjSpec.from_file(str(xml_path or model_path("bench.xml")))
        self._configure(spec, cfg, Tu / cfg.substeps)
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise PlantError(f"plant: MuJoCo cannot compile the bench ({exc})") from None
        self.data = mujoco.MjData(self.model)
        self.encoder = Encoder.from_config(cfg.encoder, Tu, seed)
        self.u_max = 2.0 * cfg.torque_limit
        self._qpos = self.data.qpos
        self._ctrl = self.data.ctrl
        self.record_substeps = False
        self.substep_theta = [0.0] * cfg.substeps
        self.params = self._effective_params()
        self._change_at = cfg.load_change.time
        self.reset()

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
        for act in spec.actuators:
            act.ctrlrange = [-cfg.torque_limit, cfg.torque_limit]

    def _parameters(self, cfg: PlantConfig) -> dict:
        """MJCF values realizing the scenario's J, D, U, friction and coupling."""
        R, h, g = self._geometry
        r_com = 4.0 * R / (3.0 * math.pi)         # COM of a semicircular disc
        shares = (cfg.motor1_share, 1.0 - cfg.motor1_share)
        out: dict = {}
        for side, share in zip((1, 2), shares):
            m = share * cfg.U / (g * r_com)
            I_axis = 0.5 * m * R**2                  # semicircular disc about its axis
            I_rotor = share * cfg.J - I_axis
            if I_rotor <= 0.0:
                raise PlantError(
                    f"plant.J: {cfg.J:g} kg m^2 is too small: side {side} needs more than "
                    f"{I_axis:.4g} kg m^2 of disc inertia to carry U share {share * cfg.U:g} N m "
                    f"(disc radius {R:g} m)")
            in_plane = 0.25 * m * R**2 + m * h**2 / 12.0
            out[f"disc{side}"] = (m, [0.0, 0.0, -r_com],
                                  [I_axis - m * r_com**2, in_plane - m * r_com**2, in_plane])
            out[f"rotor{side}"] = [I_rotor, I_rotor, I_rotor]
            out[f"bearing{side}"] = (share * cfg.D, share * cfg.coulomb)
        out["coupling"] = (cfg.coupling.stiffness, cfg.coupling.damping)
        return out

    def reconfigure(self, cfg: PlantConfig, seed: int) -> None:
        """Apply another scenario's plant to the compiled model, without recompiling.

        Same effect as building a new plant from ``cfg`` (tested to the bit): the inertials,
        damping, friction, coupling and torque limits are written into the ``MjModel`` and
        ``mj_setConst`` recomputes what depends on them. A sweep worker keeps one plant.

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
        self._write_parameters(cfg)
        self._configured = cfg
        self.encoder = Encoder.from_config(cfg.encoder, self.Tu, seed)
        self.u_max = 2.0 * cfg.torque_limit
        self.reset()

    def _write_parameters(self, cfg: PlantConfig) -> None:
        """Write cfg's inertials, damping, friction, coupling and limits into the compiled
        model and recompute its constants; the state (qpos, qvel, time) is kept."""
        p = self._parameters(cfg)
        m, d = self.model, self.data
        for side in (1, 2):
            disc, rotor = m.body(f"disc{side}"), m.body(f"rotor{side}")
            disc.mass[0], disc.ipos[:], disc.inertia[:] = p[f"disc{side}"]
            rotor.inertia[:] = p[f"rotor{side}"]
        t2 = m.tendon("theta2").id
        m.dof_damping[0], m.dof_frictionloss[0] = p["bearing1"]
        m.tendon_damping[t2], m.tendon_frictionloss[t2] = p["bearing2"]
        m.jnt_stiffness[m.joint("coupling").id] = p["coupling"][0]
        m.dof_damping[m.joint("coupling").dofadr[0]] = p["coupling"][1]
        m.actuator_ctrlrange[:] = [-cfg.torque_limit, cfg.torque_limit]
        state = (d.qpos.copy(), d.qvel.copy(), d.time)
        mujoco.mj_setConst(m, d)
        d.qpos[:], d.qvel[:], d.time = state
        self.cfg = cfg
        self.params = self._effective_params()

    def _load_change(self) -> None:
        """Fault: J and U jump by the configured factors, at the current state."""
        change = self.cfg.load_change
        self._change_at = None
        self._write_parameters(dataclasses.replace(
            self.cfg, J=self.cfg.J * change.J_factor, U=self.cfg.U * change.U_factor))

    def _effective_params(self) -> PlantParams:
        """J, D, U and Coulomb torque of the compiled model for rigid motion (no twist)."""
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        d.qpos[:] = [math.pi / 2, 0.0]
        mujoco.mj_forward(m, d)
        t2 = m.tendon("theta2").id
        return PlantParams(J=float(M[0, 0]),
                           D=float(m.dof_damping[0] + m.tendon_damping[t2]),
                           U=float(d.qfrc_bias[0]),
                           coulomb=float(m.dof_frictionloss[0] + m.tendon_frictionloss[t2]))

    def reset(self, theta0: float = 0.0) -> None:
        """Rest at angle ``theta0`` [rad] with no twist; restart the encoder noise; undo a
        load change of the previous run."""
        if self.cfg is not self._configured:
            self._write_parameters(self._configured)
        self._change_at = self.cfg.load_change.time
        mujoco.mj_resetData(self.model, self.data)
        self._qpos[0] = theta0
        mujoco.mj_forward(self.model, self.data)
        self.encoder.reset()

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.data.time

    def step(self, u: float) -> float:
        """Hold total torque ``u`` [N m] for Tu; return the torque applied after limits.

        With ``record_substeps`` set, the angle of motor 1 after each physics step is kept
        in ``substep_theta`` (length ``substeps``).
        """
        u = -self.u_max if u < -self.u_max else (self.u_max if u > self.u_max else u)
        if self._change_at is not None and self.data.time >= self._change_at - 1e-12:
            self._load_change()
        ctrl = self._ctrl
        ctrl[0] = ctrl[1] = 0.5 * u
        if self.record_substeps:
            m, d, q, out = self.model, self.data, self._qpos, self.substep_theta
            for i in range(self.substeps):
                mujoco.mj_step(m, d)
                out[i] = q.item(0)
        else:
            mujoco.mj_step(self.model, self.data, self.substeps)
        return u

    def measure(self) -> float:
        """Encoder reading of motor 1 [rad] at the current time."""
        return self.encoder.read(self._qpos.item(0))

    def sample(self) -> tuple[float, float, float]:
        """Encoder reading and true angles of motor 1 and 2 [rad], in one call."""
        q = self._qpos
        theta1 = q.item(0)
        return self.encoder.read(theta1), theta1, theta1 + q.item(1)

    def angles(self) -> tuple[float, float]:
        """True absolute angles of motor 1 and motor 2 [rad]."""
        q = self._qpos
        theta1 = q.item(0)
        return theta1, theta1 + q.item(1)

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
    """The ideal model of eq. 2, integrated with the torque held over each Tu.

    Classical RK4 with ``substeps`` steps per Tu (Tu / 4 by default); the global error
    against a converged reference is below 1e-9 rad (tested). ``substep_theta`` holds the
    angle after each RK4 step.

    Parameters
    ----------
    cfg : PlantConfig
        Plant section of the scenario; J, D, U, encoder, substeps and torque_limit are used.
        Coulomb friction and the coupling are not part of eq. 2 and are ignored.
    Tu : float
        Control period [s].
    seed : int
        Seed of the encoder noise.
    """

    kind = "ideal"

    def __init__(self, cfg: PlantConfig, Tu: float, seed: int = 0) -> None:
        self.cfg = cfg
        self.Tu = Tu
        self.substeps = cfg.substeps
        self.params = self._initial_params = PlantParams(J=cfg.J, D=cfg.D, U=cfg.U, coulomb=0.0)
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
        self.time = 0.0
        self._k = 0
        self.encoder.reset()

    def step(self, u: float) -> float:
        """Hold total torque ``u`` [N m] for Tu; return the torque applied after limits."""
        u = -self.u_max if u < -self.u_max else (self.u_max if u > self.u_max else u)
        if self._change_at is not None and self.time >= self._change_at - 1e-12:
            change, p = self.cfg.load_change, self.params
            self.params = dataclasses.replace(p, J=p.J * change.J_factor, U=p.U * change.U_factor)
            self._change_at = None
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
        self._k += 1
        self.time = self._k * self.Tu
        return u

    def measure(self) -> float:
        """Encoder reading [rad] at the current time."""
        return self.encoder.read(self.theta)

    def sample(self) -> tuple[float, float, float]:
        """Encoder reading and the true angle, twice [rad], in one call."""
        theta = self.theta
        return self.encoder.read(theta), theta, theta

    def angles(self) -> tuple[float, float]:
        """True angle [rad], twice (the ideal plant is one rigid body)."""
        return self.theta, self.theta

    def check_warnings(self) -> None:
        """The ideal plant raises no warnings; present for the common interface."""


def make_plant(cfg: PlantConfig, Tu: float, seed: int = 0) -> BenchPlant | IdealPlant:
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
