"""What a run will cost, estimated before it starts, and the limits beyond which it needs
``--force``; the progress bar over its ticks."""

from __future__ import annotations

import sys
from dataclasses import dataclass

from marc.config import Scenario, ScenarioError
from marc.sim.chunks import Chunk

__all__ = ["RunEstimate", "estimate", "check_size", "Progress", "MAX_RUN_TICKS",
           "MAX_LOG_BYTES", "MAX_WALL_S"]


MAX_RUN_TICKS = 1e8
"""Most ticks (all controllers and variants) a run starts without ``--force``."""

MAX_LOG_BYTES = 10e9
"""Largest estimated MCAP log a run starts without ``--force`` [bytes]."""

MAX_WALL_S = 4 * 3600.0
"""Longest estimated wall time a run starts without ``--force`` [s]."""

LOG_BYTES_PER_TICK = 75.0
"""MCAP bytes per controller and tick without the substeps [B]: a calibration of the
estimate, rounded up from the log sizes of docs/reports/performance.md."""

LOG_BYTES_PER_SUBSTEP = 4.0
"""MCAP bytes per recorded physics substep [B], calibrated likewise."""

WALL_PER_TICK = 10e-6
"""Wall time per controller and tick of a logged run besides the physics [s]: a
calibration of the estimate on the slowest built-in controller (adaptive Algorithm II),
from docs/reports/performance.md."""

WALL_PER_SUBSTEP = 4e-6
"""Wall time per physics substep of the two-body bench [s], calibrated likewise."""


@dataclass(frozen=True)
class RunEstimate:
    """What a run will cost, estimated before it starts.

    Attributes
    ----------
    ticks : int
        Ticks of Tu of every controller in every variant.
    log_bytes : float
        MCAP log size [bytes].
    wall_s : float
        Wall time [s].
    """

    ticks: int
    log_bytes: float
    wall_s: float


def estimate(scenario: Scenario, runs: int = 1) -> RunEstimate:
    """Estimate the ticks, log size and wall time of :func:`run_study`.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    runs : int
        Times the study runs (``marc compare``: 3).

    Returns
    -------
    RunEstimate
    """
    studies = scenario.variants and [v.scenario for v in scenario.variants] or [scenario]
    ticks = log = wall = 0.0
    for s in studies:
        n = s.n_ticks * len(s.controllers) * runs
        sub = s.plant.substeps
        ticks += n
        log += n * (LOG_BYTES_PER_TICK + (sub * LOG_BYTES_PER_SUBSTEP
                                          if s.analysis.record_substeps else 0.0))
        wall += n * (WALL_PER_TICK + sub * WALL_PER_SUBSTEP)
    return RunEstimate(int(ticks), log, wall)


def check_size(scenario: Scenario, runs: int = 1) -> RunEstimate:
    """Refuse a run beyond :data:`MAX_RUN_TICKS` or :data:`MAX_LOG_BYTES`.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    runs : int
        Times the study runs (``marc compare``: 3).

    Returns
    -------
    RunEstimate
        The estimate, when within the limits.

    Raises
    ------
    ScenarioError
        With the estimate and the key to change (the CLI's ``--force`` skips this check).
    """
    e = estimate(scenario, runs)
    if e.ticks > MAX_RUN_TICKS or e.log_bytes > MAX_LOG_BYTES or e.wall_s > MAX_WALL_S:
        raise ScenarioError(
            f"duration: {scenario.duration:g} s is {e.ticks:.3g} ticks in all, about "
            f"{e.log_bytes / 1e9:.3g} GB of log and {e.wall_s / 3600:.3g} h (limits "
            f"{MAX_RUN_TICKS:.0e} ticks, {MAX_LOG_BYTES / 1e9:g} GB, {MAX_WALL_S / 3600:g} h); "
            f"shorten duration or pass --force")
    return e


class Progress:
    """A tqdm progress bar over the ticks of a run, on stderr; a scheduler sink.

    Parameters
    ----------
    total : int
        Ticks of every controller in every variant.
    """

    def __init__(self, total: int) -> None:
        from tqdm import tqdm
        self._bar = tqdm(total=total, unit="tick", unit_scale=True, file=sys.stderr,
                         desc="simulating", leave=False, mininterval=0.5)

    def write(self, controller: str, chunk: Chunk) -> None:
        """Advance by the chunk's ticks.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.scheduler.Chunk
            Its next ticks.
        """
        self._bar.set_postfix_str(controller, refresh=False)
        self._bar.update(len(chunk))

    def close(self) -> None:
        """Remove the bar."""
        self._bar.close()
