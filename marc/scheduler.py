"""The multirate loop: the only module that knows time.

Periods (all validated by :mod:`marc.scenario` as integer multiples of the one below and
stored here as integer tick counts of the base tick Tu):

    physics step = Tu / substeps  <  Tu  <=  Ty  <=  Tr  <=  T_rls

Order of work within tick k (time t = k Tu), fixed (see :mod:`marc.control.interface`):

1. **sample**: every Ty, the encoder y[k] of motor 1 (offset 0);
2. **estimator**: every T_rls, ``controller.estimate(obs)`` (offset 0, after the sample);
3. **feedforward frame**: every Tr, ``controller.frame(obs)`` (offset 0);
4. **control**: ``controller.update(obs)`` -> torque command;
5. **hold**: the command, after the torque limit (applied here and nowhere else), is held
   for Tu;
6. **step**: the plant advances by Tu (``substeps`` physics steps).

Signals are recorded at the start of each tick (the sample instant) into fixed-size
:class:`Chunk` records that are handed to the sinks (the MCAP log, the metrics) and then
dropped, so a long run does not hold its history in memory. No wall-clock time enters the
loop; wall time is measured around it.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import re
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from marc.control.interface import (LOG_TIME, Context, Controller, EstimatorRecord, Model,
                                    Observation, Reference)
from marc.plant import PlantError
from marc.scenario import Nominal, Timing
from marc.trajectory import SCurve

__all__ = ["Rates", "Divergence", "ControllerError", "RunStats", "Chunk", "EstimatorEvent",
           "Series", "Sink", "simulate", "CHUNK_TICKS", "DIVERGENCE_ANGLE", "TORQUE_BOUND",
           "SIGNALS"]

CHUNK_TICKS = 250
"""Ticks per recorded chunk (0.1 s at Tu = 0.4 ms): the most a killed run can lose."""

DIVERGENCE_ANGLE = 100.0
"""|theta| [rad] beyond which a run is declared diverged (about 16 turns)."""

TORQUE_BOUND = 1e9
"""|u| [N m] of a torque command beyond which (or NaN) a run is declared diverged; the
plant saturates any finite command at its limit, so this only catches a controller that
has blown up."""



REFERENCE_MARGIN = CHUNK_TICKS
"""Ticks of reference computed beyond each side of a chunk, for ``obs.reference(n)``."""


class Divergence(RuntimeError):
    """A run went unstable; the message names the time, the signal and its value."""


class ControllerError(RuntimeError):
    """A controller's hook raised or returned something that is not a torque; the message
    names the time, the tick, the hook and the cause."""


@dataclass(slots=True)
class EstimatorEvent:
    """One estimator call: when, and what the controller's ``estimate`` hook reported.

    Attributes
    ----------
    k : int
        Tick of the call.
    t : float
        Its time [s].
    record : EstimatorRecord
        The estimate and its gates after the call.
    """

    k: int
    t: float
    record: EstimatorRecord


@dataclass(kw_only=True)
class Series:
    """The per-tick signals of a run (or of a part of it), one array each.

    Attributes
    ----------
    t : ndarray
        Time of each tick [s].
    theta_d, omega_d, alpha_d : ndarray
        Reference [rad], [rad/s], [rad/s^2].
    y : ndarray
        Encoder reading of motor 1 [rad].
    theta1, theta2 : ndarray
        True angles of motor 1 and 2 [rad].
    coupling_torque : ndarray
        Torque the coupling exerts on motor 1's side [N m].
    u : ndarray
        Torque applied (after the limit and the computation delay) [N m].
    u_ff, u_fb : ndarray
        Feedforward and feedback parts of the command [N m] (NaN when the controller does
        not report them).
    """

    t: np.ndarray
    theta_d: np.ndarray
    omega_d: np.ndarray
    alpha_d: np.ndarray
    y: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    coupling_torque: np.ndarray
    u: np.ndarray
    u_ff: np.ndarray
    u_fb: np.ndarray


@dataclass(kw_only=True)
class Chunk(Series):
    """Ticks ``k0 .. k0 + n - 1`` of one controller's run, as the sinks receive them: the
    :class:`Series` of those ticks, and

    Attributes
    ----------
    k0 : int
        First tick.
    estimator : list of EstimatorEvent
        The estimator calls in the chunk.
    signals : dict of str to ndarray
        The controller's own ``signals``, one value per tick.
    theta1_substeps : ndarray, optional
        Motor 1's angle after each physics substep, shape (n, substeps) [rad].
    """

    k0: int
    estimator: list[EstimatorEvent] = field(default_factory=list)
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    theta1_substeps: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)


SIGNALS = tuple(f.name for f in dataclasses.fields(Series))
"""Names of the per-tick signals (:class:`Series`), each an array of shape (n,)."""


@dataclass(frozen=True)
class Rates:
    """Periods as integer tick counts of Tu.

    Attributes
    ----------
    Tu : float
        Base tick [s].
    ny, nr, n_rls : int
        Ty, Tr and T_rls in ticks of Tu.
    """

    Tu: float
    ny: int
    nr: int
    n_rls: int

    @classmethod
    def from_timing(cls, timing: Timing) -> "Rates":
        """Convert validated periods [s] to tick counts.

        Parameters
        ----------
        timing : Timing
            Validated periods [s].

        Returns
        -------
        Rates
        """
        return cls(Tu=timing.Tu, ny=round(timing.Ty / timing.Tu),
                   nr=round(timing.Tr / timing.Tu), n_rls=round(timing.T_rls / timing.Tu))


@dataclass
class RunStats:
    """What one closed-loop run measured.

    Attributes
    ----------
    ticks : int
        Control ticks run.
    samples, frames, estimates : int
        How often the sample, the feedforward frame and the estimator fired.
    sum_sq_error : float
        Sum of (theta_d - theta1)^2 over the ticks [rad^2].
    settled_ticks : int
        Ticks from ``settle_tick`` on (the settled window).
    settled_sum_sq_error : float
        Sum of (theta_d - theta1)^2 over the settled window [rad^2].
    max_abs_error : float
        Largest |theta_d - theta1| at the ticks [rad].
    intersample_max_abs_error : float
        Largest |theta_d - theta1| over every physics substep (NaN if not recorded) [rad].
    saturated_ticks : int
        Ticks whose applied torque was at the plant's limit.
    wall_s : float
        Wall-clock time of the loop [s].
    """

    ticks: int = 0
    samples: int = 0
    frames: int = 0
    estimates: int = 0
    sum_sq_error: float = 0.0
    settled_ticks: int = 0
    settled_sum_sq_error: float = 0.0
    max_abs_error: float = 0.0
    intersample_max_abs_error: float = math.nan
    saturated_ticks: int = 0
    wall_s: float = 0.0

    @property
    def rmsd(self) -> float:
        """Root-mean-square tracking error theta_d - theta1 [rad]."""
        return math.sqrt(self.sum_sq_error / self.ticks) if self.ticks else math.nan

    @property
    def settled_rmsd(self) -> float:
        """Root-mean-square tracking error over the settled window [rad] (NaN if empty)."""
        return (math.sqrt(self.settled_sum_sq_error / self.settled_ticks)
                if self.settled_ticks else math.nan)


class Sink(Protocol):
    """Receives recorded chunks; must not change them (publish only)."""

    def write(self, controller: str, chunk: Chunk) -> None:
        """Take the next chunk of ``controller``'s run."""


