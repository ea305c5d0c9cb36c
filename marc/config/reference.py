"""The ``trajectory`` section of a scenario: the reference, one of several profiles.

``profile`` says which (``quintic`` when left out, the paper's S-curve of Fig. 6); each
profile has its own keys. Angles a human types are in degrees (``_deg``), frequencies in Hz
(``_hz``), times in s; :func:`marc.sim.trajectory.make_reference` converts them to SI and
builds the reference. A ``csv`` file is read when the scenario loads and travels with it
(to sweep workers too); its digest enters a sweep point's identity.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from marc.system.files import FileRefused, read_regular
from marc.typed import Check, InputError, TaggedUnion, describe
from marc.typed import spec as _spec

__all__ = ["QuinticConfig", "StepConfig", "RampConfig", "SineConfig", "ChirpConfig",
           "MultisineConfig", "CsvConfig", "TableFile", "ReferenceConfig", "ReferenceEntry",
           "TrajectoryConfig", "MAX_ANGLE_DEG", "MAX_TIME", "MAX_TABLE_BYTES", "read_table"]

MAX_ANGLE_DEG = 3600.0
"""Largest |angle| a scenario may ask for [deg]: ten turns, far beyond a tilting table and
well inside the scheduler's divergence bound of 100 rad."""

MAX_TIME = 1e7
"""Longest time a reference's key may state [s] (116 days: beyond any run marc allows)."""

MAX_TABLE_BYTES = 64 << 20
"""Largest table file read [bytes] (64 MiB)."""

_ANGLE = Check("angle", lambda v: "" if abs(v) <= MAX_ANGLE_DEG else
               f"is beyond +-{MAX_ANGLE_DEG:g} deg (ten turns; a table tilts by less than one)")
"""The check of an angle in degrees: at most :data:`MAX_ANGLE_DEG` either way."""

_TIME = (0.0, MAX_TIME)
_FREQUENCY = (1e-6, 1e6)


@dataclass(frozen=True)
class QuinticConfig:
    """Periodic point-to-point reference (paper Fig. 6: 0 to 90 deg in 1 s and back)."""

    profile: Literal["quintic"] = _spec("move profile: quintic minimum-jerk S-curve",
                                        default="quintic")
    start_deg: float = _spec("start (and return) angle", "deg", _ANGLE, 0.0)
    amplitude_deg: float = _spec("signed travel of each move", "deg", _ANGLE, 90.0)
    move_time: float = _spec("duration of one move", "s", "positive", 1.0, bounds=_TIME)
    dwell: float = _spec("rest at each end of a move", "s", "nonnegative", 0.0, bounds=_TIME)

    @property
    def period(self) -> float:
        """Period of the motion [s]."""
        return 2.0 * (self.move_time + self.dwell)


@dataclass(frozen=True)
class StepConfig:
    """A step from ``start_deg`` by ``amplitude_deg`` at ``time``: raw, or shaped."""

    profile: Literal["step"] = _spec("a step", default="step")
    start_deg: float = _spec("angle before the step", "deg", _ANGLE, 0.0)
    amplitude_deg: float = _spec("signed size of the step", "deg", _ANGLE, 10.0)
    time: float = _spec("when the step starts", "s", "nonnegative", 0.0, bounds=_TIME)
    filter: Literal["none", "second_order", "quintic"] = _spec(
        "none: a raw step (its derivatives 0); second_order: the step response of "
        "wn^2 / (s^2 + 2 zeta wn s + wn^2); quintic: the S-curve over rise_time",
        default="none")
    natural_frequency_hz: float | None = _spec("second_order: wn / (2 pi)", "Hz", "positive",
                                               None, bounds=_FREQUENCY)
    damping: float | None = _spec("second_order: zeta", "", "positive", None,
                                  bounds=(1e-3, 1e3))
    rise_time: float | None = _spec("quintic: the blend's duration, 0 to 100 % of the step",
                                    "s", "positive", None, bounds=_TIME)

    @property
    def period(self) -> None:
        """None: a step is not periodic."""
        return None


@dataclass(frozen=True)
class RampConfig:
    """A ramp from ``start_deg`` at ``rate_deg_per_s`` from ``time`` on."""

    profile: Literal["ramp"] = _spec("a ramp", default="ramp")
    start_deg: float = _spec("angle before the ramp", "deg", _ANGLE, 0.0)
    rate_deg_per_s: float = _spec("slope of the ramp", "deg/s", "", 10.0, bounds=(-1e5, 1e5))
    time: float = _spec("when the ramp starts", "s", "nonnegative", 0.0, bounds=_TIME)

    @property
    def period(self) -> None:
        """None: a ramp is not periodic."""
        return None


