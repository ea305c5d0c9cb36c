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

Both plants satisfy :class:`Plant`, the interface :mod:`marc.sim.scheduler` uses; neither knows
about controllers. Both take one :class:`~marc.sim.description.PlantDescription`, resolved
once from the scenario by :func:`~marc.sim.description.describe_plant`: :class:`BenchPlant`
(:mod:`marc.sim.bench`) and :class:`IdealPlant` (:mod:`marc.sim.ideal`).

What happens between the command and the motion, in order (each off by default):
computation delay (``plant.actuator.delay_samples``: u[k] is applied at tick k + 1), the
torque limit, each motor's torque gain, a first-order current loop
(``plant.actuator.current_loop_hz``), cogging (``plant.actuator.cogging``) and the friction
law of each side (``plant.breakaway``, ``plant.stribeck_velocity``, ``plant.side1/2``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from marc.sim.bench import BenchPlant
from marc.sim.description import PlantDescription, PlantError, PlantParams
from marc.sim.ideal import IdealPlant
from marc.sim.model_files import model_path

__all__ = ["Plant", "PlantError", "PlantParams", "BenchPlant", "IdealPlant", "make_plant",
           "model_path"]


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
    desc : PlantDescription
        What the plant was built from (its disturbances among it).
    params : PlantParams
        The effective J, D, U and friction as eq. 2 sees them (after a load change).
    coupling_frequency : float or None
        The coupling's mode [Hz] (None: rigid).
    """

    kind: str
    u_max: float
    substeps: int
    desc: PlantDescription
    params: PlantParams
    coupling_frequency: float | None

    def reset(self, theta0: float = 0.0, omega0: float = 0.0) -> None:
        """At ``theta0`` [rad] and ``omega0`` [rad/s], time 0, the encoder and the drives
        cleared."""

    def step(self, u: float, substeps: list[float] | None = None,
             torque: Sequence[float] | None = None) -> float:
        """Hold ``u`` [N m] (within +-u_max) and the external ``torque`` on each side for
        Tu, motor 1's angle after each physics step into ``substeps`` if given; return the
        torque command applied."""

    def sample(self) -> tuple[float, float, float, float]:
        """Encoder reading [rad], theta1, theta2 [rad] and coupling torque [N m]."""

    def angles(self) -> tuple[float, float, float]:
        """theta1, theta2 [rad] and coupling torque [N m], without sampling the encoder."""

    def check_warnings(self) -> None:
        """Raise :class:`PlantError` if the simulation went bad since the last call."""




def make_plant(kind: str, desc: PlantDescription, Tu: float, seed: int = 0) -> Plant:
    """Build the plant of a kind.

    Parameters
    ----------
    kind : {"bench", "ideal"}
        The MuJoCo bench or the ideal model of eq. 2.
    desc : PlantDescription
        The resolved plant.
    Tu : float
        Control period [s].
    seed : int
        Seed of the encoder noise.

    Returns
    -------
    BenchPlant or IdealPlant
    """
    if kind == "bench":
        return BenchPlant(desc, Tu, seed)
    return IdealPlant(desc, Tu, seed)