def _is_number(value: object) -> bool:
    """Whether ``value`` is a real number (an int, float or NumPy scalar or 0-d array, not
    a bool)."""
    if isinstance(value, np.ndarray):
        return value.shape == () and value.dtype.kind in "fiu"
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def _fits(value: object) -> bool:
    """Whether a number converts to a float (a huge int does not)."""
    try:
        float(value)
    except (OverflowError, TypeError, ValueError):
        return False
    return True


def _short(value: object) -> str:
    try:
        text = repr(value)
    except Exception:                                # noqa: BLE001 - a user's broken __repr__
        text = "?"
    return f"{text if len(text) <= 40 else text[:37] + '...'} ({type(value).__name__})"


def _torque(u: object, k: int, Tu: float) -> float:
    """A hook's return value as a float torque, or :class:`ControllerError`."""
    if _is_number(u):
        try:
            return float(u)
        except (OverflowError, TypeError, ValueError):
            pass
    raise ControllerError(f"t = {k * Tu:.4f} s (tick {k}): update() returned {_short(u)}, "
                          f"not a torque in N m")


def _record(record: object, k: int, Tu: float) -> EstimatorRecord:
    """An ``estimate`` hook's return value checked field by field, or ControllerError."""
    if (type(record) is EstimatorRecord and type(record.J) is type(record.D) is type(record.U)
            is type(record.kappa) is float and (record.Fc is None or type(record.Fc) is float)
            and type(record.gate) is type(record.updated) is bool):
        return record                           # the usual case, checked cheaply
    where = f"t = {k * Tu:.4f} s (tick {k}): estimate() returned"
    if not isinstance(record, EstimatorRecord):
        raise ControllerError(f"{where} {_short(record)}, not an EstimatorRecord or None")
    for name in ("J", "D", "U", "kappa", "Fc"):
        value = getattr(record, name)
        if not (_is_number(value) and _fits(value) or (name == "Fc" and value is None)):
            raise ControllerError(f"{where} a record whose {name} is {_short(value)}, not a "
                                  f"number")
    for name in ("gate", "updated"):
        if not isinstance(getattr(record, name), (bool, np.bool_)):
            raise ControllerError(f"{where} a record whose {name} is "
                                  f"{_short(getattr(record, name))}, not true or false")
    return record


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
"""A signal's name: a protobuf field name (the log's ``marc.Signals`` schema names them)."""