@dataclass(frozen=True)
class SineConfig:
    """offset + amplitude sin(2 pi f t + phase)."""

    profile: Literal["sine"] = _spec("a sine", default="sine")
    offset_deg: float = _spec("mean angle", "deg", _ANGLE, 0.0)
    amplitude_deg: float = _spec("amplitude", "deg", _ANGLE, 5.0)
    frequency_hz: float = _spec("frequency", "Hz", "positive", 1.0, bounds=_FREQUENCY)
    phase_deg: float = _spec("phase at t = 0", "deg", "", 0.0, bounds=(-3600.0, 3600.0))

    @property
    def period(self) -> float:
        """Period of the motion [s]."""
        return 1.0 / self.frequency_hz


@dataclass(frozen=True)
class ChirpConfig:
    """A sine sweep from ``f0_hz`` to ``f1_hz`` over ``duration``, then held."""

    profile: Literal["chirp"] = _spec("a chirp (sine sweep)", default="chirp")
    offset_deg: float = _spec("mean angle", "deg", _ANGLE, 0.0)
    amplitude_deg: float = _spec("amplitude", "deg", _ANGLE, 1.0)
    f0_hz: float = _spec("start frequency", "Hz", "positive", 1.0, bounds=_FREQUENCY)
    f1_hz: float = _spec("end frequency, above f0_hz", "Hz", "positive", 50.0,
                         bounds=_FREQUENCY)
    duration: float = _spec("duration of the sweep", "s", "positive", 10.0, bounds=_TIME)
    method: Literal["linear", "logarithmic"] = _spec("how the frequency sweeps",
                                                     default="logarithmic")

    @property
    def period(self) -> None:
        """None: a chirp is not periodic."""
        return None


@dataclass(frozen=True)
class MultisineConfig:
    """A sum of sines at chosen frequencies with random phases, periodic with ``period``."""

    profile: Literal["multisine"] = _spec("a multisine", default="multisine")
    offset_deg: float = _spec("mean angle", "deg", _ANGLE, 0.0)
    amplitude_deg: float = _spec("amplitude of each component", "deg", _ANGLE, 0.5)
    frequencies_hz: tuple[float, ...] = _spec("the components' frequencies, each a multiple "
                                              "of 1 / period", "Hz",
                                              factory=lambda: (1.0, 2.0, 5.0))
    period: float = _spec("period of the signal", "s", "positive", 1.0, bounds=_TIME)
    seed: int = _spec("seed of the random phases", "", "nonnegative", 0)


@dataclass(frozen=True)
class TableFile:
    """A table file read at load: where it was, its text and its digest.

    Attributes
    ----------
    path : str
        Absolute path at load.
    text : str
        Its text.
    digest : str
        SHA-256 of the text.
    """

    path: str
    text: str
    digest: str


@dataclass(frozen=True, kw_only=True)
class CsvConfig:
    """A reference read from a CSV file of t, theta and optionally omega and alpha."""

    profile: Literal["csv"] = _spec("a reference from a CSV file", default="csv")
    file: str = _spec("the CSV file, relative to the scenario file (columns t, theta and "
                      "optionally omega, alpha, each with its unit: theta_deg or "
                      "theta[rad]; missing derivatives from the cubic spline of theta)")
    table: TableFile | None = dataclasses.field(default=None, metadata={"internal": True})
    """The file as read at load."""

    @property
    def period(self) -> None:
        """None: a table is not periodic."""
        return None


ReferenceConfig = (QuinticConfig | StepConfig | RampConfig | SineConfig | ChirpConfig
                   | MultisineConfig | CsvConfig)

ReferenceEntry = Annotated[ReferenceConfig, TaggedUnion("profile", default="quintic")]
"""The ``trajectory`` section as read: its ``profile`` (quintic when left out) says which."""

TrajectoryConfig = QuinticConfig
"""The paper's reference, under the name it had before the other profiles."""


def read_table(name: str, base: Path | None, where: str) -> TableFile:
    """Read a table file named in a scenario (regular file, 64 MiB at most, UTF-8).

    Parameters
    ----------
    name : str
        As the scenario writes it.
    base : Path, optional
        The scenario file's folder (the current folder when None).
    where : str
        Dotted path of the key, for the message.

    Returns
    -------
    TableFile

    Raises
    ------
    marc.typed.InputError
        ``trajectory.file: PATH: cause``.
    """
    if not isinstance(name, str) or not name or "\0" in name:
        raise InputError(f"{where}: {describe(name)} is not a file name")
    path = Path(name).expanduser()
    if not path.is_absolute():
        path = (base if base is not None else Path.cwd()) / path
    try:
        raw = read_regular(path, MAX_TABLE_BYTES)
        text = raw.decode("utf-8-sig")
    except FileRefused as exc:
        raise InputError(f"{where}: {exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{where}: {path}: byte {exc.start} is not UTF-8 text") from None
    return TableFile(str(path.resolve()), text, hashlib.sha256(raw).hexdigest())
