"""Metric sinks: each takes the chunks of a run and computes some of a controller's
metrics, publishing only (a chunk is read-only).

Every metric is a field of :class:`marc.results.summary.ControllerSummary`, where its
meaning and unit are documented once (``marc schema --summary`` prints them); each sink's
``summary(controller)`` returns a mapping of those fields. All are on the true angle of
motor 1, at every tick of Tu, and computed from the unrounded signals (not from the log).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from marc.control.interface import EstimatorRecord, Trajectory
from marc.analysis.response import sine_metrics, step_metrics
from marc.sim.chunks import Chunk
from marc.sim.references import Sine, Step

__all__ = ["TrackingError", "IntersampleError", "ReversalWindows", "CouplingLoad",
           "EstimatorTrace", "StepResponse", "SineResponse", "response_sinks",
           "SATURATION_TOLERANCE"]

SATURATION_TOLERANCE = 1e-12
"""Relative distance from the torque limit within which a command counts as saturated."""

RECOVERY_BAND = 0.05
"""Relative band around the new J and U that counts as recovered after a load change."""


class TrackingError:
    """RMS and peak tracking error, over the run and the settled window, and the share of
    saturated ticks; a scheduler sink.

    Parameters
    ----------
    settle_tick : int
        First tick of the settled window.
    u_max : float
        The plant's total torque limit [N m].
    """

    def __init__(self, settle_tick: int, u_max: float) -> None:
        self.settle_tick, self.u_max = settle_tick, u_max
        self._acc: dict[str, list] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Accumulate the chunk's squared and largest errors and its saturated ticks.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.chunks.Chunk
            Its next ticks.
        """
        acc = self._acc.setdefault(controller, [0, 0.0, 0, 0.0, 0.0, 0])
        err = chunk.theta_d - chunk.theta1
        acc[0] += len(err)
        acc[1] += float(err @ err)
        settled = err[max(self.settle_tick - chunk.k0, 0):]
        acc[2] += len(settled)
        acc[3] += float(settled @ settled)
        acc[4] = max(acc[4], float(np.max(np.abs(err))))
        acc[5] += int(np.count_nonzero(
            np.abs(chunk.u) >= self.u_max * (1.0 - SATURATION_TOLERANCE)))

    def summary(self, controller: str) -> dict[str, Any]:
        """``rmsd``, ``settled_rmsd`` (None if empty), ``max_abs_error`` [rad] and
        ``saturation_share`` [-] of one controller."""
        n, sq, n_settled, sq_settled, peak, saturated = self._acc.get(
            controller, [0, 0.0, 0, 0.0, 0.0, 0])
        return {"rmsd": math.sqrt(sq / n) if n else math.nan,
                "settled_rmsd": math.sqrt(sq_settled / n_settled) if n_settled else None,
                "max_abs_error": peak, "saturation_share": saturated / max(n, 1)}