def _signal_names(controller: object) -> tuple[str, ...]:
    """The controller's ``signals``, checked after ``reset``: names of number attributes."""
    names = getattr(controller, "signals", ()) or ()
    try:
        listed = tuple(names) if not isinstance(names, str) else None
    except TypeError:                                # not iterable
        listed = None
    if listed is None or not all(isinstance(n, str) for n in listed):
        raise ControllerError(f"t = 0.0000 s (tick 0): signals is {_short(names)}, not a "
                              f"tuple of attribute names")
    names = listed
    for n in names:
        if not _NAME.fullmatch(n):
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, not a name "
                                  f"the log's schema can carry (ASCII letters, digits and _, "
                                  f"not starting with a digit)")
        if n == LOG_TIME:
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, the name the "
                                  f"log gives simulated time; rename that signal")
        if not hasattr(controller, n):
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, an attribute "
                                  f"the controller does not have after reset()")
        if not _is_number(getattr(controller, n)):
            raise ControllerError(f"t = 0.0000 s (tick 0): signals names {n!r}, which after "
                                  f"reset() is {_short(getattr(controller, n))}, not a number")
    return tuple(names)


def _signal_table(rows: list, names: tuple[str, ...], k0: int, Tu: float) -> np.ndarray:
    """The chunk's own signals as an (n, len(names)) array, or ControllerError naming the
    first value that is not a number."""
    if len(names) == 1:
        if set(map(type, rows)) <= {float}:                  # the usual case, at C speed
            return np.array(rows, dtype=float).reshape(len(rows), 1)
        rows = [(v,) for v in rows]
    for j, row in enumerate(rows):
        for name, value in zip(names, row):
            if type(value) is not float and not (_is_number(value) and _fits(value)):
                k = k0 + j
                raise ControllerError(f"t = {k * Tu:.4f} s (tick {k}): {name} is "
                                      f"{_short(value)}, not a number")
    return np.array(rows, dtype=float).reshape(len(rows), len(names))


def _text(exc: BaseException) -> str:
    """``exc``'s message on one line, at most 200 characters (even if its __str__ fails)."""
    try:
        text = " ".join(str(exc).split())
    except Exception:                                # noqa: BLE001 - a user's broken __str__
        text = "(its message cannot be shown)"
    return text if len(text) <= 200 else text[:197] + "..."


