"""The ``plant.disturbances`` of a scenario: external torques on a side of the bench.

Each entry says its ``kind`` (step, sine, noise or csv) and the ``side`` it acts on: 1 is
motor 1's side (the encoder's), 2 motor 2's; on the ideal plant, one rigid body, every
disturbance acts on the body. Torques are in N m, positive in the sense of positive angle;
:func:`marc.sim.description.describe_plant` builds them (:mod:`marc.sim.disturbances`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Annotated, Literal

from marc.config.reference import TableFile
from marc.typed import TaggedUnion
from marc.typed import spec as _spec

__all__ = ["StepTorqueConfig", "SineTorqueConfig", "NoiseTorqueConfig", "CsvTorqueConfig",
           "DisturbanceConfig", "DisturbanceEntry"]

_TORQUE = (-1e4, 1e4)
_TIME = (0.0, 1e7)
_SIDE_DOC = "the side it acts on: 1 (motor 1's, the encoder's) or 2 (motor 2's)"


@dataclass(frozen=True)
class StepTorqueConfig:
    """A constant torque from ``time`` on."""

    kind: Literal["step"] = _spec("a step of torque", default="step")
    side: Literal[1, 2] = _spec(_SIDE_DOC, default=1)
    amplitude: float = _spec("the torque from `time` on", "N m", "", 0.1, bounds=_TORQUE)
    time: float = _spec("when it starts", "s", "nonnegative", 0.0, bounds=_TIME)


@dataclass(frozen=True)
class SineTorqueConfig:
    """amplitude sin(2 pi f t + phase)."""

    kind: Literal["sine"] = _spec("a sine of torque", default="sine")
    side: Literal[1, 2] = _spec(_SIDE_DOC, default=1)
    amplitude: float = _spec("amplitude", "N m", "", 0.05, bounds=_TORQUE)
    frequency_hz: float = _spec("frequency", "Hz", "positive", 1.0, bounds=(1e-6, 1e6))
    phase_deg: float = _spec("phase at t = 0", "deg", "", 0.0, bounds=(-3600.0, 3600.0))


@dataclass(frozen=True)
class NoiseTorqueConfig:
    """Band-limited Gaussian noise, reproducible for a seed."""

    kind: Literal["noise"] = _spec("band-limited noise torque", default="noise")
    side: Literal[1, 2] = _spec(_SIDE_DOC, default=1)
    rms: float = _spec("standard deviation", "N m", "positive", 0.01, bounds=(0.0, 1e4))
    band_hz: tuple[float, ...] = _spec("[low, high] of the pass band, high below the "
                                       "Nyquist frequency of Tu", "Hz",
                                       factory=lambda: (1.0, 50.0))
    seed: int = _spec("seed of the noise (the scenario's seed does not change it)", "",
                      "nonnegative", 0)


@dataclass(frozen=True, kw_only=True)
class CsvTorqueConfig:
    """A torque read from a CSV file of t and torque, interpolated linearly."""

    kind: Literal["csv"] = _spec("a torque from a CSV file", default="csv")
    side: Literal[1, 2] = _spec(_SIDE_DOC, default=1)
    file: str = _spec("the CSV file, relative to the scenario file (columns t and torque, "
                      "e.g. t[s],torque[N m])")
    table: TableFile | None = dataclasses.field(default=None, metadata={"internal": True})
    """The file as read at load."""


DisturbanceConfig = StepTorqueConfig | SineTorqueConfig | NoiseTorqueConfig | CsvTorqueConfig

DisturbanceEntry = Annotated[DisturbanceConfig, TaggedUnion("kind")]
"""A disturbance as read: its ``kind`` says which of the four it is."""