class IntersampleError:
    """The largest tracking error over every physics substep, between the ticks too; a
    scheduler sink of chunks that carry ``theta1_substeps``.

    Parameters
    ----------
    trajectory : Trajectory
        The reference, evaluated at every substep's instant.
    Tu : float
        Control period [s].
    """

    def __init__(self, trajectory: Trajectory, Tu: float) -> None:
        self.trajectory, self.Tu = trajectory, Tu
        self._peak: dict[str, float] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Keep the largest error at the chunk's substeps.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.chunks.Chunk
            Its next ticks.
        """
        sub = chunk.theta1_substeps
        if sub is None:
            return
        n, ns = sub.shape
        t_sub = self.Tu * (chunk.k0 + (np.arange(n * ns) + 1.0) / ns)
        peak = float(np.max(np.abs(self.trajectory.sample(t_sub)[0] - sub.ravel())))
        self._peak[controller] = max(self._peak.get(controller, peak), peak)

    def summary(self, controller: str) -> dict[str, Any]:
        """``intersample_max_abs_error`` [rad] of one controller (None if not recorded)."""
        return {"intersample_max_abs_error": self._peak.get(controller)}


@dataclass
class ReversalWindows:
    """Friction-peak metrics after the velocity reversals; a scheduler sink.

    Parameters
    ----------
    reversals : ndarray
        Reversal instants of the reference [s].
    window : float
        Window length after each reversal [s].
    """

    reversals: np.ndarray
    window: float
    _peaks: dict[str, np.ndarray] = field(default_factory=dict, init=False)
    _acc: dict[str, list[float]] = field(default_factory=dict, init=False)

    def write(self, controller: str, chunk: Chunk) -> None:
        """Accumulate the chunk's errors inside and outside the windows.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.scheduler.Chunk
            Its next ticks.
        """
        e = np.abs(chunk.theta_d - chunk.theta1)
        t = chunk.t
        idx = np.searchsorted(self.reversals, t, side="right") - 1
        inside = (idx >= 0) & (t < self.reversals[np.maximum(idx, 0)] + self.window) \
            if len(self.reversals) else np.zeros(len(e), dtype=bool)
        peaks = self._peaks.setdefault(controller, np.zeros(len(self.reversals)))
        acc = self._acc.setdefault(controller, [0.0, 0.0, 0.0, 0.0])   # sq in, sq all,
                                                                       # max in, max out
        if inside.any():
            np.maximum.at(peaks, idx[inside], e[inside])
            acc[0] += float(e[inside] @ e[inside])
            acc[2] = max(acc[2], float(e[inside].max()))
        if (~inside).any():
            acc[3] = max(acc[3], float(e[~inside].max()))
        acc[1] += float(e @ e)

    def summary(self, controller: str) -> dict[str, Any]:
        """The metrics of one controller (see the module docstring).

        Parameters
        ----------
        controller : str
            Controller name.

        Returns
        -------
        dict
            ``reversal_peaks``, ``reversal_peak``, ``reversal_share``, ``peak_ratio``.
        """
        peaks = self._peaks.get(controller, np.zeros(0))
        sq_in, sq_all, max_in, max_out = self._acc.get(controller, [0.0, 0.0, 0.0, 0.0])
        return {"reversal_peaks": peaks.tolist(),
                "reversal_peak": float(peaks.mean()) if len(peaks) else None,
                "reversal_share": sq_in / sq_all if sq_all else None,
                "peak_ratio": max_in / max_out if max_out else None}


class CouplingLoad:
    """RMS and peak of the coupling's twist and torque; a scheduler sink."""

    def __init__(self) -> None:
        self._acc: dict[str, list[float]] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Accumulate the chunk's twist and coupling torque.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.scheduler.Chunk
            Its next ticks.
        """
        twist = chunk.theta2 - chunk.theta1
        torque = chunk.coupling_torque
        acc = self._acc.setdefault(controller, [0, 0.0, 0.0, 0.0, 0.0])  # n, sq, max, sq, max
        acc[0] += len(twist)
        acc[1] += float(twist @ twist)
        acc[2] = max(acc[2], float(np.max(np.abs(twist))))
        acc[3] += float(torque @ torque)
        acc[4] = max(acc[4], float(np.max(np.abs(torque))))

    def summary(self, controller: str) -> dict[str, Any]:
        """``twist_rms``, ``twist_max`` [rad], ``coupling_torque_rms``, ``_max`` [N m]."""
        n, sq_tw, max_tw, sq_tc, max_tc = self._acc.get(controller, [0, 0.0, 0.0, 0.0, 0.0])
        if not n:
            return {"twist_rms": None, "twist_max": None, "coupling_torque_rms": None,
                    "coupling_torque_max": None}
        return {"twist_rms": float(np.sqrt(sq_tw / n)), "twist_max": max_tw,
                "coupling_torque_rms": float(np.sqrt(sq_tc / n)), "coupling_torque_max": max_tc}


class EstimatorTrace:
    """RLS update share, the recovery after a load change and the last estimate; a
    scheduler sink.

    Parameters
    ----------
    change_time : float or None
        Time of the load change [s].
    after : tuple of 2 floats or None
        True J [kg m^2] and U [N m] after the change.
    """

    def __init__(self, change_time: float | None, after: tuple[float, float] | None) -> None:
        self.change_time, self.after = change_time, after
        self._calls: dict[str, int] = {}
        self._updates: dict[str, int] = {}
        self._last_out: dict[str, float] = {}
        self._last: dict[str, EstimatorRecord] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Count the chunk's estimator calls and updates; track the last time outside the
        band after the change; keep the last estimate.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.scheduler.Chunk
            Its next ticks.
        """
        for event in chunk.estimator:
            rec = event.record
            self._calls[controller] = self._calls.get(controller, 0) + 1
            self._updates[controller] = self._updates.get(controller, 0) + bool(rec.updated)
            self._last[controller] = rec
            t = event.t
            if self.change_time is not None and t >= self.change_time:
                J, U = rec.J, rec.U
                J_true, U_true = self.after
                inside = (abs(J - J_true) <= RECOVERY_BAND * J_true
                          and abs(U - U_true) <= RECOVERY_BAND * max(U_true, 1e-12))
                if not inside or controller not in self._last_out:
                    self._last_out[controller] = t if not inside else self.change_time

    def summary(self, controller: str, duration: float) -> dict[str, Any]:
        """``rls_update_share`` and ``recovery_time`` of one controller."""
        calls = self._calls.get(controller, 0)
        share = self._updates.get(controller, 0) / calls if calls else None
        recovery = None
        if calls and self.change_time is not None and controller in self._last_out:
            last_out = self._last_out[controller]
            if last_out < duration - 0.25:           # inside for (at least) the last 0.25 s
                recovery = last_out - self.change_time
        return {"rls_update_share": share, "recovery_time": recovery}

    def estimates(self, controller: str) -> dict[str, float] | None:
        """The last estimate of ``controller`` (None without estimator calls)."""
        rec = self._last.get(controller)
        return rec.estimates if rec is not None else None