def _controller_failure(exc: BaseException, hooks: dict, marc_code: set, k: int,
                        Tu: float) -> ControllerError | None:
    """A :class:`ControllerError` for an exception the loop met in the controller's code
    (a hook, a property or value it handed over); None for marc's own (the plant's, the
    reference's), which must propagate."""
    if isinstance(exc, (KeyboardInterrupt, Divergence, ControllerError, PlantError)):
        return None
    tb = exc.__traceback__
    called = tb.tb_next if tb is not None else None
    code = called.tb_frame.f_code if called is not None else None
    if code in marc_code:
        return None
    where = next((f"{name}() raised " for name, hook in hooks.items()
                  if code is not None and getattr(hook, "__code__", None) is code), "")
    text = _text(exc)
    return ControllerError(f"t = {k * Tu:.4f} s (tick {k}): {where}{type(exc).__name__}"
                           + (f": {text}" if text else ""))


def simulate(plant, controller: Controller, trajectory: SCurve, timing: Timing, n_ticks: int,
             sinks: tuple[Sink, ...] = (), *, context: Context | None = None,
             name: str = "controller", chunk_ticks: int = CHUNK_TICKS,
             record_substeps: bool = False, settle_tick: int = 0) -> RunStats:
    """Run one controller against one plant in the multirate loop.

    The plant is reset to rest at theta_d(0); the controller is reset with ``context``
    (its ``trajectory`` set to ``trajectory``), and closed after the run if it has a
    ``close`` method.

    Parameters
    ----------
    plant : marc.plant.Plant
        The plant (see :mod:`marc.plant`).
    controller : Controller
        The controller (see :mod:`marc.control.interface`).
    trajectory : SCurve
        Reference.
    timing : Timing
        Validated periods [s].
    n_ticks : int
        Number of ticks of Tu to run.
    sinks : tuple of Sink
        Receivers of the recorded chunks (e.g. the MCAP log).
    context : Context, optional
        Handed to ``controller.reset``; None: ``timing``, the default nominal model (Table
        2), the plant's torque limit and seed 0.
    name : str
        The controller's name, for the sinks.
    chunk_ticks : int
        Ticks per chunk.
    record_substeps : bool
        Also record motor 1's angle after every physics substep
        (:attr:`Chunk.theta1_substeps`) and measure the inter-sample error.
    settle_tick : int
        First tick of the settled window of :attr:`RunStats.settled_rmsd`.

    Returns
    -------
    RunStats
        Counts, error statistics and wall time.

    Raises
    ------
    Divergence
        If |theta| leaves :data:`DIVERGENCE_ANGLE`, or the torque command
        :data:`TORQUE_BOUND`, or either becomes non-finite; the message names the time, the
        signal and its value, and the chunk up to that tick is handed to the sinks first.
    ControllerError
        If a hook of the controller raised, ``update`` returned something that is not a
        number, or ``estimate`` something that is not an EstimatorRecord or None; or if
        its ``close`` raised after the last tick (after a run that stopped, ``close`` is
        called and what it raises is ignored).
    marc.plant.PlantError
        If MuJoCo raised a warning (checked after every chunk).
    """
    theta_d0 = float(trajectory.sample(np.zeros(1))[0][0])
    plant.reset(theta_d0)
    if context is None:
        n = Nominal()
        context = Context(Tu=timing.Tu, Ty=timing.Ty, Tr=timing.Tr, T_rls=timing.T_rls,
                          nominal=Model(n.J, n.D, n.U), torque_limit=plant.u_max, seed=0)
    context = dataclasses.replace(context, trajectory=trajectory)
    close = getattr(controller, "close", None)
    try:
        try:
            controller.reset(context)
        except (KeyboardInterrupt, PlantError, ControllerError):
            raise
        except BaseException as exc:
            text = _text(exc)
            raise ControllerError(f"t = 0.0000 s (tick 0): reset() raised "
                                  f"{type(exc).__name__}" + (f": {text}" if text else "")) from None
        stats = _loop(plant, controller, trajectory, Rates.from_timing(timing), n_ticks,
                      sinks, context.torque_limit, name, chunk_ticks, record_substeps,
                      settle_tick)
    except BaseException:
        if callable(close):
            try:
                close()
            except Exception:                    # noqa: BLE001 - the run's own failure counts
                pass
        raise
    if callable(close):
        try:
            close()
        except (KeyboardInterrupt, ControllerError):
            raise
        except BaseException as exc:
            text = _text(exc)
            raise ControllerError(f"t = {n_ticks * timing.Tu:.4f} s (tick {n_ticks}): after "
                                  f"the last tick, close() raised {type(exc).__name__}"
                                  + (f": {text}" if text else "")) from None
    return stats


