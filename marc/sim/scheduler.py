"""The multirate loop: the only module that knows time, and it only schedules.

Periods (validated by :mod:`marc.config` as integer multiples of the one below, and handed
here as :class:`~marc.registry.rates.Rates`, tick counts of the base tick Tu):

    physics step = Tu / substeps  <  Tu  <=  Ty  <=  Tr  <=  T_rls

Order of work within tick k (time t = k Tu), fixed (see :mod:`marc.control.interface`):

1. **sample**: every Ty, the encoder y[k] of motor 1 (offset 0);
2. **estimator**: every T_rls, ``controller.estimate(obs)`` (offset 0, after the sample);
3. **feedforward frame**: every Tr, ``controller.frame(obs)`` (offset 0);
4. **control**: ``controller.update(obs)`` -> torque command;
5. **hold**: the command, after the torque limit (applied here and nowhere else), is held
   for Tu;
6. **step**: the plant advances by Tu (``substeps`` physics steps).

Signals are recorded at the start of each tick (the sample instant) into read-only
:class:`~marc.sim.chunks.Chunk` records that are handed to the sinks (the MCAP log, the
metrics of :mod:`marc.analysis.metrics`) and then dropped, so a long run does not hold its
history in memory. The loop computes no metric. No wall-clock time enters the loop; wall
time is measured around it.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import time
from dataclasses import dataclass

import numpy as np

from marc.config.plant import Nominal
from marc.control.interface import (Context, Controller, ControllerError, Model, Observation,
                                    Reference, Trajectory)
from marc.registry.rates import Rates
from marc.sim.chunks import Chunk, EstimatorEvent, Sink
from marc.sim.description import PlantError
from marc.sim.hooks import (Divergence, as_record, as_torque, controller_failure, one_line, short,
                            signal_names, signal_table)
from marc.sim.plant import Plant
from marc.sim.watchdog import UNWATCHED, Watchdog
from marc.system.supervise import guard

__all__ = ["Divergence", "RunStats", "simulate", "CHUNK_TICKS", "CHUNK_SECONDS",
           "chunk_ticks_for", "DIVERGENCE_ANGLE", "TORQUE_BOUND"]

CHUNK_TICKS = 250
"""Most ticks per recorded chunk (0.1 s at Tu = 0.4 ms)."""

CHUNK_SECONDS = 0.1
"""Most simulated time per recorded chunk [s]: the most a killed run can lose."""


def chunk_ticks_for(Tu: float) -> int:
    """Ticks per recorded chunk at tick period ``Tu``: :data:`CHUNK_TICKS`, fewer where
    they would cover more than :data:`CHUNK_SECONDS` (100 at Tu = 1 ms), at least 1.

    Parameters
    ----------
    Tu : float
        Tick period [s].

    Returns
    -------
    int
    """
    return max(1, min(CHUNK_TICKS, math.floor(CHUNK_SECONDS / Tu * (1 + 1e-9))))

DIVERGENCE_ANGLE = 100.0
"""|theta| [rad] beyond which a run is declared diverged (about 16 turns)."""

TORQUE_BOUND = 1e9
"""|u| [N m] of a torque command beyond which (or NaN) a run is declared diverged; the
plant saturates any finite command at its limit, so this only catches a controller that
has blown up."""

REFERENCE_MARGIN = CHUNK_TICKS
"""Ticks of reference computed beyond each side of a chunk, for ``obs.reference(n)``."""

_BUFFERS = ("y", "theta1", "theta2", "coupling_torque", "u", "u_ff", "u_fb")
"""The per-tick signals the loop records, besides the reference."""


@dataclass
class RunStats:
    """How often each block of one closed-loop run fired, and its wall time.

    Attributes
    ----------
    ticks : int
        Control ticks run.
    samples, frames, estimates : int
        How often the sample, the feedforward frame and the estimator fired.
    wall_s : float
        Wall-clock time of the loop [s].
    """

    ticks: int = 0
    samples: int = 0
    frames: int = 0
    estimates: int = 0
    wall_s: float = 0.0


def simulate(plant: Plant, controller: Controller, trajectory: Trajectory, rates: Rates,
             n_ticks: int, sinks: tuple[Sink, ...] = (), *, context: Context | None = None,
             name: str = "controller", chunk_ticks: int | None = None,
             record_substeps: bool = False,
             initial: tuple[float, float] | None = None,
             timeout: float | None = None) -> RunStats:
    """Run one controller against one plant in the multirate loop.

    The plant is reset to rest at theta_d(0); the controller is reset with ``context``
    (its ``trajectory`` set to ``trajectory``), and closed after the run if it has a
    ``close`` method.

    Parameters
    ----------
    plant : marc.sim.plant.Plant
        The plant (see :mod:`marc.sim.plant`).
    controller : Controller
        The controller (see :mod:`marc.control.interface`).
    trajectory : Trajectory
        Reference.
    rates : Rates
        The periods in ticks of Tu.
    n_ticks : int
        Number of ticks of Tu to run.
    sinks : tuple of Sink
        Receivers of the recorded chunks (e.g. the MCAP log, the metrics).
    context : Context, optional
        Handed to ``controller.reset``; None: the periods of ``rates``, the default nominal
        model (Table 2), the plant's torque limit and seed 0.
    name : str
        The controller's name, for the sinks.
    chunk_ticks : int, optional
        Ticks per chunk (default :func:`chunk_ticks_for` ``Tu``: at most 0.1 s each).
    record_substeps : bool
        Also record motor 1's angle after every physics substep
        (:attr:`Chunk.theta1_substeps`).
    initial : tuple of 2 float, optional
        The plant's angle [rad] and velocity [rad/s] at t = 0; None: at rest at
        theta_d(0).

    timeout : float, optional
        Longest ``reset()``, tick or ``close()`` of the controller [s], watched by a
        :class:`~marc.sim.watchdog.Watchdog` (None: no limit).

    Returns
    -------
    RunStats
        Counts and wall time.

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
        called and what it raises is ignored); or if a call took longer than ``timeout``.
    marc.sim.plant.PlantError
        If MuJoCo raised a warning (checked after every chunk).
    """
    if initial is None:
        initial = (float(trajectory.sample(np.zeros(1))[0][0]), 0.0)
    plant.reset(*initial)
    if context is None:
        Tu, n = rates.Tu, Nominal()
        context = Context(Tu=Tu, Ty=rates.ny * Tu, Tr=rates.nr * Tu, T_rls=rates.n_rls * Tu,
                          nominal=Model(n.J, n.D, n.U), torque_limit=plant.u_max, seed=0)
    context = dataclasses.replace(context, trajectory=trajectory)
    close = getattr(controller, "close", None)
    watch = (Watchdog(timeout, rates.Tu, lambda: _Loop._ticks.__code__).start()
             if timeout is not None else UNWATCHED)
    try:
        stats = _run(plant, controller, trajectory, rates, n_ticks, sinks, context, name,
                     chunk_ticks, record_substeps, close, watch)
    except BaseException:
        watch.stop()
        if watch.message:
            raise ControllerError(watch.message) from None
        raise
    watch.stop()
    if watch.message:
        raise ControllerError(watch.message)
    return stats


def _run(plant: Plant, controller: Controller, trajectory: Trajectory, rates: Rates,
         n_ticks: int, sinks: tuple[Sink, ...], context: Context, name: str, chunk_ticks: int,
         record_substeps: bool, close: object, watch: Watchdog) -> RunStats:
    """:func:`simulate` after its defaults: reset, the loop, close; ``watch`` told of each."""
    try:
        try:
            controller.reset(context)
        except (KeyboardInterrupt, PlantError, ControllerError):
            raise
        except BaseException as exc:
            text = one_line(exc)
            raise ControllerError(f"t = 0.0000 s (tick 0): reset() raised "
                                  f"{type(exc).__name__}" + (f": {text}" if text else "")) from None
        loop = _Loop(plant, controller, trajectory, rates, sinks, context.torque_limit, name,
                     chunk_ticks or chunk_ticks_for(rates.Tu), record_substeps)
        watch.follow("the loop", loop.obs)
        stats = loop.run(n_ticks)
        watch.follow("close()")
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
            text = one_line(exc)
            raise ControllerError(f"t = {n_ticks * rates.Tu:.4f} s (tick {n_ticks}): after "
                                  f"the last tick, close() raised {type(exc).__name__}"
                                  + (f": {text}" if text else "")) from None
    return stats


class _Loop:
    """The ticks of :func:`simulate` after ``reset``: the controller's hooks found once,
    the buffers of a chunk reused for every chunk."""

    def __init__(self, plant: Plant, controller: Controller, trajectory: Trajectory,
                 rates: Rates, sinks: tuple[Sink, ...], u_max: float, name: str,
                 chunk_ticks: int, record_substeps: bool) -> None:
        self.plant, self.controller, self.trajectory = plant, controller, trajectory
        self.rates, self.sinks, self.u_max, self.name = rates, sinks, u_max, name
        self.chunk_ticks = chunk_ticks
        update = controller.update
        frame = getattr(controller, "frame", None)
        estimate = getattr(controller, "estimate", None)
        self.hooks = {n: h for n, h in (("update", update), ("frame", frame),
                                        ("estimate", estimate)) if h is not None}
        for hook, fn in self.hooks.items():
            if not callable(fn):
                raise ControllerError(f"t = 0.0000 s (tick 0): {hook} is "
                                      f"{short(fn)}, not a method")
        self.marc_code = {getattr(f, "__code__", None) for f in (
            plant.step, plant.sample, plant.angles, trajectory.sample)} - {None}
        self.split = hasattr(controller, "u_ff") and hasattr(controller, "u_fb")
        self.names = signal_names(controller)
        self.own = operator.attrgetter(*self.names) if self.names else None
        self.obs = Observation(rates.Tu, self._far)
        # Buffers reused for every chunk (lists: item stores are cheaper than ndarray stores).
        self.buf = {b: [0.0] * chunk_ticks for b in _BUFFERS}
        self.b_sub = ([0.0] * (chunk_ticks * plant.substeps) if record_substeps else None)
        self.b_own: list = []
        self.events: list[EstimatorEvent] = []
        self.y = 0.0
        self.stats = RunStats()

    def _far(self, t: float) -> Reference:
        """The reference at a time beyond the chunk's margin."""
        ref = self.trajectory.sample(np.array([t]))
        return Reference(float(ref[0][0]), float(ref[1][0]), float(ref[2][0]))

    def run(self, n_ticks: int) -> RunStats:
        """Run ``n_ticks`` ticks chunk by chunk, handing each chunk to the sinks."""
        Tu, margin, stats = self.rates.Tu, REFERENCE_MARGIN, self.stats
        t_start = time.perf_counter()
        for k0 in range(0, n_ticks, self.chunk_ticks):
            n = min(self.chunk_ticks, n_ticks - k0)
            # Reference for this chunk plus a margin on each side, computed vectorized.
            ref = self.trajectory.sample(Tu * np.arange(k0 - margin, k0 + n + margin))
            ext = self.plant.desc.torques(Tu * np.arange(k0, k0 + n))   # external torques
            self.events.clear()
            self.b_own.clear()
            self._done = 0
            try:
                self._ticks(k0, n, ref, ext)
            finally:
                if self._done:                  # the ticks before a failing one are complete
                    self._publish(k0, self._done, ref, ext)
                stats.wall_s = time.perf_counter() - t_start
            self.plant.check_warnings()
        return stats

    def _ticks(self, k0: int, n: int, ref: tuple, ext: np.ndarray | None) -> None:
        """Ticks ``k0 .. k0 + n - 1`` (steps 1-6 of the module docstring); ``_done`` counts
        the complete ones. An exception of the controller's code becomes its
        :class:`ControllerError` here, where the traceback's next frame is the hook's."""
        Tu, ny, nr, n_rls = self.rates.Tu, self.rates.ny, self.rates.nr, self.rates.n_rls
        controller, obs, events = self.controller, self.obs, self.events
        update = controller.update
        frame = self.hooks.get("frame")
        estimate = self.hooks.get("estimate")
        plant = self.plant
        step, sample, angles = plant.step, plant.sample, plant.angles
        buf, own, b_own, split = self.buf, self.own, self.b_own, self.split
        b_y, b_th1, b_th2, b_tc = buf["y"], buf["theta1"], buf["theta2"], buf["coupling_torque"]
        b_u, b_uff, b_ufb = buf["u"], buf["u_ff"], buf["u_fb"]
        b_sub, ns = self.b_sub, plant.substeps
        sub = [0.0] * ns if b_sub is not None else None
        torque = ext.tolist() if ext is not None else None
        bound, u_max, margin = DIVERGENCE_ANGLE, self.u_max, REFERENCE_MARGIN
        th_d = ref[0].tolist()
        obs._th, obs._om, obs._al = th_d, ref[1].tolist(), ref[2].tolist()
        y = self.y
        k = k0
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
                        events.append(EstimatorEvent(k, k * Tu, as_record(record, k, Tu)))
                if frame is not None and k % nr == 0:                         # 3. frame
                    frame(obs)
                if not -bound < th1 < bound:
                    raise Divergence(f"t = {k * Tu:.4f} s: theta1 = {th1!r} rad is beyond "
                                     f"+-{bound:g} rad (the loop is unstable)")
                b_y[j], b_th1[j], b_th2[j], b_tc[j] = y, th1, th2, tc
                u = update(obs)                                               # 4. control
                if type(u) is not float:
                    u = as_torque(u, k, Tu)
                if not -TORQUE_BOUND < u < TORQUE_BOUND:
                    raise Divergence(f"t = {k * Tu:.4f} s: torque command u = {u!r} N m is "
                                     f"not finite or beyond +-{TORQUE_BOUND:g} N m")
                u = -u_max if u < -u_max else (u_max if u > u_max else u)     # 5. hold
                obs.u = u
                if sub is None and torque is None:                            # 6. step
                    b_u[j] = step(u)
                else:
                    b_u[j] = step(u, sub, None if torque is None else torque[j])
                    if sub is not None:
                        b_sub[j * ns:(j + 1) * ns] = sub
                if split:
                    b_uff[j], b_ufb[j] = controller.u_ff, controller.u_fb
                if own is not None:
                    b_own.append(own(controller))
            self._done = n
        except BaseException as exc:
            self._done = k - k0
            failure = controller_failure(exc, self.hooks, self.marc_code, k, Tu)
            if failure is None:
                raise
            raise failure from None
        finally:
            self.y = y

    def _publish(self, k0: int, done: int, ref: tuple, ext: np.ndarray | None) -> None:
        """Make the chunk of ticks ``k0 .. k0 + done - 1`` and hand it to every sink; a
        signal that is not a number at tick k hands over the ticks before k, then raises."""
        try:
            chunk = self._chunk(k0, done, ref, ext)
        except ControllerError as exc:
            good = getattr(exc, "tick", k0) - k0
            if 0 < good < done:
                self._publish(k0, good, ref, ext)
            raise
        stats, rates = self.stats, self.rates
        stats.ticks += done                         # blocks fired: multiples of their period
        stats.samples = -(-stats.ticks // rates.ny)
        stats.frames = -(-stats.ticks // rates.nr)
        stats.estimates = (-(-stats.ticks // rates.n_rls) if "estimate" in self.hooks else 0)
        guard()                                     # a copy the controller forked ends here
        for sink in self.sinks:
            sink.write(self.name, chunk)

    def _chunk(self, k0: int, done: int, ref: tuple, ext: np.ndarray | None) -> Chunk:
        """The chunk of ticks ``k0 .. k0 + done - 1``."""
        Tu, margin = self.rates.Tu, REFERENCE_MARGIN
        buf, split = self.buf, self.split
        values = {b: np.array(v[:done]) for b, v in buf.items()
                  if split or b not in ("u_ff", "u_fb")}
        if split:
            for part in ("u_ff", "u_fb"):
                values[part] = signal_table(buf[part][:done], (part,), k0, Tu)[:, 0]
        else:
            values["u_ff"] = values["u_fb"] = np.full(done, math.nan)
        signals = {}
        if self.own is not None:
            table = signal_table(self.b_own[:done], self.names, k0, Tu)
            signals = {s: table[:, c] for c, s in enumerate(self.names)}
        substeps = None
        if self.b_sub is not None:
            ns = self.plant.substeps
            substeps = np.array(self.b_sub[:done * ns]).reshape(done, ns)
        values["disturbance"] = (ext[:done].sum(axis=1) if ext is not None
                                 else np.zeros(done))
        chunk = Chunk(k0=k0, t=Tu * np.arange(k0, k0 + done),
                      theta_d=ref[0][margin:margin + done], omega_d=ref[1][margin:margin + done],
                      alpha_d=ref[2][margin:margin + done],
                      estimator=tuple(e for e in self.events if e.k < k0 + done),
                      signals=signals, theta1_substeps=substeps, **values)
        return chunk