class _Kept:
    """What the response metrics keep of every chunk: a controller's time and angles."""

    def __init__(self) -> None:
        self._parts: dict[str, list[tuple[np.ndarray, ...]]] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Keep the chunk's time, desired angle and true angle of motor 1.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.chunks.Chunk
            Its next ticks (read-only: kept as they are).
        """
        self._parts.setdefault(controller, []).append((chunk.t, chunk.theta_d, chunk.theta1))

    def series(self, controller: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """t [s], theta_d and theta1 [rad] of a controller's run, joined."""
        parts = self._parts.get(controller, [])
        if not parts:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        return tuple(np.concatenate(column) for column in zip(*parts))


class StepResponse(_Kept):
    """Rise time (10-90 %), overshoot, 2 % settling time and steady-state error of a step
    reference's response; a scheduler sink.

    Parameters
    ----------
    step : marc.sim.references.Step
        The reference: from ``start`` by ``amplitude`` at ``time``.
    """

    def __init__(self, step: Step) -> None:
        super().__init__()
        self.step = step

    def summary(self, controller: str) -> dict[str, Any]:
        """``step_response`` of one controller (see
        :func:`marc.analysis.response.step_metrics`; NaN where a metric is undefined)."""
        t, _, theta1 = self.series(controller)
        s = self.step
        if len(t) < 2:
            return {"step_response": None}
        m = step_metrics(t, theta1, s.start, s.start + s.amplitude, s.time)
        return {"step_response": {"rise_time": m.rise_time,
                                  "overshoot_percent": m.overshoot_percent,
                                  "settling_time": m.settling_time,
                                  "steady_state_error": m.steady_state_error}}


class SineResponse(_Kept):
    """Gain and phase of the tracking at a sine reference's frequency, theta1 over theta_d,
    over the second half of the run (the first is the transient); a scheduler sink. None
    when that half holds less than a whole period (or the run stopped before it).

    Parameters
    ----------
    sine : marc.sim.references.Sine
        The reference.
    duration : float
        Length of the run [s].
    """

    def __init__(self, sine: Sine, duration: float) -> None:
        super().__init__()
        self.sine, self.duration = sine, duration

    def summary(self, controller: str) -> dict[str, Any]:
        """``sine_response`` of one controller: gain [-] and phase [deg]."""
        t, theta_d, theta1 = self.series(controller)
        kept = t[t >= t[0] + 0.5 * self.duration] if len(t) else t
        if len(kept) < 3 or kept[-1] - kept[0] < 1.0 / self.sine.frequency_hz:
            return {"sine_response": None}           # less than a period in the second half
        m = sine_metrics(t, theta_d, theta1, self.sine.frequency_hz, 0.5 * self.duration)
        return {"sine_response": {"gain": m.gain, "phase_deg": m.phase_deg}}


def response_sinks(reference: object, duration: float) -> tuple:
    """The response metrics a reference has: a step's (of a nonzero step), a sine's, or
    none.

    Parameters
    ----------
    reference : object
        The run's reference.
    duration : float
        Length of the run [s].

    Returns
    -------
    tuple of StepResponse or SineResponse
    """
    if isinstance(reference, Step) and reference.amplitude != 0.0:
        return (StepResponse(reference),)
    if isinstance(reference, Sine):
        return (SineResponse(reference, duration),)
    return ()
