"""The records the loop hands to its sinks: a chunk of ticks, its signals and its estimator
calls (the contract between :mod:`marc.sim.scheduler` and the sinks of results and
analysis).

A chunk is read-only: its arrays are not writeable and the record is frozen, so a sink can
keep it without copying and cannot change what the next sink sees.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from marc.control.interface import EstimatorRecord
from marc.typed import spec

__all__ = ["EstimatorEvent", "Series", "Chunk", "SIGNALS", "Sink", "CHUNK_TICKS", "CHUNK_SECONDS",
           "chunk_ticks_for"]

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


@dataclass(kw_only=True, frozen=True)
class Series:
    """The per-tick signals of a run (or of a part of it), one array of shape (n,) each.

    Each field's meaning and unit are its metadata (``doc``, ``unit``): the log's schema,
    its documentation and the API's tables take them from here.
    """

    t: np.ndarray = spec("simulated time of each tick", "s")
    theta_d: np.ndarray = spec("desired angle", "rad")
    omega_d: np.ndarray = spec("desired velocity", "rad/s")
    alpha_d: np.ndarray = spec("desired acceleration", "rad/s^2")
    y: np.ndarray = spec("encoder reading of motor 1 (quantized, noisy)", "rad")
    theta1: np.ndarray = spec("true angle of motor 1", "rad")
    theta2: np.ndarray = spec("true angle of motor 2", "rad")
    coupling_torque: np.ndarray = spec("torque the coupling exerts on motor 1's side, "
                                       "k twist + c twist'", "N m")
    u: np.ndarray = spec("total torque command applied (after the limit and the "
                         "computation delay)", "N m")
    u_ff: np.ndarray = spec("feedforward torque (NaN when the controller does not report "
                            "it)", "N m")
    u_fb: np.ndarray = spec("feedback torque (NaN when the controller does not report it)",
                            "N m")
    disturbance: np.ndarray = spec("external torque of plant.disturbances, summed over the "
                                   "sides, held over the tick", "N m")


@dataclass(kw_only=True, frozen=True)
class Chunk(Series):
    """Ticks ``k0 .. k0 + n - 1`` of one controller's run, as the sinks receive them: the
    :class:`Series` of those ticks, and

    Attributes
    ----------
    k0 : int
        First tick.
    estimator : tuple of EstimatorEvent
        The estimator calls in the chunk.
    signals : dict of str to ndarray
        The controller's own ``signals``, one value per tick.
    theta1_substeps : ndarray, optional
        Motor 1's angle after each physics substep, shape (n, substeps) [rad].
    """

    k0: int
    estimator: tuple[EstimatorEvent, ...] = ()
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    theta1_substeps: np.ndarray | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        for value in self.signals.values():
            value.flags.writeable = False

    def __len__(self) -> int:
        return len(self.t)


SIGNALS = tuple(f.name for f in dataclasses.fields(Series))
"""Names of the per-tick signals (:class:`Series`), each an array of shape (n,)."""


class Sink(Protocol):
    """Receives recorded chunks; must not change them (publish only)."""

    def write(self, controller: str, chunk: Chunk) -> None:
        """Take the next chunk of ``controller``'s run."""