def _loop(plant, controller: Controller, trajectory: SCurve, rates: Rates, n_ticks: int,
          sinks: tuple[Sink, ...], u_max: float, name: str, chunk_ticks: int,
          record_substeps: bool, settle_tick: int) -> RunStats:
    """The ticks of :func:`simulate` after ``reset``."""
    Tu, ny, nr, n_rls = rates.Tu, rates.ny, rates.nr, rates.n_rls
    stats = RunStats()
    update = controller.update
    frame = getattr(controller, "frame", None)
    estimate = getattr(controller, "estimate", None)
    hooks = {n: h for n, h in (("update", update), ("frame", frame), ("estimate", estimate))
             if h is not None}
    marc_code = {getattr(f, "__code__", None) for f in (plant.step, plant.sample, plant.angles,
                                                         trajectory.sample)} - {None}
    split = hasattr(controller, "u_ff") and hasattr(controller, "u_fb")
    for hook, fn in (("update", update), ("frame", frame), ("estimate", estimate)):
        if fn is not None and not callable(fn):
            raise ControllerError(f"t = 0.0000 s (tick 0): {hook} is {_short(fn)}, not a method")
    names = _signal_names(controller)
    own = operator.attrgetter(*names) if names else None
    step, sample, angles = plant.step, plant.sample, plant.angles

    def far(t: float) -> Reference:
        ref = trajectory.sample(np.array([t]))
        return Reference(float(ref[0][0]), float(ref[1][0]), float(ref[2][0]))

    obs = Observation(Tu, far)
    events: list[EstimatorEvent] = []
    bound = DIVERGENCE_ANGLE
    plant.record_substeps = record_substeps
    ns = plant.substeps
    substeps = plant.substep_theta
    b_sub = [0.0] * (chunk_ticks * ns) if record_substeps else None
    # Buffers reused for every chunk (lists: item stores are cheaper than ndarray stores).
    buf = {name: [0.0] * chunk_ticks
           for name in ("y", "theta1", "theta2", "coupling_torque", "u", "u_ff", "u_fb")}
    b_y, b_th1, b_th2, b_tc = buf["y"], buf["theta1"], buf["theta2"], buf["coupling_torque"]
    b_u, b_uff, b_ufb = buf["u"], buf["u_ff"], buf["u_fb"]
    b_own: list = []
    y = 0.0
    margin = REFERENCE_MARGIN
    t_start = time.perf_counter()
    for k0 in range(0, n_ticks, chunk_ticks):
        n = min(chunk_ticks, n_ticks - k0)
        # Reference for this chunk plus a margin on each side, computed vectorized.
        ref = trajectory.sample(Tu * np.arange(k0 - margin, k0 + n + margin))
        th_d = ref[0].tolist()
        obs._th, obs._om, obs._al = th_d, ref[1].tolist(), ref[2].tolist()
        events.clear()
        b_own.clear()
        j, k, completed = 0, k0, False
        try:
            for j in range(n):
                k = k0 + j
                i = j + margin                                 # index of tick k in the lists
                obs.k, obs._i, obs.theta_d = k, i, th_d[i]
                fresh = k % ny == 0
                if fresh:                                                     # 1. sample
                    y, th1, th2, tc = sample()
                    obs.y = y
                else:
                    th1, th2, tc = angles()
                obs.fresh = fresh
                if estimate is not None and k % n_rls == 0:                   # 2. estimator
                    record = estimate(obs)
                    if record is not None:
                        events.append(EstimatorEvent(k, k * Tu, _record(record, k, Tu)))
                if frame is not None and k % nr == 0:                         # 3. frame
                    frame(obs)
                if not -bound < th1 < bound:
                    raise Divergence(f"t = {k * Tu:.4f} s: theta1 = {th1!r} rad is beyond "
                                     f"+-{bound:g} rad (the loop is unstable)")
                b_y[j], b_th1[j], b_th2[j], b_tc[j] = y, th1, th2, tc
                u = update(obs)                                               # 4. control
                if type(u) is not float:
                    u = _torque(u, k, Tu)
                if not -TORQUE_BOUND < u < TORQUE_BOUND:
                    raise Divergence(f"t = {k * Tu:.4f} s: torque command u = {u!r} N m is "
                                     f"not finite or beyond +-{TORQUE_BOUND:g} N m")
                u = -u_max if u < -u_max else (u_max if u > u_max else u)     # 5. hold
                obs.u = u
                b_u[j] = step(u)                                              # 6. step
                if split:
                    b_uff[j], b_ufb[j] = controller.u_ff, controller.u_fb
                if own is not None:
                    b_own.append(own(controller))
                if b_sub is not None:
                    b_sub[j * ns:(j + 1) * ns] = substeps
            completed = True
        except BaseException as exc:
            failure = _controller_failure(exc, hooks, marc_code, k, Tu)
            if failure is None:
                raise
            raise failure from None
        finally:
            done = n if completed else j      # ticks before the failing one are complete
            if done:
                values = {name: np.array(v[:done]) for name, v in buf.items()
                          if split or name not in ("u_ff", "u_fb")}
                if split:
                    for part in ("u_ff", "u_fb"):
                        values[part] = _signal_table(buf[part][:done], (part,), k0, Tu)[:, 0]
                else:
                    values["u_ff"] = values["u_fb"] = np.full(done, math.nan)
                chunk = Chunk(k0=k0, t=Tu * np.arange(k0, k0 + done),
                              theta_d=ref[0][margin:margin + done],
                              omega_d=ref[1][margin:margin + done],
                              alpha_d=ref[2][margin:margin + done],
                              estimator=[e for e in events if e.k < k0 + done], **values)
                if own is not None:
                    table = _signal_table(b_own[:done], names, k0, Tu)
                    chunk.signals = {s: table[:, c] for c, s in enumerate(names)}
                if b_sub is not None:
                    sub = np.array(b_sub[:done * ns]).reshape(done, ns)
                    t_sub = Tu * (k0 + (np.arange(done * ns) + 1.0) / ns)
                    e_sub = trajectory.sample(t_sub)[0] - sub.ravel()
                    peak = float(np.max(np.abs(e_sub)))
                    stats.intersample_max_abs_error = (
                        peak if math.isnan(stats.intersample_max_abs_error)
                        else max(stats.intersample_max_abs_error, peak))
                    chunk.theta1_substeps = sub
                err = chunk.theta_d - chunk.theta1
                stats.ticks += done                 # blocks fired: multiples of their period
                stats.samples = -(-stats.ticks // ny)
                stats.frames = -(-stats.ticks // nr)
                stats.estimates = -(-stats.ticks // n_rls) if estimate is not None else 0
                stats.sum_sq_error += float(err @ err)
                settled = err[max(settle_tick - k0, 0):]
                stats.settled_ticks += len(settled)
                stats.settled_sum_sq_error += float(settled @ settled)
                stats.max_abs_error = max(stats.max_abs_error, float(np.max(np.abs(err))))
                stats.saturated_ticks += int(np.count_nonzero(
                    np.abs(chunk.u) >= u_max * (1.0 - 1e-12)))
                for sink in sinks:
                    sink.write(name, chunk)
            stats.wall_s = time.perf_counter() - t_start
        plant.check_warnings()
    return stats
