"""The public controller interface: what the scheduler gives a controller and asks of it.

Every controller marc runs, the built-in ``kind: pid`` and ``kind: marc`` as well as a user's
``kind: python`` and the program of a ``kind: external`` (:mod:`marc.control.external`), is
a class with this shape (a :class:`Controller`; no base class needed):

.. code-block:: python

    class MyController:
        def __init__(self, **params): ...          # the scenario's `params`
        def reset(self, context: Context) -> None: ...   # before each run
        def update(self, obs: Observation) -> float: ... # every Tu: torque command [N m]

and, optionally, these hooks (the scheduler looks for them once, before the run):

``frame(obs) -> None``
    every Tr, at the frame instant, before that tick's ``update`` (the feedforward frame of
    the paper's PTC, eqs. 9-12);
``estimate(obs) -> EstimatorRecord | None``
    every T_rls, after the tick's sample and before ``frame``; a returned record is logged
    on the controller's ``estimator`` channel, counted in ``rls_update_share``, and its
    last J, D, U, Fc become ``estimates`` in summary.json;
``signals : tuple of str``
    names of float attributes read after every ``update`` and logged on the controller's
    ``signals`` channel (for example ``("disturbance",)``): ASCII letters, digits and
    ``_`` (a protobuf field name), any but :data:`LOG_TIME`;
``u_ff, u_fb : float``
    attributes read after every ``update``: the feedforward and feedback parts of the
    command [N m], logged on the ``ticks`` channel (NaN in the log when absent);
``kappa_min : float``
    read after the run: the excitation threshold an ``estimate`` hook applies, for
    summary.json and the ``pe`` figure;
``close() -> None``
    once after the run, whether it finished or stopped: release what ``reset`` acquired
    (the program of a ``kind: external`` controller). After a finished run an exception
    from it stops the run like a hook's; after a stopped one it is ignored.

Order of work within tick k (t = k Tu), fixed: sample (every Ty), ``estimate`` (every
T_rls), ``frame`` (every Tr), ``update``, then the scheduler applies the torque limit
``context.torque_limit`` (the only place a command is saturated) and the plant holds the
command for Tu. A command that is not a finite number stops the controller's run like a
divergence does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, NamedTuple, Protocol, runtime_checkable

from marc.registry.rates import ticks
from marc.typed import spec

__all__ = ["Model", "Context", "Reference", "Observation", "EstimatorRecord", "Controller",
           "Trajectory", "ControllerError", "LOG_TIME"]

LOG_TIME = "t_ns"
"""The field of every log message that holds simulated time [ns]: not a ``signals`` name."""


class ControllerError(RuntimeError):
    """A controller's hook raised or returned something that is not a torque; the message
    names the time, the tick, the hook and the cause."""


@runtime_checkable
class Trajectory(Protocol):
    """A reference the loop samples: the desired angle and its two derivatives.

    Attributes
    ----------
    period : float or None
        Period of the motion [s] (None: not periodic).
    """

    period: float | None

    def sample(self, t: Any) -> tuple[Any, Any, Any]:
        """theta_d [rad], omega_d [rad/s], alpha_d [rad/s^2] at the times ``t`` [s], shape
        (n,) each."""

    def describe(self) -> dict:
        """The profile and its parameters in SI units (``{"profile": "quintic", ...}``)."""


@dataclass(frozen=True)
class Model:
    """A model of eq. 2: J theta'' + D theta' + U sin(theta) = u.

    Attributes
    ----------
    J : float
        Inertia [kg m^2].
    D : float
        Viscous damping [N m s/rad].
    U : float
        Unbalance torque amplitude [N m].
    """

    J: float
    D: float
    U: float


@dataclass(frozen=True)
class Context:
    """What a controller knows of the bench before a run (``reset(context)``).

    Attributes
    ----------
    Tu : float
        Control period: ``update`` is called every Tu [s].
    Ty : float
        Encoder sampling period [s] (Tu in the paper; y is held between samples).
    Tr : float
        Reference (feedforward frame) period: ``frame`` is called every Tr [s].
    T_rls : float
        Estimator period: ``estimate`` is called every T_rls [s].
    nominal : Model
        The design model of the scenario's ``nominal`` section.
    torque_limit : float
        Total torque the two motors can apply [N m]; commands are saturated at +-this.
    seed : int
        The scenario's seed (for a controller's own random numbers).
    trajectory : Trajectory or None
        The reference of the run, set by the scheduler: a controller in marc's process
        reads it through ``obs.reference(n)``; an external program gets its parameters in
        the hello, to evaluate the reference ahead of the tick itself.
    folder : str or None
        The run's folder, where a controller may write files of its own (an external
        program's stderr goes there); None for a run without a folder.
    """

    Tu: float
    Ty: float
    Tr: float
    T_rls: float
    nominal: Model
    torque_limit: float
    seed: int
    trajectory: Trajectory | None = None
    folder: str | None = None

    def ticks(self, period: float, name: str = "period") -> int:
        """A period in ticks of Tu.

        Parameters
        ----------
        period : float
            A multiple of Tu [s] (Ty, Tr, T_rls, or a controller's own).
        name : str
            What it is, for the message.

        Returns
        -------
        int

        Raises
        ------
        ValueError
            Unless ``period`` is an integer multiple of Tu.
        """
        return ticks(period, self.Tu, name, "Tu")


class Reference(NamedTuple):
    """The desired motion at one instant.

    Attributes
    ----------
    theta_d : float
        Angle [rad].
    omega_d : float
        Velocity [rad/s].
    alpha_d : float
        Acceleration [rad/s^2].
    """

    theta_d: float
    omega_d: float
    alpha_d: float


_new = tuple.__new__               # a NamedTuple without its Python-level __new__ (per tick)


class Observation:
    """What a controller sees at tick k; the scheduler reuses one object for every tick.

    Attributes
    ----------
    k : int
        Tick index (t = k Tu).
    y : float
        Latest encoder sample of motor 1 [rad] (held between samples when Ty > Tu).
    fresh : bool
        Whether ``y`` was sampled at this tick (every Ty).
    theta_d : float
        Desired angle at this tick [rad].
    u : float
        The previous tick's command after the torque limit [N m] (0 at k = 0); with a
        computation delay the motor applies it one tick later.
    """

    __slots__ = ("k", "y", "fresh", "theta_d", "u", "_Tu", "_i", "_th", "_om", "_al", "_far")

    def __init__(self, Tu: float, far: Callable[[float], Reference]) -> None:
        self._Tu = Tu
        self._far = far
        self.k, self.y, self.fresh, self.theta_d, self.u = 0, 0.0, False, 0.0, 0.0
        self._i = 0
        self._th: list[float] = []
        self._om: list[float] = []
        self._al: list[float] = []

    @property
    def t(self) -> float:
        """Time of this tick [s]."""
        return self.k * self._Tu

    @property
    def omega_d(self) -> float:
        """Desired velocity at this tick [rad/s]."""
        return self._om[self._i]

    @property
    def alpha_d(self) -> float:
        """Desired acceleration at this tick [rad/s^2]."""
        return self._al[self._i]

    def reference(self, n: int = 0) -> Reference:
        """The desired motion ``n`` whole ticks from now (negative: in the past).

        The reference is periodic, so before t = 0 it is the previous period's.

        Parameters
        ----------
        n : int
            Offset in ticks of Tu: the reference at t + n Tu.

        Returns
        -------
        Reference
        """
        i = self._i + n
        if 0 <= i < len(self._th):
            return _new(Reference, (self._th[i], self._om[i], self._al[i]))
        return self._far((self.k + n) * self._Tu)


@dataclass(slots=True)
class EstimatorRecord:
    """What an ``estimate`` hook reports: the estimate after the call and why it (not) moved.

    Each field's meaning and unit are its metadata (``doc``, ``unit``), which the log's
    schema takes.
    """

    J: float = spec("estimate of the inertia (eq. 2)", "kg m^2")
    D: float = spec("estimate of the damping (eq. 2)", "N m s/rad")
    U: float = spec("estimate of the unbalance torque (eq. 2)", "N m")
    kappa: float = spec("excitation measure, e.g. the smallest eigenvalue of the PE matrix "
                        "(eq. 8)", "-")
    gate: bool = spec("whether the trajectory condition allowed an update (eq. 18)", "-")
    updated: bool = spec("whether this call changed the estimate", "-")
    Fc: float | None = spec("estimate of the Coulomb torque, when estimated", "N m", default=None)

    @property
    def estimates(self) -> dict[str, float]:
        """{J, D, U[, Fc]}, as summary.json's ``estimates``."""
        out = {"J": self.J, "D": self.D, "U": self.U}
        if self.Fc is not None:
            out["Fc"] = self.Fc
        return out


@runtime_checkable
class Controller(Protocol):
    """What the scheduler needs of a controller (the hooks above are optional)."""

    def reset(self, context: Context) -> None:
        """Prepare for a run: design from ``context`` and clear all state.

        Parameters
        ----------
        context : Context
            Periods, nominal model, torque limit and seed of the run.
        """

    def update(self, obs: Observation) -> float:
        """Torque command for this tick.

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.

        Returns
        -------
        float
            Total torque [N m]; the scheduler applies the torque limit.
        """

