"""The multirate loop: the only module that knows time.

Periods (all validated by :mod:`marc.scenario` as integer multiples of the one below and
stored here as integer tick counts of the base tick Tu):

    physics step = Tu / substeps  <  Tu  <=  Ty  <=  Tr  <=  T_rls

Order of work within tick k (time t = k Tu), fixed:

1. **sample**: every Ty, the encoder y[k] of motor 1 (offset 0);
2. **estimator**: every T_rls, ``controller.estimate(x_d(t - delay))`` (offset 0, after the
   sample; ``delay`` = the controller's ``estimate_delay`` ticks, the age of its regressor);
3. **feedforward frame**: every Tr, ``controller.frame(x_d(t), x_d(t + Tr))`` (offset 0);
4. **feedback**: ``controller.update(j, y, theta_d, fresh)`` -> torque command;
5. **hold**: the plant holds the command (after its torque limits) for Tu;
6. **step**: the plant advances by Tu (``substeps`` physics steps).

Signals are recorded at the start of each tick (the sample instant) into fixed-size chunks
that are handed to the sinks (the MCAP log) and then reused, so a long run does not hold
its history in memory. A chunk also carries, under ``"estimator"``, one record
``(k, J, D, U[, Fc], kappa, gate, updated)`` per estimator call in it. No wall-clock time enters the loop; wall time is measured around it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from marc.control.base import Controller
from marc.scenario import Timing
from marc.trajectory import SCurve

__all__ = ["Rates", "Divergence", "RunStats", "Sink", "simulate", "CHUNK_TICKS",
           "DIVERGENCE_ANGLE", "TORQUE_BOUND", "SIGNALS"]

CHUNK_TICKS = 250
"""Ticks per recorded chunk (0.1 s at Tu = 0.4 ms): the most a killed run can lose."""

DIVERGENCE_ANGLE = 100.0
"""|theta| [rad] beyond which a run is declared diverged (about 16 turns)."""

TORQUE_BOUND = 1e9
"""|u| [N m] of a torque command beyond which (or NaN) a run is declared diverged; the
plant saturates any finite command at its limit, so this only catches a controller that
has blown up."""

SIGNALS = ("theta_d", "omega_d", "alpha_d", "y", "theta1", "theta2", "coupling_torque", "u",
           "u_ff", "u_fb")
"""Signals of a chunk, each an array of shape (n,): reference [rad, rad/s, rad/s^2],
encoder [rad], true angles of motor 1 and 2 [rad], the torque the coupling exerts on motor
1's side [N m], applied, feedforward and feedback torque [N m]."""


class Divergence(RuntimeError):
    """A run went unstable; the message names the time, the signal and its value."""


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
        """Convert validated periods [s] to tick counts."""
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

    def write(self, controller: str, k0: int, chunk: dict) -> None:
        """Take signals of ticks ``k0 .. k0 + n - 1`` (arrays of :data:`SIGNALS`) and the
        chunk's estimator records (list under ``"estimator"``)."""


def simulate(plant, controller: Controller, trajectory: SCurve, timing: Timing, n_ticks: int,
             sinks: tuple[Sink, ...] = (), chunk_ticks: int = CHUNK_TICKS,
             record_substeps: bool = False, settle_tick: int = 0) -> RunStats:
    """Run one controller against one plant in the multirate loop.

    The plant is reset to rest at theta_d(0); the controller is reset.

    Parameters
    ----------
    plant : BenchPlant or IdealPlant
        The plant (see :mod:`marc.plant`).
    controller : Controller
        The controller.
    trajectory : SCurve
        Reference.
    timing : Timing
        Validated periods [s].
    n_ticks : int
        Number of ticks of Tu to run.
    sinks : tuple of Sink
        Receivers of the recorded chunks (e.g. the MCAP log).
    chunk_ticks : int
        Ticks per chunk.
    record_substeps : bool
        Also record motor 1's angle after every physics substep (chunk key
        ``theta1_substeps``, shape (n, substeps)) and measure the inter-sample error.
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
    marc.plant.PlantError
        If MuJoCo raised a warning (checked after every chunk).
    """
    rates = Rates.from_timing(timing)
    Tu, ny, nr, n_rls = rates.Tu, rates.ny, rates.nr, rates.n_rls
    stats = RunStats()
    theta_d0 = float(trajectory.sample(np.zeros(1))[0][0])
    plant.reset(theta_d0)
    controller.reset()
    update, step, sample, angles = controller.update, plant.step, plant.sample, plant.angles
    frame = controller.frame if controller.uses_frame else None
    estimate = controller.estimate if controller.uses_estimate else None
    record = controller.estimator_record if estimate is not None else None
    lb = controller.estimate_delay                 # look-back of the reference, in ticks
    events: list[tuple] = []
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
    y = 0.0
    t_start = time.perf_counter()
    for k0 in range(0, n_ticks, chunk_ticks):
        n = min(chunk_ticks, n_ticks - k0)
        # Reference for this chunk plus one frame of look-ahead, computed vectorized.
        t = Tu * np.arange(k0 - lb, k0 + n + nr)
        ref = trajectory.sample(t)
        th_d, om_d, al_d = ref[0].tolist(), ref[1].tolist(), ref[2].tolist()
        events.clear()
        j, completed = 0, False
        try:
            for j in range(n):
                k = k0 + j
                fresh = k % ny == 0
                if fresh:                                                     # 1. sample
                    y, th1, th2, tc = sample()
                else:
                    th1, th2, tc = angles()
                if estimate is not None and k % n_rls == 0:                   # 2. estimator
                    estimate(th_d[j], om_d[j], al_d[j])        # index j is tick k - lb
                    events.append((k, *record()))
                i = j + lb                                     # index of tick k in the lists
                jf = k % nr
                if jf == 0 and frame is not None:                             # 3. frame
                    frame(th_d[i], om_d[i], th_d[i + nr], om_d[i + nr])
                if not -bound < th1 < bound:
                    raise Divergence(f"t = {k * Tu:.4f} s: theta1 = {th1!r} rad is beyond "
                                     f"+-{bound:g} rad (the loop is unstable)")
                b_y[j], b_th1[j], b_th2[j], b_tc[j] = y, th1, th2, tc
                u = update(jf, y, th_d[i], fresh)                             # 4. feedback
                if not -TORQUE_BOUND < u < TORQUE_BOUND:
                    raise Divergence(f"t = {k * Tu:.4f} s: torque command u = {u!r} N m is "
                                     f"not finite or beyond +-{TORQUE_BOUND:g} N m")
                b_u[j] = step(u)                                              # 5.-6. hold, step
                b_uff[j], b_ufb[j] = controller.u_ff, controller.u_fb
                if b_sub is not None:
                    b_sub[j * ns:(j + 1) * ns] = substeps
            completed = True
        finally:
            done = n if completed else j      # ticks before the failing one are complete
            if done:
                chunk = {"theta_d": ref[0][lb:lb + done], "omega_d": ref[1][lb:lb + done],
                         "alpha_d": ref[2][lb:lb + done]}
                chunk.update({name: np.array(values[:done]) for name, values in buf.items()})
                chunk["estimator"] = [e for e in events if e[0] < k0 + done]
                if b_sub is not None:
                    sub = np.array(b_sub[:done * ns]).reshape(done, ns)
                    t_sub = Tu * (k0 + (np.arange(done * ns) + 1.0) / ns)
                    e_sub = trajectory.sample(t_sub)[0] - sub.ravel()
                    peak = float(np.max(np.abs(e_sub)))
                    stats.intersample_max_abs_error = (
                        peak if math.isnan(stats.intersample_max_abs_error)
                        else max(stats.intersample_max_abs_error, peak))
                    chunk["theta1_substeps"] = sub
                err = chunk["theta_d"] - chunk["theta1"]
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
                    np.abs(chunk["u"]) >= plant.u_max * (1.0 - 1e-12)))
                for sink in sinks:
                    sink.write(controller.name, k0, chunk)
            stats.wall_s = time.perf_counter() - t_start
        plant.check_warnings()
    return stats
